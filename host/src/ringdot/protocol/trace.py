"""Edge traces: the LED levels of a beacon over time (docs/formats.md edge-trace format, SPEC §5).

:class:`EdgeTrace` holds edge times in seconds and the levels after each edge; a periodic trace (one
packet, ``period`` set) extends itself forever. :meth:`EdgeTrace.on_time` integrates it exactly over
many windows at once, which is what the camera model needs (eq. 2.3–2.4). The file format is read
and written by :mod:`ringdot.formats.trace`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ringdot.errors import RingdotError
from ringdot.protocol.edges import packet_edges
from ringdot.protocol.packet import Packet
from ringdot.protocol.timing import Timing


@dataclass
class EdgeTrace:
    """Edges ``t`` (K,) in seconds, strictly increasing; ``levels`` (K, 2) uint8 [ring, dot] after
    each edge.

    Before ``t[0]`` the levels of the first row hold (non-periodic); after the last edge its levels
    hold. With ``period`` (seconds) the pattern on [t[0], t[0] + period) repeats in both directions.
    """

    t: np.ndarray
    levels: np.ndarray
    period: float | None = None
    header: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.t = np.ascontiguousarray(self.t, dtype=np.float64).reshape(-1)
        self.levels = np.ascontiguousarray(self.levels, dtype=np.uint8).reshape(-1, 2)
        if self.t.size == 0:
            raise RingdotError("edge trace: at least one edge (the levels at t = 0) is needed")
        if self.levels.shape[0] != self.t.size:
            raise RingdotError(
                f"edge trace: {self.t.size} times but {self.levels.shape[0]} level rows"
            )
        if np.any(self.levels > 1):
            raise RingdotError("edge trace: levels must be 0 or 1")
        if not np.all(np.isfinite(self.t)) or np.any(np.diff(self.t) <= 0):
            raise RingdotError("edge trace: edge times must be finite and strictly increasing")
        if self.period is not None:
            self.period = float(self.period)
            if not self.period > 0 or self.t[-1] >= self.t[0] + self.period:
                raise RingdotError(
                    "edge trace: period must be positive and longer than the edge span"
                )
        lev = self.levels.astype(np.float64)
        dt = np.diff(self.t)
        self._cum = np.zeros((self.t.size, 2))
        if self.t.size > 1:
            self._cum[1:] = np.cumsum(lev[:-1] * dt[:, None], axis=0)
        self._lev = lev
        if self.period is not None:
            tail = self.t[0] + self.period - self.t[-1]
            self._cum_period = self._cum[-1] + lev[-1] * tail
        self.header = {str(k): str(v) for k, v in self.header.items()}

    # -- construction
    # ---------------------------------------------------------------------------------
    @classmethod
    def from_edges(
        cls,
        ticks: np.ndarray,
        levels: np.ndarray,
        clock_hz: float,
        *,
        period_ticks: float | None = None,
        header: dict[str, str] | None = None,
    ) -> EdgeTrace:
        """Trace from tick edges (as :func:`packet_edges` returns them)."""
        t = np.asarray(ticks, dtype=np.float64) / clock_hz
        period = None if period_ticks is None else period_ticks / clock_hz
        hdr = {"clock_hz": format_number(clock_hz)}
        hdr.update(header or {})
        return cls(t, levels, period, hdr)

    @classmethod
    def from_packet(cls, packet: Packet, timing: Timing) -> EdgeTrace:
        """Periodic trace of one packet, exact SPEC §4 edges; period = M·P (fractional ticks)."""
        ticks, levels = packet_edges(packet, timing, 1)
        period_ticks = packet.length * timing.symbol_period_q16 / 65536.0
        header = {
            "coding": packet.coding,
            "id": str(packet.beacon_id),
            "bits": str(packet.bits),
            "header": packet.header,
            "led_keys": packet.led_keys,
            "symbol_period_q16": str(timing.symbol_period_q16),
            "carrier_n": str(timing.carrier_n),
            "hf_half_period": str(timing.hf_half_period),
            "symbols": packet.symbols,
        }
        return cls.from_edges(
            ticks, levels, timing.clock_hz, period_ticks=period_ticks, header=header
        )

    # -- evaluation
    # -------------------------------------------------------------------------------------
    def _cum_at(self, x: np.ndarray) -> np.ndarray:
        """On-time integral from t[0] to x (x may be before t[0]: negative), no periodic wrap. (N,
        2)."""
        j = np.searchsorted(self.t, x, side="right") - 1
        j = np.clip(j, 0, self.t.size - 1)
        return self._cum[j] + self._lev[j] * (x - self.t[j])[:, None]

    def level_at(self, x: np.ndarray) -> np.ndarray:
        """Levels (N, 2) in effect at times ``x``."""
        x = np.atleast_1d(np.asarray(x, dtype=np.float64))
        if self.period is not None:
            x = self.t[0] + np.mod(x - self.t[0], self.period)
        j = np.clip(np.searchsorted(self.t, x, side="right") - 1, 0, self.t.size - 1)
        return self.levels[j]

    def on_time(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Exact fraction of [t0, t1] during which each LED is on, (N, 2); requires t1 > t0."""
        t0 = np.atleast_1d(np.asarray(t0, dtype=np.float64))
        t1 = np.atleast_1d(np.asarray(t1, dtype=np.float64))
        t0, t1 = np.broadcast_arrays(t0, t1)
        width = t1 - t0
        if np.any(~(width > 0)):
            raise RingdotError("on_time: every window needs t1 > t0")
        if self.period is None:
            total = self._cum_at(t1) - self._cum_at(t0)
        else:
            base = self.t[0]
            q0 = np.floor((t0 - base) / self.period)
            q1 = np.floor((t1 - base) / self.period)
            r0 = np.clip(t0 - base - q0 * self.period, 0.0, self.period)
            r1 = np.clip(t1 - base - q1 * self.period, 0.0, self.period)
            total = (
                (q1 - q0)[:, None] * self._cum_period
                + self._cum_at(base + r1)
                - self._cum_at(base + r0)
            )
        return np.clip(total / width[:, None], 0.0, 1.0)

    @property
    def duration(self) -> float:
        """Period if periodic, else the span of the edges."""
        return self.period if self.period is not None else float(self.t[-1] - self.t[0])


def format_number(x: float) -> str:
    """An integer-valued number without ``.0``, else its shortest exact repr (header values)."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))
