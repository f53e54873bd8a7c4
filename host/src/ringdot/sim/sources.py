"""Light sources for the renderer: firmware edge traces from a folder, or the Python encoders.

Both are ``ringdot.protocol.trace.EdgeTrace`` objects (``read_trace`` for beacon-sim output,
``EdgeTrace.from_packet(encode(...), default_timing(...))`` for the encoders); the renderer only
uses their ``on_time(t0, t1) -> (N, 2)`` on-fractions of ring and dot.
"""

from __future__ import annotations

import os
from pathlib import Path

from ringdot.errors import RingdotError
from ringdot.formats.trace import read_trace
from ringdot.protocol import Timing, default_timing, encode
from ringdot.protocol.trace import EdgeTrace
from ringdot.site import Site

TRACE_PATTERNS = ("*.trace", "*.txt", "*.edges")


def default_led_keys(coding: str) -> str:
    """Keys a coding uses when the site does not say: ring_dot where SPEC §3 allows, else both."""
    return "ring_dot" if coding in ("rupsook", "tupsook") else "both"


def trace_id(trace: EdgeTrace, path: str | os.PathLike) -> int:
    """The beacon id of a trace, from its ``# id=`` header."""
    try:
        return int(trace.header["id"])
    except (KeyError, ValueError):
        raise RingdotError(f"{path}: edge trace header has no integer id=") from None


def load_trace_sources(directory: str | os.PathLike, site: Site) -> dict[int, EdgeTrace]:
    """Every edge trace in ``directory`` (``*.trace``, ``*.txt``, ``*.edges``), keyed by header id.

    Each id must be a beacon of the site and appear once; beacons without a trace are not drawn.
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise RingdotError(f"{folder}: expected a folder of edge traces")
    files = sorted({p for pat in TRACE_PATTERNS for p in folder.glob(pat)})
    if not files:
        raise RingdotError(f"{folder}: no edge traces (*.trace, *.txt, *.edges)")
    out: dict[int, EdgeTrace] = {}
    origin: dict[int, Path] = {}
    known = site.by_id
    for path in files:
        trace = read_trace(path)
        bid = trace_id(trace, path)
        if bid not in known:
            raise RingdotError(f"{path}: id={bid} is not a beacon of the site")
        if bid in out:
            raise RingdotError(f"{path}: id={bid} already comes from {origin[bid]}")
        out[bid] = trace
        origin[bid] = path
    return out


def trace_end_s(trace: EdgeTrace) -> float:
    """Time of a trace's last edge (inf for periodic traces)."""
    return float("inf") if trace.period is not None else float(trace.t[-1])


def short_traces(sources: dict[int, EdgeTrace], end_s: float) -> list[int]:
    """Ids whose (non-periodic) trace has its last edge before ``end_s``: the renderer then holds
    the last levels, which is only right for a beacon that really stopped changing."""
    return sorted(bid for bid, tr in sources.items() if trace_end_s(tr) < end_s)


def encoder_sources(site: Site, fps_nominal: float | None = None) -> dict[int, EdgeTrace]:
    """A periodic source per site beacon from the Python encoders (coding, bits, header, timing
    from the site's protocol defaults; ``symbol_period_s`` overrides the derived symbol period)."""
    proto = site.protocol
    fps = proto.fps_nominal if fps_nominal is None else fps_nominal
    out: dict[int, EdgeTrace] = {}
    for b in site.beacons:
        coding = b.coding or proto.coding
        keys = b.led_keys or proto.led_keys or default_led_keys(coding)
        packet = encode(coding, b.id, proto.bits, header=proto.header, led_keys=keys)
        timing = default_timing(coding, fps, proto.bits, proto.header)
        if proto.symbol_period_s is not None:
            timing = Timing.from_seconds(
                proto.symbol_period_s,
                clock_hz=timing.clock_hz,
                carrier_n=timing.carrier_n,
                hf_half_period=timing.hf_half_period,
            )
        out[b.id] = EdgeTrace.from_packet(packet, timing)
    return out
