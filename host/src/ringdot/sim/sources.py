"""Light sources for the renderer: firmware edge traces from a folder, or the Python encoders.

Both are ``ringdot.protocol.trace.EdgeTrace`` objects (``read_trace`` for beacon-sim output,
``EdgeTrace.from_packet(program.packet(id), program.timing)`` for the encoders); the renderer only
uses their ``on_time(t0, t1) -> (N, 2)`` on-fractions of ring and dot.
"""

from __future__ import annotations

import os
from pathlib import Path

from ringdot.errors import RingdotError
from ringdot.formats.trace import read_trace
from ringdot.protocol.trace import EdgeTrace
from ringdot.site import Site

TRACE_PATTERNS = ("*.trace", "*.txt", "*.edges")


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
    """A periodic source per site beacon from the Python encoders: each beacon's
    :meth:`~ringdot.site.Site.program_of`, designed for ``fps_nominal`` (default the site's)."""
    out: dict[int, EdgeTrace] = {}
    for b in site.beacons:
        program = site.program_of(b.id, fps_nominal)
        out[b.id] = EdgeTrace.from_packet(program.packet(b.id), program.timing)
    return out
