"""Live SPB drift monitor: each beacon's real samples per bit from its normal RUPSOOK packets,
its trend, and a warning before it leaves the robust band (eq. 5.14).

The frame-rate-adaptive decoder (:mod:`ringdot.protocol.rate_adaptive`) measures, per track, the
beacon's symbol rate on the camera clock, hence the slip c and SPB = 2/c (eq. 5.3, 5.21): no
service pattern is needed. A beacon oscillator that drifts (temperature, ageing) or a camera whose
frame rate drifts moves c; the RUPSOOK link is robust only for (1 + a_λ)/2 < c < 3/5 (1 − a_λ/3)
(eq. 5.14, a_λ = λ/T_B the unsafe width over the symbol period), i.e. for SPB between 2/c_max and
2/c_min (:func:`robust_spb_band`).

:class:`SpbDriftMonitor` keeps, per beacon, one mean SPB per ``bin_s`` seconds over the last
``window_s`` (the decoder's estimate lags by about half its fold window, ~5 s: nothing against
drifts over minutes) and fits a straight line (least squares, then once more without the bins
beyond 4 median absolute deviations). A beacon is reported

* ``outside``: its current SPB (the line at the latest time) is out of the band;
* ``leaving``: the trend is significant (|slope| > 3 standard errors) and reaches a band edge
  within ``horizon_s``;
* ``ok`` otherwise (``unknown`` until ``min_bins`` bins over ``min_span_s`` are in, unless the
  median of two or more bins is already outside).

``min_span_s`` defaults to 30 s, three fold windows: the estimate is a running fold, so its first
seconds are a smooth settling transient whose bins are correlated and fit a "significant" slope
(a 10 s clip of steady beacons warned of drifts of 0.1-0.2 SPB/min with a 3 s minimum).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .spb import DEFAULTS, c_range, unsafe_width_s


@dataclass(frozen=True)
class SpbBand:
    """The robust SPB band (eq. 5.14) of a RUPSOOK design."""

    low: float
    high: float

    def contains(self, spb: float) -> bool:
        return self.low < spb < self.high


def robust_spb_band(symbol_period_s: float, exposure_s: float | None = None) -> SpbBand:
    """SPB band of eq. 5.14 for symbol period T_B, with the unsafe width λ of the default link
    budget (:data:`ringdot.analysis.spb.DEFAULTS`; ``exposure_s`` the camera's, when given)."""
    budget = dict(DEFAULTS)
    if exposure_s is not None:
        budget["exposure_s"] = float(exposure_s)
    a = unsafe_width_s(**budget) / float(symbol_period_s)
    c_min, c_max, _ = c_range(a)
    return SpbBand(2.0 / c_max, 2.0 / c_min)


@dataclass(frozen=True)
class SpbTrend:
    """One beacon's SPB now, its trend and the band verdict."""

    beacon: int
    spb: float
    slope_per_s: float
    slope_std: float
    scatter: float  # rms of the bins about the line
    bins: int
    span_s: float
    band: SpbBand
    status: str  # "ok", "leaving", "outside" or "unknown"
    time_to_edge_s: float | None  # when leaving: seconds until the line crosses the band edge

    @property
    def warning(self) -> str | None:
        b = self.band
        if self.status == "outside":
            return (
                f"beacon {self.beacon}: SPB {self.spb:.3f} is outside the robust band"
                f" {b.low:.3f}-{b.high:.3f} (eq. 5.14)"
            )
        if self.status == "leaving":
            edge = b.high if self.slope_per_s > 0 else b.low
            return (
                f"beacon {self.beacon}: SPB {self.spb:.3f} drifts {self.slope_per_s * 60:+.4f}"
                f"/min and reaches the band edge {edge:.3f} in {self.time_to_edge_s / 60:.1f} min"
            )
        return None

    def to_json(self) -> dict[str, Any]:
        return {
            "spb": self.spb,
            "trend_per_min": self.slope_per_s * 60.0,
            "trend_std_per_min": self.slope_std * 60.0,
            "scatter": self.scatter,
            "bins": self.bins,
            "span_s": self.span_s,
            "band": [self.band.low, self.band.high],
            "status": self.status,
            "time_to_edge_s": self.time_to_edge_s,
        }


class SpbDriftMonitor:
    """Per-beacon SPB history and trend (see the module doc); :meth:`add` per measurement."""

    def __init__(
        self,
        band: SpbBand | Mapping[int, SpbBand],
        *,
        bin_s: float = 1.0,
        window_s: float = 3600.0,
        horizon_s: float = 1800.0,
        min_bins: int = 5,
        min_span_s: float = 30.0,
    ) -> None:
        self._band = band
        self.bin_s = float(bin_s)
        self.window_s = float(window_s)
        self.horizon_s = float(horizon_s)
        self.min_bins = int(min_bins)
        self.min_span_s = float(min_span_s)
        self._bins: dict[int, deque[list[float]]] = {}  # [bin index, sum, count]

    def add(self, beacon: int, t: float, spb: float) -> None:
        if not (math.isfinite(t) and math.isfinite(spb) and spb > 0):
            return
        k = math.floor(t / self.bin_s)
        q = self._bins.setdefault(int(beacon), deque())
        if q and q[-1][0] == k:
            q[-1][1] += spb
            q[-1][2] += 1
        elif not q or k > q[-1][0]:
            q.append([k, spb, 1])
        while q and (k - q[0][0]) * self.bin_s > self.window_s:
            q.popleft()

    def add_frame(self, t: float, measurements: Iterable[tuple[int, float]]) -> None:
        for beacon, spb in measurements:
            self.add(beacon, t, spb)

    def band_of(self, beacon: int) -> SpbBand:
        """The beacon's band (its own when the monitor was given one per beacon)."""
        if isinstance(self._band, SpbBand):
            return self._band
        return self._band[int(beacon)]

    @property
    def beacons(self) -> list[int]:
        return sorted(self._bins)

    def trend(self, beacon: int) -> SpbTrend | None:
        q = self._bins.get(int(beacon))
        if not q:
            return None
        band = self.band_of(beacon)
        t = (np.array([b[0] for b in q], dtype=float) + 0.5) * self.bin_s
        y = np.array([b[1] / b[2] for b in q])
        span = float(t[-1] - t[0])
        if len(t) < self.min_bins or span < self.min_span_s:
            # no trend yet, but a level already outside the band is worth saying
            level = float(np.median(y))
            status = "outside" if len(t) >= 2 and not band.contains(level) else "unknown"
            return SpbTrend(int(beacon), level, 0.0, math.inf, math.nan, len(t), span, band,
                            status, None)  # fmt: skip
        keep = np.ones(len(t), dtype=bool)
        for _ in range(2):
            slope, icpt = np.polyfit(t[keep], y[keep], 1)
            r = y - (slope * t + icpt)
            mad = float(np.median(np.abs(r[keep] - np.median(r[keep]))))
            new = np.abs(r) <= max(4.0 * 1.4826 * mad, 1e-9)
            if new.sum() < self.min_bins or np.array_equal(new, keep):
                break
            keep = new
        tk = t[keep]
        dof = max(int(keep.sum()) - 2, 1)
        scatter = float(np.sqrt(np.sum(r[keep] ** 2) / dof))
        sxx = float(np.sum((tk - tk.mean()) ** 2))
        slope_std = scatter / math.sqrt(sxx) if sxx > 0 else math.inf
        now = float(slope * t[-1] + icpt)
        status, to_edge = "ok", None
        if not band.contains(now):
            status = "outside"
        elif abs(slope) > 3.0 * slope_std:
            edge = band.high if slope > 0 else band.low
            to_edge = (edge - now) / slope
            if to_edge <= self.horizon_s:
                status = "leaving"
        return SpbTrend(int(beacon), now, float(slope), float(slope_std), scatter, len(t), span,
                        band, status, None if to_edge is None else float(to_edge))  # fmt: skip

    def trends(self) -> dict[int, SpbTrend]:
        return {b: tr for b in self.beacons if (tr := self.trend(b)) is not None}

    def warnings(self) -> list[str]:
        return [w for tr in self.trends().values() if (w := tr.warning) is not None]

    def summary(self) -> dict[str, Any]:
        """``{"beacons": {id: trend}, "warnings": [...]}`` for ``--json``."""
        trends = self.trends()
        return {
            "beacons": {str(b): tr.to_json() for b, tr in trends.items()},
            "warnings": [w for tr in trends.values() if (w := tr.warning) is not None],
        }
