"""Reading what a simulator wrote: edge traces (SPEC §5) with their ticks recovered exactly, the trace a
running simulator is still writing (``FILE.part``), and beacon-avrsim's ``--bus-log``."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


def trace_ticks(path: Path) -> tuple[dict[str, str], np.ndarray, np.ndarray]:
    """(header, ticks (K,) int64, levels (K, 2) uint8) of a finished trace file. SPEC §5 writes
    t_ns = floor(tick * 1e9 / clock_hz + 1/2); the inverse in integers gives the tick exactly."""
    header: dict[str, str] = {}
    rows: list[tuple[int, int, int]] = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            for tok in line[1:].split():
                if "=" in tok:
                    k, v = tok.split("=", 1)
                    header[k] = v
        elif line.strip():
            t_ns, r, d = (int(x) for x in line.split())
            rows.append((t_ns, r, d))
    clock = int(header["clock_hz"])
    t_ns = np.array([r[0] for r in rows], dtype=np.int64)
    ticks = (t_ns * clock + 500_000_000) // 1_000_000_000
    levels = np.array([(r[1], r[2]) for r in rows], dtype=np.uint8).reshape(-1, 2)
    return header, ticks, levels


def merge_rows(
    segments: list[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate (ticks, levels) segments, dropping rows that do not change the levels."""
    ticks: list[int] = []
    levels: list[tuple[int, int]] = []
    for tk, lv in segments:
        for t, (r, d) in zip(tk.tolist(), lv.tolist(), strict=True):
            if levels and levels[-1] == (r, d):
                continue
            ticks.append(t)
            levels.append((r, d))
    return np.array(ticks, dtype=np.int64), np.array(levels, dtype=np.uint8).reshape(-1, 2)


def live_trace(trace: Path) -> Path:
    """The file a simulator is writing: FILE.part while it runs (renamed to FILE on exit)."""
    part = trace.with_name(trace.name + ".part")
    return part if part.exists() else trace


def trace_header(trace: Path) -> dict[str, str]:
    """``# key=value`` items of a (finished or live) trace file's header lines."""
    out: dict[str, str] = {}
    with open(live_trace(trace), encoding="ascii", errors="replace") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            for item in line[1:].split():
                k, sep, v = item.partition("=")
                if sep:
                    out[k] = v
    return out


def trace_edges_after(trace: Path, t_from_ns: int) -> int:
    """Number of edges in a (finished or live) trace at or after ``t_from_ns``: is it transmitting?"""
    n = 0
    with open(live_trace(trace), encoding="ascii", errors="replace") as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            parts = line.split()
            if len(parts) >= 3 and int(parts[0]) >= t_from_ns:
                n += 1
    return n


def read_bus_log(path: Path) -> list[tuple[int, str, list[str]]]:
    """Lines of a beacon-avrsim ``--bus-log`` file as (t_ns, kind, fields)."""
    out = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2:
            out.append((int(parts[0]), parts[1], parts[2:]))
    return out


def wait_trace_edges(trace: Path, more_than: int, timeout_s: float = 60.0) -> int:
    """Wait (wall clock, against a deadline) until a running simulator's live trace holds more than
    ``more_than`` edges, however slowly it runs; returns the count seen."""
    deadline = time.monotonic() + timeout_s
    n = 0
    while time.monotonic() < deadline:
        n = trace_edges_after(trace, 0) if live_trace(trace).exists() else 0
        if n > more_than:
            return n
        time.sleep(0.1)
    raise AssertionError(f"{trace} still has only {n} edges after {timeout_s} s")


def wait_simulated(bus_log: Path, after_last_reset_s: float, timeout_s: float = 60.0) -> None:
    """Wait (wall clock, against a deadline) until a running simulator's bus log shows
    ``after_last_reset_s`` simulated seconds after its last reset (its once-per-second heartbeat
    lines), however fast it runs."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        events = read_bus_log(bus_log) if bus_log.exists() else []
        resets = [t for t, kind, _ in events if kind == "reset"]
        seconds = [t for t, kind, _ in events if kind == "second"]
        start = resets[-1] if resets else 0
        if seconds and seconds[-1] - start >= after_last_reset_s * 1e9:
            return
        time.sleep(0.2)
    raise AssertionError(f"the simulator did not reach {after_last_reset_s} s after its last reset")
