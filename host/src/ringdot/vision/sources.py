"""Frame sources: cameras, video files, GStreamer pipelines, image folders and in-process iterators.

Every source yields :class:`Frame` objects with an index, a timestamp (s) and a grayscale image.
Gaps are detected, not ignored: a :class:`GapDetector` compares each frame with the previous one and
sets ``Frame.dropped_before`` to the number of frames missing in between — from an index gap when
the source numbers its frames (renderer, hardware frame counters), otherwise from a timestamp gap
larger than 1.5 nominal periods.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ringdot.errors import RingdotError
from ringdot.formats.frame_times import read_frame_times, video_times_path
from ringdot.video_logs import quiet_video_logs
from ringdot.vision.camera_control import (
    SettingReport,
    apply_settings,
    requested_settings,
    warn_unapplied,
)
from ringdot.vision.capture_thread import CaptureThread, read_inline

IMAGE_SUFFIXES = (".png", ".pgm", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg")


@dataclass
class Frame:
    index: int
    """Frame number as counted by the camera (or the renderer); gaps mean dropped frames."""
    t: float
    """Capture time (s)."""
    image: np.ndarray
    """Grayscale image, uint8 or uint16."""
    dropped_before: int = 0
    """Frames missing between the previous frame and this one."""


class GapDetector:
    """Counts frames missing between consecutive frames, from index gaps and from timestamp gaps."""

    def __init__(self, fps: float | None, tolerance: float = 0.5) -> None:
        self.period = 1.0 / fps if fps and fps > 0 else None
        self.tolerance = tolerance
        self._last: tuple[int, float] | None = None
        self.total = 0
        self.events: list[tuple[int, int]] = []
        """(index of the frame after the gap, frames missing)."""

    def check(self, index: int, t: float) -> int:
        missing = 0
        if self._last is not None:
            li, lt = self._last
            missing = max(0, index - li - 1)
            if missing == 0 and self.period is not None:
                # Timestamp gap: a period of more than (1 + tolerance) nominal periods hides frames.
                ratio = (t - lt) / self.period
                if ratio > 1.0 + self.tolerance:
                    missing = int(round(ratio)) - 1
        self._last = (index, t)
        if missing:
            self.total += missing
            self.events.append((index, missing))
        return missing


def _gray(image: np.ndarray, where: str) -> np.ndarray:
    if image is None:
        raise RingdotError(f"{where}: could not read an image")
    if image.ndim == 3:
        if image.shape[2] in (1, 2):  # grey, or YUYV read without conversion: the luma plane
            return image[:, :, 0]
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return image


class FrameSource:
    """Base class: iterate to get frames; ``gaps`` holds the dropped-frame report."""

    fps: float | None = None
    length: int | None = None

    def __init__(self) -> None:
        self.gaps = GapDetector(self.fps)

    def _raw(self) -> Iterator[tuple[int, float, np.ndarray]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def __iter__(self) -> Iterator[Frame]:
        self.gaps = GapDetector(self.fps)
        for index, t, image in self._raw():
            yield Frame(int(index), float(t), image, self.gaps.check(int(index), float(t)))

    def close(self) -> None:
        """Release the device or file."""


class VideoCaptureSource(FrameSource):
    """OpenCV VideoCapture: a camera index (V4L2), a video file or a GStreamer pipeline string.

    Timestamps: a video file with a frame-time sidecar ``NAME.timestamps.txt``
    (:func:`ringdot.formats.frame_times.video_times_path`, written by the renderer) gives each frame
    read, in order, its sensor index and time from it, so dropped frames are index gaps and the
    times are the camera's. Otherwise the container / driver timestamp (``CAP_PROP_POS_MSEC``) when
    it advances, else index / fps; indices count the frames read, so gaps show up only in the
    timestamps (``CAP_PROP_POS_FRAMES`` is used when the backend reports a jump).
    """

    frames_read: int | None = None
    """Frames read when the video ended (None while reading)."""
    truncated_at: int | None = None
    """The frame where a truncated video stopped (None: complete, or a live source)."""
    settings_report: list[SettingReport] = []
    """A camera's settings as asked and as read back (:mod:`ringdot.vision.camera_control`)."""

    def __init__(
        self, spec: int | str, fps: float | None = None, settings: dict[str, float] | None = None
    ) -> None:
        """``settings`` (a camera only): width, height, fps, exposure_s, gain to set and check,
        as :func:`~ringdot.vision.camera_control.requested_settings` gives them."""
        self.spec = spec
        _quiet_opencv()
        if isinstance(spec, int):
            cap = cv2.VideoCapture(spec)
            what = f"camera {spec}: cannot open (no such video device, or it is busy)"
        elif isinstance(spec, str) and ("!" in spec):
            cap = cv2.VideoCapture(spec, cv2.CAP_GSTREAMER)
            what = f"{spec}: cannot open the GStreamer pipeline" + (
                "" if _has_gstreamer() else " (this OpenCV build has no GStreamer support)"
            )
        else:
            if not Path(str(spec)).exists():
                raise RingdotError(f"{spec}: video file not found")
            cap = cv2.VideoCapture(str(spec))
            what = f"{spec}: not a readable video file (or image folder)"
        if not cap.isOpened():
            cap.release()
            raise RingdotError(what)
        self.cap = cap
        if isinstance(spec, int) and settings:
            self.settings_report = apply_settings(cap, settings)
            warn_unapplied(f"camera {spec}", self.settings_report)
        else:
            cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)  # grey video decodes to one plane, no conversion
        reported = cap.get(cv2.CAP_PROP_FPS)
        self.fps = fps or (reported if reported and reported > 0 else None)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.length = n if n > 0 else None
        self.frame_times: list[tuple[int, float]] | None = None
        """(index, t) of the frames in file order, from the sidecar (None: no sidecar)."""
        sidecar = video_times_path(spec) if isinstance(spec, str) and "!" not in spec else None
        if sidecar is not None and sidecar.is_file():
            self.frame_times = sorted(read_frame_times(sidecar).items())
        super().__init__()

    def _raw(self) -> Iterator[tuple[int, float, np.ndarray]]:
        if not self.live:
            yield from self._frames(read_inline(self.cap))
            return
        reader = CaptureThread(self.cap)  # a live source keeps delivering while we process
        try:
            yield from self._frames(reader)
        finally:
            reader.stop()

    @property
    def live(self) -> bool:
        """A camera or a GStreamer pipeline (read in its own thread), not a file."""
        return isinstance(self.spec, int) or "!" in str(self.spec)

    def _frames(self, reader: Iterable) -> Iterator[tuple[int, float, np.ndarray]]:
        count, last_ms = 0, None
        for img, ms, pos_f in reader:
            if self.frame_times is not None and count < len(self.frame_times):
                index, t = self.frame_times[count]
                count += 1
                yield index, t, _gray(img, str(self.spec))
                continue
            pos = int(pos_f)
            index = pos - 1 if pos > 0 else count
            if ms is not None and ms > 0 and (last_ms is None or ms > last_ms):
                t = ms / 1000.0
                last_ms = ms
            elif self.fps:
                t = index / self.fps
            else:
                t = float(index)
            count += 1
            yield index, t, _gray(img, str(self.spec))
        self._check_end(count)

    def _check_end(self, count: int) -> None:
        """A file that ends well before the frame count its container announced is truncated or
        damaged: say where it stopped (one frame of slack for containers that round the count)."""
        self.frames_read = count
        if isinstance(self.spec, str) and self.length is not None and count < self.length - 1:
            self.truncated_at = count
            sys.stderr.write(
                f"ringdot: warning: {self.spec}: the video stops at frame {count} of the "
                f"{self.length} its container announces (truncated or damaged file)\n"
            )
            sys.stderr.flush()

    def close(self) -> None:
        self.cap.release()


def _quiet_opencv() -> None:
    """OpenCV's and FFmpeg's own log lines off (:mod:`ringdot.video_logs`); this runs at import
    too, since FFmpeg reads its level when OpenCV first starts it."""
    quiet_video_logs()
    try:
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    except AttributeError:  # pragma: no cover - very old OpenCV
        pass


_quiet_opencv()


def _has_gstreamer() -> bool:
    for line in cv2.getBuildInformation().splitlines():
        if "GStreamer" in line:
            return "YES" in line
    return False


_NUM = re.compile(r"(\d+)")


class ImageFolderSource(FrameSource):
    """Image files of a folder in natural order. The index is the last number in the file name (so a
    missing file is a dropped frame), else the position; the time is index / fps, or from
    ``timestamps.txt`` / ``frames.csv`` lines ``index,t`` when the folder has one."""

    def __init__(self, folder: str | Path, fps: float | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise RingdotError(f"{folder}: not a folder of images")
        files = [p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
        if not files:
            raise RingdotError(f"{folder}: no image files ({', '.join(IMAGE_SUFFIXES)}) found")
        self.files = sorted(
            files, key=lambda p: [int(s) if s.isdigit() else s for s in _NUM.split(p.name)]
        )
        self.fps = fps
        self.length = len(self.files)
        self.times: dict[int, float] = {}
        for name in ("timestamps.txt", "frames.csv"):
            p = self.folder / name
            if p.exists():
                self.times = read_frame_times(p)
                break
        super().__init__()

    def _raw(self) -> Iterator[tuple[int, float, np.ndarray]]:
        for pos, path in enumerate(self.files):
            nums = _NUM.findall(path.stem)
            index = int(nums[-1]) if nums else pos
            if index in self.times:
                t = self.times[index]
            elif self.fps:
                t = index / self.fps
            else:
                t = float(index)
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            yield index, t, _gray(img, str(path))


class IteratorSource(FrameSource):
    """Adapter for in-process frames, e.g. ``Renderer(...).frames()``: items are ``(index, t, image,
    ...)`` tuples (extra items such as ground truth are ignored), :class:`Frame` objects, or objects
    with ``index``, ``t`` and ``image`` attributes."""

    def __init__(
        self, frames: Iterable, fps: float | None = None, length: int | None = None
    ) -> None:
        self.frames = frames
        self.fps = fps
        self.length = length
        super().__init__()

    def _raw(self) -> Iterator[tuple[int, float, np.ndarray]]:
        for item in self.frames:
            if isinstance(item, tuple):
                if len(item) < 3:
                    raise RingdotError("frame iterator: expected (index, t, image, ...) tuples")
                index, t, image = item[0], item[1], item[2]
            else:
                index, t, image = item.index, item.t, item.image
            yield int(index), float(t), _gray(np.asarray(image), "frame iterator")


def open_source(
    video: str | None = None,
    camera: int | None = None,
    fps: float | None = None,
    camera_model: object | None = None,
) -> FrameSource:
    """The source named on a command line: ``--video`` (file, image folder or GStreamer string) or
    ``--camera``. With ``--camera``, ``camera_model`` (camera.yaml) gives the exposure, gain, frame
    rate and size set on the device and checked (:mod:`ringdot.vision.camera_control`).
    """
    if (video is None) == (camera is None):
        raise RingdotError("give exactly one of --video or --camera")
    if camera is not None:
        settings = requested_settings(camera_model) if camera_model is not None else None
        return VideoCaptureSource(int(camera), fps=fps, settings=settings)
    assert video is not None
    if "!" not in video and Path(video).is_dir():
        return ImageFolderSource(video, fps=fps)
    return VideoCaptureSource(video, fps=fps)
