"""Edge-trace files (docs/formats.md, SPEC §5): ``# key=value`` header lines, then ``t_ns ring dot``
per edge. The model, :class:`~ringdot.protocol.trace.EdgeTrace`, lives in :mod:`ringdot.protocol`.

Reader rules:

* header tokens ``key=value`` anywhere in ``#`` lines; ``clock_hz`` is required (positive,
  finite), ``period_s`` optional (seconds);
* edge lines are three integers: ``t_ns`` (0..2^63-1, not decreasing) and the levels 0/1 after the
  edge; a repeated ``t_ns`` replaces the previous levels (the firmware logs glitch-free updates so);
* at least one edge; ticks are recovered exactly as ``rint(t_ns * clock_hz / 1e9)`` and must be
  strictly increasing;
* text rules of :mod:`ringdot.formats._text`; the file is streamed (traces can be long).

:class:`TraceTail` reads a trace while a simulator is still writing it, with the same line rules.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ringdot.errors import FormatError, RingdotError
from ringdot.fileio import write_text
from ringdot.formats._text import iter_lines, show
from ringdot.protocol.trace import EdgeTrace, format_number

T_NS_MAX = 2**63 - 1
_EDGE = "expected 't_ns ring dot' (three integers)"


def _t_ns(tick: int, clock_hz: float) -> int:
    """floor(tick·10^9 / clock + 1/2) (SPEC §5), exact for integer clocks."""
    if float(clock_hz).is_integer():
        c = int(clock_hz)
        return (2 * tick * 1_000_000_000 + c) // (2 * c)
    return int(math.floor(tick * 1e9 / clock_hz + 0.5))


def write_trace(path: str | os.PathLike, trace: EdgeTrace, clock_hz: float) -> None:
    """Write ``trace`` atomically; edge times are rounded to ticks of ``clock_hz``."""
    if not (clock_hz > 0 and math.isfinite(clock_hz)):
        raise RingdotError(f"write_trace: expected a positive clock_hz, got {clock_hz!r}")
    header = dict(trace.header)
    header["clock_hz"] = format_number(clock_hz)
    for key in ("coding", "id", "bits"):
        header.setdefault(key, "unknown" if key == "coding" else "0")
    if trace.period is not None:
        header["period_s"] = repr(trace.period)
    lines = [f"# {k}={v}" for k, v in header.items() if " " not in str(v) and "=" not in k]
    ticks = np.rint(trace.t * clock_hz).astype(np.int64)
    if np.any(np.diff(ticks) <= 0):
        raise RingdotError("write_trace: two edges fall on the same tick of clock_hz")
    for tk, (r, d) in zip(ticks.tolist(), trace.levels.tolist(), strict=True):
        lines.append(f"{_t_ns(tk, clock_hz)} {r} {d}")
    write_text(path, "\n".join(lines) + "\n")


def _header_number(src: str, header: dict[str, str], lines: dict[str, int], key: str) -> float:
    try:
        val = float(header[key])
    except ValueError:
        val = math.nan
    if not (val > 0 and math.isfinite(val)):
        raise FormatError(
            src, lines[key], f"expected {key}= a positive number, got {show(header[key])}"
        )
    return val


def _header_tokens(line: str) -> list[tuple[str, str]]:
    """``key=value`` tokens of a ``#`` line."""
    out = []
    for tok in line[1:].split():
        key, sep, val = tok.partition("=")
        if sep:
            out.append((key, val))
    return out


def _edge(src: str, lineno: int, line: str) -> tuple[int, int, int]:
    """(t_ns, ring, dot) of an edge line."""
    parts = line.split()
    if len(parts) != 3 or not all(p.isdigit() and len(p) <= 19 for p in parts):
        raise FormatError(src, lineno, f"{_EDGE}, got {show(line)}")
    t_ns, r, d = (int(p) for p in parts)
    if r > 1 or d > 1 or t_ns > T_NS_MAX:
        raise FormatError(
            src, lineno, f"expected levels 0 or 1 and t_ns below 2^63, got {show(line)}"
        )
    return t_ns, r, d


def read_trace(path: str | os.PathLike) -> EdgeTrace:
    """Read an edge-trace file (rules in the module doc)."""
    src = str(path)
    header: dict[str, str] = {}
    header_line: dict[str, int] = {}
    rows: list[tuple[int, int, int]] = []
    for lineno, raw in iter_lines(path):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            for key, val in _header_tokens(line):
                header[key] = val
                header_line[key] = lineno
            continue
        t_ns, r, d = _edge(src, lineno, line)
        if rows and t_ns < rows[-1][0]:
            raise FormatError(
                src, lineno, f"expected edge times not to decrease ({t_ns} < {rows[-1][0]})"
            )
        if rows and t_ns == rows[-1][0]:
            rows[-1] = (t_ns, r, d)
        else:
            rows.append((t_ns, r, d))
    if "clock_hz" not in header:
        raise FormatError(src, None, "expected a '# clock_hz=...' header line")
    clock = _header_number(src, header, header_line, "clock_hz")
    period = None
    if "period_s" in header:
        period = _header_number(src, header, header_line, "period_s")
    if not rows:
        raise FormatError(src, None, "expected edge lines ('t_ns ring dot') after the header")
    t_ns_arr = np.array([r[0] for r in rows], dtype=np.float64)
    ticks = np.rint(t_ns_arr * clock / 1e9)
    if np.any(np.diff(ticks) <= 0):
        raise FormatError(src, None, "expected edges on distinct ticks of clock_hz")
    levels = np.array([(r[1], r[2]) for r in rows], dtype=np.uint8)
    try:
        return EdgeTrace(ticks / clock, levels, period, header)
    except RingdotError as exc:
        raise FormatError(src, None, f"expected a consistent trace ({exc})") from None


class TraceTail:
    """Incremental reader of an edge trace a simulator is still writing (``FILE.part`` until the
    simulator renames it to ``FILE`` on exit): each :meth:`poll` takes the complete lines appended
    since the last one, with the rules of :func:`read_trace` line by line."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = str(path)
        self.header: dict[str, str] = {}
        self._t: list[int] = []
        self._lv: list[tuple[int, int]] = []
        self._pending = b""
        self._pos = 0
        self._lineno = 0

    def poll(self) -> None:
        """Take whatever complete lines were appended since the last poll."""
        path = self.path
        if not os.path.exists(path) and os.path.exists(path + ".part"):
            path = path + ".part"
        try:
            with open(path, "rb") as fh:
                fh.seek(self._pos)
                chunk = fh.read()
                self._pos = fh.tell()
        except FileNotFoundError:
            return
        *lines, self._pending = (self._pending + chunk).split(b"\n")
        for raw in lines:
            self._lineno += 1
            if b"\x00" in raw:
                raise FormatError(path, self._lineno, "expected text, found a NUL byte")
            try:
                line = raw.decode("utf-8").strip()
            except UnicodeDecodeError:
                raise FormatError(path, self._lineno, "expected UTF-8 text") from None
            if not line:
                continue
            if line.startswith("#"):
                self.header.update(_header_tokens(line))
                continue
            t_ns, r, d = _edge(path, self._lineno, line)
            if self._t and t_ns < self._t[-1]:
                raise FormatError(path, self._lineno, "expected edge times not to decrease")
            self._t.append(t_ns)
            self._lv.append((r, d))

    @property
    def last_ns(self) -> int | None:
        return self._t[-1] if self._t else None

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge times (ns) and levels (K, 2) [ring, dot] read so far."""
        t = np.asarray(self._t, dtype=np.int64)
        return t, np.asarray(self._lv, dtype=np.uint8).reshape(-1, 2)
