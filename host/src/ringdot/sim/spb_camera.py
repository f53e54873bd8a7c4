"""The simulated camera of the SPB bench: a camera model (:func:`ringdot.sampling.sample`)
watching a beacon whose light is known as an edge trace, as a
:class:`~ringdot.device.spb_sources.SampleSource`.

The light is either the edge trace a running simulator writes in real time
(:func:`trace_file_camera`, ``--sim-camera trace=FILE``), or the program read back from the beacon
over Modbus (:func:`config_camera`), sampled at a camera rate of its own (e.g. 29.97 fps for a
30 fps design). Frame k of a record exposes [t_k, t_k + S] (the convention of
:func:`ringdot.sampling.exposure_window`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ringdot import sampling
from ringdot.device.spb_sources import SampleSource
from ringdot.errors import DeviceError, RingdotError
from ringdot.formats.trace import TraceTail
from ringdot.protocol.program import encode
from ringdot.protocol.registry import get_coding
from ringdot.protocol.timing import Timing
from ringdot.protocol.trace import EdgeTrace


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


def edges_to_trace(t_ns: np.ndarray, levels: np.ndarray, first_s: float, last_s: float) -> Any:
    """The part of an edge list around [first_s, last_s] as an
    :class:`~ringdot.protocol.trace.EdgeTrace`."""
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
        if self._t0 is None:
            self.start()
        assert self._t0 is not None
        # exposure windows [t, t + S] (ringdot.sampling.exposure_window) of the frames asked for
        first = self._t0 + self._frame / self.cam.fps
        need_end = self._t0 + (self._frame + n_frames) / self.cam.fps + self.cam.exposure_s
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
    coding = str(config["coding"])
    beacon_id = int(config["beacon_id"]) if get_coding(coding).carries_id else 0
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
