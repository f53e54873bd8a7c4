"""A beacon configuration as the system tests state it (beacon-sim ``--set`` options, the persisted
holding registers, the Python reference edges of SPEC §4), and the host decoder reading a simulator's
trace through the camera model."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from ringdot import registers as regmap
from ringdot.formats.trace import read_trace
from ringdot.protocol import EdgeTrace, decode_samples, default_timing, encode
from ringdot.protocol.edges import packet_edges
from ringdot.protocol.timing import Timing
from ringdot.sampling import levels_for_keys, sample

CLOCK_HZ = regmap.CLOCK_HZ
FPS = 30.0
# Blob weights per key mapping (X = ring must read larger than Y = dot), as the host round-trip tests use.
WEIGHTS = {"ring_dot": (3.0, 1.0), "both": (1.0, 1.0), "ring": (1.0, 1.0)}


@dataclass
class Beacon:
    """A beacon configuration as beacon-sim's ``--set`` keys take it."""

    coding: str
    beacon_id: int
    bits: int
    header: str = "long"
    led_keys: str = "ring_dot"
    timing: Timing | None = None

    def __post_init__(self) -> None:
        if self.timing is None:
            spb = 3.6 if self.coding in ("rupsook", "spb") else None
            self.timing = default_timing(self.coding, FPS, self.bits, self.header, spb=spb)

    def set_args(self) -> list[str]:
        t = self.timing
        pairs = {
            "coding": self.coding,
            "beacon_id": self.beacon_id,
            "bits": self.bits,
            "header": self.header,
            "led_keys": self.led_keys,
            "symbol_period": t.symbol_period_q16,
            "carrier_n": t.carrier_n,
            "hf_half_period": t.hf_half_period,
        }
        out: list[str] = []
        for k, v in pairs.items():
            out += ["--set", f"{k}={v}"]
        return out

    def packet(self):
        keys = "ring_dot" if self.coding == "tupsook" else self.led_keys
        bid = self.beacon_id if self.coding not in ("spb", "steady", "off") else 0
        return encode(self.coding, bid, self.bits, header=self.header, led_keys=keys)

    def packet_ticks_q16(self) -> int:
        return self.packet().length * self.timing.symbol_period_q16

    def reference_edges(self, end_tick: int) -> tuple[np.ndarray, np.ndarray]:
        """Python's SPEC §4 edges of this beacon from tick 0, rows before ``end_tick``."""
        packets = (end_tick << 16) // self.packet_ticks_q16() + 2
        ticks, levels = packet_edges(self.packet(), self.timing, packets)
        keep = ticks < end_tick
        return ticks[keep], levels[keep]


def config_words(beacon: Beacon, address: int = 1) -> list[int]:
    """The 15 persisted holding registers for a beacon (register map of protocol/registers.yaml)."""
    e = regmap.ENUMS
    t = beacon.timing
    p = t.symbol_period_q16
    values = {
        "beacon_id": beacon.beacon_id,
        "id_bits": beacon.bits,
        "coding": e["coding"][beacon.coding],
        "header": e["header"][beacon.header],
        "led_keys": e["led_keys"][beacon.led_keys],
        "carrier_n": t.carrier_n,
        "hf_half_period": t.hf_half_period,
        "fps_nominal": 3000,
        "osccal": 65535,
        "modbus_address": address,
        "baud": 192,
        "parity": 2,
    }
    words = [0] * 15
    for name, reg in regmap.HOLDING.items():
        if name == "symbol_period":
            words[reg.address : reg.address + 3] = [
                (p >> 32) & 0xFFFF,
                (p >> 16) & 0xFFFF,
                p & 0xFFFF,
            ]
        elif name in values and reg.address < 15:
            words[reg.address] = values[name]
    return words


def ideal_start(
    trace: EdgeTrace,
    t0: float,
    span: float,
    fps: float = FPS,
    exposure_s: float = 100e-6,
) -> float:
    """A start time in [t0, t0 + 1/fps) at which no exposure window of a ``span``-long capture straddles an
    edge of a carrier (at an exact frame rate the sampling phase never moves; a phase on an edge would stay)."""
    t_cam = 1.0 / fps
    k = np.arange(int(span * fps))
    for d in np.linspace(0.0, t_cam, 257)[:-1]:
        t = t0 + d + k * t_cam
        f = trace.on_time(t - exposure_s, t)
        dist = np.min(np.abs(f[..., None] - np.array([0.0, 0.5, 1.0])), axis=-1)
        if np.all(dist < 0.02):
            return t0 + d
    raise AssertionError("no ideal sampling phase found")


def decode_trace(path: Path, beacon: Beacon, t0: float, t1: float, fps: float = FPS) -> list[int]:
    """IDs the host decoder finds in camera samples of the trace between t0 and t1 (seconds)."""
    trace = read_trace(path)
    keys = "ring_dot" if beacon.coding == "tupsook" else beacon.led_keys
    w = WEIGHTS[keys]
    low, high = levels_for_keys(keys, 40.0, 160.0, w)
    n = int((t1 - t0) * fps) - 1
    start = t0 if beacon.coding == "rupsook" else ideal_start(trace, t0, n / fps, fps)
    x, _ = sample(trace, n, fps, exposure_s=100e-6, low=low, high=high, weights=w, start_s=start)
    return [d.id for d in decode_samples(beacon.coding, beacon.bits, x, header=beacon.header)]
