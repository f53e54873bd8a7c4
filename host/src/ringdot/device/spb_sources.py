"""Where the SPB bench gets its per-frame samples: files, videos, cameras, or a simulated camera.

:class:`SampleSource` is the one interface the measurement and the closed-loop calibration use:
``start()`` begins a fresh record (nothing taken before the call is returned), ``read(n)`` returns
the next ``n`` consecutive frames as one scalar each. Implementations:

* :class:`ArraySource` — a samples file (one value per line, optional ``# fps=`` header) or an
  array;
* :class:`VideoSource` — an OpenCV capture (video file, camera index, GStreamer string); the scalar
  of a frame is the sum of the grey levels inside the ROI, or inside the brightest blob's box when
  no ROI is given (deliberately simple and independent of the vision pipeline);
* :class:`VideoCommandSource` — runs a recording command (``{out}``, ``{frames}`` placeholders) per
  record;
* :class:`SimulatedCamera` — a camera model (``ringdot.sampling.sample``) observing a beacon: either
  the edge trace a running simulator writes in real time (``trace=FILE``), or the program read back
  from the beacon over Modbus, at a camera rate of its own (e.g. 29.97 fps for a 30 fps design).
"""

from __future__ import annotations

import math
import os
import shlex
import subprocess
import tempfile
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ringdot.errors import DeviceError, FormatError, RingdotError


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


def load_samples(path: str) -> tuple[np.ndarray, float | None]:
    """Read a samples file (DESIGN.md): a number per line, ``#`` comments, optional ``# fps=F``."""
    values: list[float] = []
    fps: float | None = None
    with open(path, encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, start=1):
            text = line.strip()
            if not text:
                continue
            if text.startswith("#"):
                for item in text[1:].split():
                    if item.startswith("fps="):
                        try:
                            fps = float(item[4:])
                        except ValueError:
                            raise FormatError(
                                path, lineno, f"a number after fps=, got {item[4:]!r}"
                            ) from None
                        if not fps > 0:
                            raise FormatError(path, lineno, f"a positive fps, got {item[4:]!r}")
                continue
            try:
                v = float(text.split()[0])
            except ValueError:
                raise FormatError(path, lineno, f"one number per line, got {text[:30]!r}") from None
            if not math.isfinite(v):
                raise FormatError(path, lineno, f"a finite number, got {text[:30]!r}")
            values.append(v)
    if not values:
        raise FormatError(path, None, "at least one sample value")
    return np.asarray(values, dtype=float), fps


class ArraySource(SampleSource):
    """Samples already recorded (a file or an array); ``read`` walks through them once."""

    def __init__(self, samples: np.ndarray, fps: float | None = None) -> None:
        self._x = np.asarray(samples, dtype=float).ravel()
        self._pos = 0
        self.fps = fps

    @classmethod
    def from_file(cls, path: str, fps: float | None = None) -> ArraySource:
        x, file_fps = load_samples(path)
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


# -------------------------------------------------------------------------------------------
# simulation


@dataclass(frozen=True)
class CameraSettings:
    """Simulated camera: real frame rate, exposure, amplitudes, noise (eq. 2.3–2.5)."""

    fps: float = 29.97
    exposure_s: float = 100e-6
    low: float = 40.0
    high: float = 160.0
    noise: float = 1.0
    seed: int = 1
    # : contributions of ring and dot to the scalar (their lit areas: annulus 60-80 mm vs 20 mm
    # disc ≈ 7 : 1),
    #: so that ring_dot keys (X = ring, Y = dot) give different levels
    weights: tuple[float, float] = (7.0, 1.0)

    @classmethod
    def parse(cls, text: str) -> tuple[CameraSettings, str | None]:
        """``fps=29.97,exposure=1e-4,noise=1,low=40,high=160,seed=1[,trace=FILE]``."""
        fields: dict[str, Any] = {}
        trace = None
        names = {
            "fps": "fps",
            "exposure": "exposure_s",
            "low": "low",
            "high": "high",
            "noise": "noise",
            "seed": "seed",
        }
        for item in filter(None, (s.strip() for s in text.split(","))):
            key, sep, value = item.partition("=")
            if not sep:
                raise RingdotError(f"--sim-camera: expected key=value items, got {item!r}")
            if key == "trace":
                trace = value
                continue
            if key not in names:
                raise RingdotError(
                    f"--sim-camera: unknown key {key!r} (known: trace, {', '.join(names)})"
                )
            try:
                fields[names[key]] = int(value) if key == "seed" else float(value)
            except ValueError:
                raise RingdotError(f"--sim-camera: {key} expects a number, got {value!r}") from None
        s = cls(**fields)
        if not s.fps > 0 or not s.exposure_s > 0:
            raise RingdotError("--sim-camera: fps and exposure must be positive")
        return s, trace


class TraceTail:
    """Incremental reader of an edge trace file a simulator is still writing (DESIGN.md)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.header: dict[str, str] = {}
        self._t: list[int] = []
        self._lv: list[int] = []
        self._buf = ""
        self._pos = 0

    def poll(self) -> None:
        """Take whatever complete lines were appended since the last poll."""
        path = self.path
        if not os.path.exists(path) and os.path.exists(path + ".part"):
            path = path + ".part"  # beacon-sim writes FILE.part while running, renames it on exit
        try:
            with open(path, encoding="ascii", errors="replace") as fh:
                fh.seek(self._pos)
                chunk = fh.read()
                self._pos = fh.tell()
        except FileNotFoundError:
            return
        if not chunk:
            return
        data = self._buf + chunk
        lines = data.split("\n")
        self._buf = lines.pop()  # a partial last line waits for the next poll
        for line in lines:
            line = line.strip()
            if not line:
                continue
            if line.startswith("#"):
                for item in line[1:].split():
                    k, sep, v = item.partition("=")
                    if sep:
                        self.header[k] = v
                continue
            parts = line.split()
            if len(parts) < 3:
                continue
            self._t.append(int(parts[0]))
            self._lv.append(int(parts[1]) | (int(parts[2]) << 1))

    @property
    def last_ns(self) -> int | None:
        return self._t[-1] if self._t else None

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge times (ns) and levels (K, 2) [ring, dot] read so far."""
        t = np.asarray(self._t, dtype=np.int64)
        lv = np.asarray(self._lv, dtype=np.int64)
        return t, np.column_stack((lv & 1, (lv >> 1) & 1)).astype(np.uint8)


def edges_to_trace(t_ns: np.ndarray, levels: np.ndarray, first_s: float, last_s: float) -> Any:
    """The part of an edge list around [first_s, last_s] as an
    :class:`~ringdot.protocol.trace.EdgeTrace`."""
    from ringdot.protocol.trace import EdgeTrace

    t = np.asarray(t_ns, dtype=np.int64)
    lo = max(int(np.searchsorted(t, int(first_s * 1e9), side="right")) - 1, 0)
    hi = int(np.searchsorted(t, int(last_s * 1e9) + 1, side="right"))
    return EdgeTrace(t[lo:hi] / 1e9, np.asarray(levels)[lo:hi])


class SimulatedCamera(SampleSource):
    """A camera model looking at a beacon whose light is known as an edge trace.

    ``trace_now(first_s, last_s)`` returns an :class:`~ringdot.protocol.trace.EdgeTrace` covering
    (at least) that span when available and the beacon time "now" in seconds (how far the light is
    known). With a trace file being written by a real-time simulator "now" is its newest edge, so
    ``read`` waits (wall clock) until the simulator has produced the frames' time span; with a
    program read back from the beacon "now" is infinite.
    """

    def __init__(
        self,
        cam: CameraSettings,
        trace_now: Callable[[float, float], tuple[Any, float]],
        settle_s: float = 0.3,
        wait_s: float = 30.0,
        realtime: bool = True,
        on_start: Callable[[], float] | None = None,
    ) -> None:
        self.cam = cam
        self.fps = cam.fps
        self._trace_now = trace_now
        self._on_start = on_start
        self.settle_s = settle_s
        self.wait_s = wait_s
        self.realtime = realtime
        self._t0: float | None = None
        self._frame = 0
        self._records = 0

    def start(self) -> None:
        """A fresh record that starts well after the newest edge seen now.

        A change made just before (``apply``) takes effect at the next packet end, and a simulator's
        trace file lags its clock by up to one output buffer (a few hundred ms), so the record
        begins ``2·settle_s`` after the newest edge seen ``settle_s`` after the call.
        """
        self._records += 1
        if self._on_start is not None:
            self._t0 = self._on_start()
        else:
            if self.realtime:
                time.sleep(self.settle_s)
            _, now = self._trace_now(0.0, 0.0)
            self._t0 = now + 2.0 * self.settle_s
        self._frame = 0

    def read(self, n_frames: int) -> np.ndarray:
        from ringdot import sampling

        if self._t0 is None:
            self.start()
        assert self._t0 is not None
        first = self._t0 + self._frame / self.cam.fps - self.cam.exposure_s
        need_end = self._t0 + (self._frame + n_frames) / self.cam.fps
        deadline = time.monotonic() + self.wait_s + n_frames / self.cam.fps
        while True:
            trace, now = self._trace_now(first, need_end)
            if now >= need_end:
                break
            if not self.realtime or time.monotonic() > deadline:
                raise DeviceError(
                    f"simulated camera: the beacon's light is known up to {now:.3f} s, the "
                    "frames need "
                    f"{need_end:.3f} s (simulator not running in real time, or the beacon is not "
                    "transmitting)"
                )
            time.sleep(min(0.2, max(0.02, need_end - now)))
        rng = np.random.default_rng([self.cam.seed, self._records, self._frame])
        x, _ = sampling.sample(
            trace,
            n_frames,
            self.cam.fps,
            exposure_s=self.cam.exposure_s,
            start_s=self._t0 + self._frame / self.cam.fps,
            low=self.cam.low,
            high=self.cam.high,
            weights=self.cam.weights,
            noise_sigma=self.cam.noise,
            rng=rng,
        )
        self._frame += n_frames
        return np.asarray(x, dtype=float)


def trace_file_camera(path: str, cam: CameraSettings, realtime: bool = True) -> SimulatedCamera:
    """A simulated camera watching the trace a running simulator writes (``--trace``)."""
    tail = TraceTail(path)

    def trace_now(first_s: float, last_s: float) -> tuple[Any, float]:
        tail.poll()
        t, lv = tail.arrays()
        if t.size == 0:
            return None, 0.0
        now = t[-1] / 1e9
        if last_s <= first_s or now < last_s:
            return None, now
        return edges_to_trace(t, lv, first_s, last_s), now

    return SimulatedCamera(cam, trace_now, realtime=realtime)


def program_trace(config: dict[str, Any], clock_hz: float) -> Any:
    """Periodic :class:`~ringdot.protocol.trace.EdgeTrace` of a program (typed register values)."""
    from ringdot.protocol.packet import encode
    from ringdot.protocol.timing import Timing
    from ringdot.protocol.trace import EdgeTrace

    coding = str(config["coding"])
    beacon_id = 0 if coding in ("spb", "steady", "off") else int(config["beacon_id"])
    packet = encode(
        coding,
        beacon_id,
        int(config["id_bits"]),
        header=str(config["header"]),
        led_keys=str(config["led_keys"]),
    )
    timing = Timing(
        clock_hz=clock_hz,
        symbol_period_q16=int(config["symbol_period"]),
        carrier_n=int(config["carrier_n"]),
        hf_half_period=int(config["hf_half_period"]),
    )
    return EdgeTrace.from_packet(packet, timing)


def config_camera(client: Any, cam: CameraSettings) -> SimulatedCamera:
    """A simulated camera observing the program the beacon reports over Modbus.

    The program is read back at every record. No waiting: the light is periodic and known for all
    time. Each record starts at a fresh random phase.
    """
    from ringdot import registers as regmap

    state: dict[str, Any] = {"trace": None}
    rng = np.random.default_rng(cam.seed)
    names = [
        "coding",
        "beacon_id",
        "id_bits",
        "header",
        "led_keys",
        "symbol_period",
        "carrier_n",
        "hf_half_period",
    ]

    def on_start() -> float:
        config = {n: client.read(n) for n in names}
        state["trace"] = program_trace(config, regmap.CLOCK_HZ)
        return float(rng.uniform(0.0, 10.0))

    def trace_now(first_s: float, last_s: float) -> tuple[Any, float]:
        return state["trace"], math.inf

    return SimulatedCamera(cam, trace_now, realtime=False, on_start=on_start)
