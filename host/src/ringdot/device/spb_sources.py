"""Where the SPB bench gets its per-frame samples: files, videos and cameras.

:class:`SampleSource` is the one interface the measurement and the closed-loop calibration use:
``start()`` begins a fresh record (nothing taken before the call is returned), ``read(n)`` returns
the next ``n`` consecutive frames as one scalar each. Implementations:

* :class:`ArraySource` — a samples file (one value per line, optional ``# fps=`` header) or an
  array;
* :class:`VideoSource` — an OpenCV capture (video file, camera index, GStreamer string); the scalar
  of a frame is the sum of the grey levels inside the ROI, or inside the brightest blob's box when
  no ROI is given (deliberately simple and independent of the vision pipeline);
* :class:`VideoCommandSource` — runs a recording command (``{out}``, ``{frames}`` placeholders) per
  record.

The simulated camera (a camera model watching a simulated beacon) is
:class:`ringdot.sim.spb_camera.SimulatedCamera`.
"""

from __future__ import annotations

import math
import os
import shlex
import subprocess
import tempfile
from abc import ABC, abstractmethod

import numpy as np

from ringdot.errors import DeviceError, RingdotError
from ringdot.formats.samples import read_samples


class SampleSource(ABC):
    """Consecutive per-frame scalar samples of the beacon under test."""

    fps: float | None = None

    def start(self) -> None:  # noqa: B027 - optional hook
        """Begin a fresh record: later ``read`` calls return frames taken after this call."""

    @abstractmethod
    def read(self, n_frames: int) -> np.ndarray:
        """The next ``n_frames`` consecutive samples (fewer only at the end of a finite source)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the camera, file or process."""

    def __enter__(self) -> SampleSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------------------- files


class ArraySource(SampleSource):
    """Samples already recorded (a file or an array); ``read`` walks through them once."""

    def __init__(self, samples: np.ndarray, fps: float | None = None) -> None:
        self._x = np.asarray(samples, dtype=float).ravel()
        self._pos = 0
        self.fps = fps

    @classmethod
    def from_file(cls, path: str, fps: float | None = None) -> ArraySource:
        x, file_fps = read_samples(path)
        return cls(x, fps if fps is not None else file_fps)

    def read(self, n_frames: int) -> np.ndarray:
        out = self._x[self._pos : self._pos + n_frames]
        self._pos += out.size
        return out.copy()


# ------------------------------------------------------------------------------------------- video


def parse_roi(text: str | None) -> tuple[int, int, int, int] | None:
    """``x,y,w,h`` in pixels."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        x, y, w, h = (int(p) for p in parts)
    except ValueError:
        raise RingdotError(f"--roi: expected x,y,w,h (4 integers), got {text!r}") from None
    if w <= 0 or h <= 0 or x < 0 or y < 0:
        raise RingdotError(f"--roi: expected x,y >= 0 and w,h > 0, got {text!r}")
    return x, y, w, h


def brightest_blob_roi(frames: list[np.ndarray], margin: float = 0.5) -> tuple[int, int, int, int]:
    """Box around the bright region (≥ half the max-projection peak) that holds the peak pixel."""
    import cv2

    peak_img = np.max(np.stack(frames), axis=0)
    peak = float(peak_img.max())
    if peak <= 0:
        raise RingdotError(
            "video: every frame is black; point the camera at the beacon or give --roi"
        )
    mask = (peak_img >= 0.5 * peak).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    py, px = np.unravel_index(int(np.argmax(peak_img)), peak_img.shape)
    x, y, w, h, _ = stats[labels[py, px]]
    mx, my = int(math.ceil(w * margin)) + 1, int(math.ceil(h * margin)) + 1
    x0, y0 = max(0, x - mx), max(0, y - my)
    x1, y1 = min(peak_img.shape[1], x + w + mx), min(peak_img.shape[0], y + h + my)
    return int(x0), int(y0), int(x1 - x0), int(y1 - y0)


class VideoSource(SampleSource):
    """Frames from OpenCV (file, camera index or pipeline string) reduced to the ROI pixel sum."""

    #: frames used to locate the brightest blob when no ROI is given
    LOCATE_FRAMES = 30

    def __init__(
        self, source: str | int, roi: tuple[int, int, int, int] | None = None, live: bool = False
    ) -> None:
        import cv2

        self._cv2 = cv2
        self.name = str(source)
        self.live = live
        if isinstance(source, str) and not live and not os.path.exists(source):
            raise FileNotFoundError(2, "No such file or directory", source)
        self._cap = cv2.VideoCapture(source)
        if not self._cap.isOpened():
            raise DeviceError(f"{self.name}: cannot open video source")
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if fps > 0 else None
        self.roi = roi
        self._pending: list[np.ndarray] = []

    def _grab(self) -> np.ndarray | None:
        ok, frame = self._cap.read()
        if not ok or frame is None:
            return None
        if frame.ndim == 3:
            frame = self._cv2.cvtColor(frame, self._cv2.COLOR_BGR2GRAY)
        return frame

    def _scalar(self, frame: np.ndarray) -> float:
        assert self.roi is not None
        x, y, w, h = self.roi
        if x >= frame.shape[1] or y >= frame.shape[0]:
            raise RingdotError(
                f"--roi {x},{y},{w},{h} lies outside the {frame.shape[1]}x{frame.shape[0]} frame"
            )
        return float(frame[y : y + h, x : x + w].sum(dtype=np.float64))

    def start(self) -> None:
        if self.live:
            self._pending.clear()
            for _ in range(3):  # frames buffered in the driver predate the call
                self._grab()
        if self.roi is None:
            frames = []
            for _ in range(self.LOCATE_FRAMES):
                f = self._grab()
                if f is None:
                    break
                frames.append(f)
            if not frames:
                raise RingdotError(f"{self.name}: no frames")
            self.roi = brightest_blob_roi(frames)
            if not self.live:
                self._pending = frames  # a recording: these frames are part of the record

    def read(self, n_frames: int) -> np.ndarray:
        if self.roi is None:
            self.start()
        out: list[float] = []
        while len(out) < n_frames and self._pending:
            out.append(self._scalar(self._pending.pop(0)))
        while len(out) < n_frames:
            f = self._grab()
            if f is None:
                break
            out.append(self._scalar(f))
        return np.asarray(out, dtype=float)

    def close(self) -> None:
        self._cap.release()


class VideoCommandSource(SampleSource):
    """Runs ``command`` (``{out}``: video file to write, ``{frames}``: count), reads the clip."""

    def __init__(
        self, command: str, roi: tuple[int, int, int, int] | None = None, fps: float | None = None
    ) -> None:
        if "{out}" not in command:
            raise RingdotError(
                "--video-cmd: the command must contain {out} (the video file it writes)"
            )
        self.command = command
        self.roi = roi
        self.fps = fps
        self._dir = tempfile.mkdtemp(prefix="ringdot-spb-")
        self._clip = 0

    def read(self, n_frames: int) -> np.ndarray:
        self._clip += 1
        out = os.path.join(self._dir, f"clip{self._clip}.avi")
        cmd = self.command.replace("{out}", shlex.quote(out)).replace(
            "{frames}", str(int(n_frames))
        )
        res = subprocess.run(cmd, shell=True, capture_output=True, text=True)
        if res.returncode != 0 or not os.path.exists(out):
            tail = (res.stderr or "").strip().splitlines()[-1:] or ["no output file"]
            raise DeviceError(f"--video-cmd failed (exit {res.returncode}): {tail[0]}")
        src = VideoSource(out, roi=self.roi)
        try:
            src.start()
            self.roi = src.roi
            self.fps = self.fps or src.fps
            return src.read(n_frames)
        finally:
            src.close()
            os.unlink(out)

    def close(self) -> None:
        for name in os.listdir(self._dir):
            os.unlink(os.path.join(self._dir, name))
        os.rmdir(self._dir)
