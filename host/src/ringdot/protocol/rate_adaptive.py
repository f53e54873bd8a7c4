"""Frame-rate-adaptive RUPSOOK decoding: each track measures its own beacon-relative sampling rate.

Why: the run-length rules R1–R3 (SPEC §6.5.2) assume SPB ≈ 2/c (eq. 5.21). A camera whose frame
rate is off by ε changes the slip to c' = T̃_CAM/T_B − M ≈ c − (M + c)·ε (eq. 5.23): at M = 17,
ε = ±1 % moves SPB from 3.6 to 2.7 or 5.3, outside the band the fixed run rules decode. Beacon
clock errors (±500 ppm) add to ε.

How: the beacon repeats its packet of M symbols with period M·T_B. Sample k, taken at camera time
t_k (the frame time stamp, so a dropped frame is a gap, not a reset), sees the packet at phase
φ_k = (f · t_k + φ_0) mod M symbols, f = 1/T_B the beacon's symbol rate as the camera clock sees
it — the equivalent-time sampling of eq. 5.3–5.4, with δ_E = c·T_B per frame. f is unknown to
within the relative ``rate_tolerance`` around the nominal 1/T_B. For every candidate f on a grid
fine enough that the phase error stays below a fifth of a symbol over the window, the normalised
samples are folded into ``BINS_PER_SYMBOL`` bins per symbol and the soft disagreement with each
bin's majority level is summed (a phase-dispersion search); the best candidate gives the folded
packet. Its symbols are read from the folded bins, and a packet is reported only when

* the fold explains the samples (disagreement ≤ ``max_disagreement`` of the samples),
* the folded symbols form exactly one header and B Manchester pairs (eq. 5.1, 5.2) with a valid
  ending (parse rules of :func:`ringdot.protocol.rupsook.parse_segment`),
* every symbol was seen in at least two different packet repetitions (the repetition check that
  takes the place of the consecutive-packet confirmation of the run-length decoder).

One detection is reported per packet period of new samples, so the identifier's vote counting and
confirmation work as with the run-length decoder. Once a track is locked the search runs only near
the locked rate (a full search again when that fails).
"""

from __future__ import annotations

import math
import re

import numpy as np

from ringdot.analysis.spb import default_spb, slip_symbol_period
from ringdot.errors import RingdotError
from ringdot.protocol.detection import Detection
from ringdot.protocol.rupsook import (
    RupsookDecoder,
    header_symbols,
    packet_length,
    parse_segment,
)

BINS_PER_SYMBOL = 8
#: largest phase error (symbols) the rate grid may leave at the ends of the window
PHASE_STEP = 0.2
#: the same for the coarse grid of a full search, and how many coarse minima are refined
COARSE_STEP = 0.5
REFINE_CANDIDATES = 4
#: bins per symbol of the coarse grid: its phase error is up to half a symbol anyway, and the
# fold's cost grows with the bins (the coarse grid is most of a full search)
COARSE_BINS = 4
#: slowest slip (symbols per frame) decoded: a packet then takes M / 0.15 frames to sweep
SLIP_FLOOR = 0.15
#: longest stretch of samples folded, and the recent stretch searched at every stride
DEFAULT_WINDOW_S = 10.0
SHORT_WINDOW_S = 4.0
#: slope of the soft level around the threshold: |z − ½| > 1/(2·SOFT_GAIN) is a clear level
SOFT_GAIN = 2.5
DEFAULT_RATE_TOLERANCE = 0.04
#: relative packet-length band (samples) in which the run-length rules decode (early path)
RUN_LENGTH_BAND = 0.06
#: failed searches near the locked rate before a track is searched over the whole grid again
LOCK_MISSES = 3
"""Relative error of the beacon symbol rate seen by the camera clock that the search covers:
camera frame-rate error ±3 %, beacon clock ±500 ppm, with margin."""


def nominal_symbol_period(fps: float, bits: int, header: str, spb: float | None = None) -> float:
    """T_B of the default slip design (eq. 5.3, 5.21) for a camera at ``fps``."""
    m = packet_length(bits, header)
    return slip_symbol_period(fps, m, default_spb(fps, m) if spb is None else spb)


def normalise(x: np.ndarray, half_width: int) -> np.ndarray:
    """Samples scaled to [0, 1] between the running min and max of a centred window of
    2·``half_width`` + 1 samples (the adaptive threshold of eq. 5.18–5.20, centred because the
    whole window is at hand)."""
    from numpy.lib.stride_tricks import sliding_window_view

    h = max(1, int(half_width))
    pad = np.pad(x, h, mode="edge")
    view = sliding_window_view(pad, 2 * h + 1)
    lo, hi = view.min(axis=1), view.max(axis=1)
    span = hi - lo
    z = np.where(span > 0, (x - lo) / np.where(span > 0, span, 1.0), 0.5)
    # samples near a level count as that level (noise does not add disagreement); samples near
    # the threshold (an exposure across an edge, eq. 5.13) stay soft
    return np.clip((z - 0.5) * SOFT_GAIN + 0.5, 0.0, 1.0)


def fold_histograms(
    t: np.ndarray, z: np.ndarray, rates: np.ndarray, m: int, bins: int = BINS_PER_SYMBOL
) -> tuple[np.ndarray, np.ndarray]:
    """(Σz, sample count) per phase bin, (R, M·bins), of the samples folded at each symbol rate."""
    nb = m * bins
    # bin of each sample: floor(phase·bins) mod M·bins equals floor((phase mod M)·bins) (M·bins
    # is whole); the phase is ≥ 0, so the integer cast is the floor
    bin_phase = np.outer(rates * bins, t - t[0])  # (R, N) bins
    idx = bin_phase.astype(np.int64) % nb + (np.arange(rates.size, dtype=np.int64)[:, None] * nb)
    flat = idx.ravel()
    weights = np.broadcast_to(z, idx.shape).ravel()
    ones = np.bincount(flat, weights=weights, minlength=rates.size * nb)
    cnt = np.bincount(flat, minlength=rates.size * nb).astype(np.float64)
    return ones.reshape(rates.size, nb), cnt.reshape(rates.size, nb)


def symbol_sums(hist: np.ndarray, m: int, bins: int = BINS_PER_SYMBOL) -> np.ndarray:
    """Per-bin sums (R, M·bins) grouped into symbols for every boundary offset o: (R, bins, M),
    element [r, o, j] = Σ of bins o + j·bins … o + j·bins + bins − 1 (cyclic)."""
    r, nb = hist.shape
    cs = np.zeros((r, nb + bins + 1))
    np.cumsum(np.concatenate([hist, hist[:, :bins]], axis=1), axis=1, out=cs[:, 1:])
    w = cs[:, bins : bins + nb] - cs[:, :nb]  # w[i] = Σ hist[i … i + bins − 1]
    return w.reshape(r, m, bins).transpose(0, 2, 1)


def fold_costs(
    t: np.ndarray, z: np.ndarray, rates: np.ndarray, m: int, bins: int = BINS_PER_SYMBOL
) -> tuple[np.ndarray, np.ndarray]:
    """Soft disagreement Σ_symbols min(Σz, Σ(1 − z)) of the samples folded at each symbol rate,
    one level per symbol, at the best symbol-boundary offset: (costs (R,), offsets (R,))."""
    ones, cnt = fold_histograms(t, z, rates, m, bins)
    both = symbol_sums(np.concatenate([ones, cnt]), m, bins)  # one pass for both histograms
    so, sc = both[: rates.size], both[rates.size :]
    cost = np.minimum(so, sc - so).sum(axis=2)  # (R, bins)
    off = np.argmin(cost, axis=1)
    return cost[np.arange(rates.size), off], off


def header_run(symbols: str) -> int | None:
    """Start of the one HHH run of a cyclic packet, or None unless there is exactly one run of
    three H and every other run is at most two symbols long (R1–R3: Manchester data never holds
    three equal symbols, the header is the only HHH)."""
    m = len(symbols)
    turns = [i for i in range(m) if symbols[i] != symbols[i - 1]]
    if not turns:
        return None
    i0 = turns[0]
    rot = symbols[i0:] + symbols[:i0]
    found = None
    pos = 0
    for run in re.findall(r"H+|L+", rot):
        if len(run) > 2:
            if len(run) != 3 or run[0] != "H" or found is not None:
                return None
            found = (i0 + pos) % m
        pos += len(run)
    return found


class RateAdaptiveRupsookDecoder:
    """Streaming RUPSOOK decoder that estimates the sampling rate per track (module docstring).

    ``push(x, t)``: one sample and its frame time (s); without ``t`` the sample count / ``fps`` is
    used (no dropped frames). ``symbol_period_s``: the nominal T_B (default: the slip design for
    ``fps``). ``window_s``: the longest stretch of samples folded.
    """

    #: the identifier passes frame times and does not reset this decoder on a dropped frame
    takes_time = True

    def __init__(
        self,
        bits: int,
        header: str = "long",
        *,
        fps: float = 30.0,
        symbol_period_s: float | None = None,
        rate_tolerance: float = DEFAULT_RATE_TOLERANCE,
        window_s: float | None = None,
        max_disagreement: float = 0.10,
        min_swing: float = 0.0,
        stride: int = 2,
        separation: float = 1.8,
        min_repeated: float = 0.5,
        threshold: float | None = None,
    ) -> None:
        header_symbols(header)
        if not fps > 0:
            raise RingdotError(f"fps must be positive, got {fps!r}")
        if not 0 < rate_tolerance < 0.5:
            raise RingdotError(f"rate_tolerance must be in (0, 0.5), got {rate_tolerance!r}")
        self.bits = int(bits)
        self.header = header
        self.m = packet_length(self.bits, header)
        self.fps = float(fps)
        t_b = (
            nominal_symbol_period(fps, bits, header)
            if symbol_period_s is None
            else float(symbol_period_s)
        )
        self.rate0 = 1.0 / t_b
        self.tol = float(rate_tolerance)
        # slowest slip the search covers: per frame the phase advances f·T_CAM mod M symbols
        self.slip_min = SLIP_FLOOR
        self.window_s = float(window_s) if window_s is not None else DEFAULT_WINDOW_S
        self.max_disagreement = float(max_disagreement)
        self.min_swing = float(min_swing)
        self.threshold = threshold
        self.stride = max(1, int(stride))
        self.separation = float(separation)
        self.min_repeated = float(min_repeated)
        self.slip0 = float(self._slips(np.array([self.rate0]))[0])
        ends = self._slips(self.rate0 * np.array([1 - self.tol, 1 + self.tol]))
        self.slip_max = float(np.max(np.abs(ends)))
        self.run_length = RupsookDecoder(
            self.bits, header, threshold=threshold, confirm=1, min_swing=min_swing
        )
        self.reset()

    def _slips(self, rates: np.ndarray) -> np.ndarray:
        """Signed phase advance per nominal frame, in (−M/2, M/2] symbols."""
        adv = np.mod(np.asarray(rates) / self.fps, self.m)
        return np.where(adv > self.m / 2, adv - self.m, adv)

    def reset(self) -> None:
        self.t: list[float] = []
        self.x: list[float] = []
        self.index = 0
        self.locked_rate: float | None = None
        self.last_emit_t: float | None = None
        self.last_id: int | None = None
        self.since_search = 0
        self.last_fit: dict | None = None
        self.searches = 0
        self.lock_misses = 0
        self.seed_id: int | None = None
        """ID of the last run-length packet while unlocked (the slip is then within that band)."""
        self.seed_t = 0.0
        self.run_length.reset()

    @property
    def in_run_length_band(self) -> bool:
        """The run-length rules may be trusted: no fold has measured a slip outside their band
        yet (before the first fold the nominal design is assumed)."""
        if self.last_fit is None:
            return True
        return abs(1.0 / abs(self.last_fit["slip"]) - 1.0 / abs(self.slip0)) * self.m <= (
            self._length_tolerance
        )

    @property
    def _length_tolerance(self) -> float:
        """Samples a run-length packet may differ from the nominal M / c (eq. 5.3): the rules
        R1–R3 decode the band SPB 3.36–3.87 of the c_opt design, about ±6 % of the length."""
        return max(2.0, RUN_LENGTH_BAND * self.m / abs(self.slip0))

    # -- streaming ----------------------------------------------------------------------------
    def push(self, x: float, t: float | None = None) -> list[Detection]:
        if t is None:
            t = self.index / self.fps
        self.index += 1
        if self.t and t <= self.t[-1]:
            return []  # a repeated or backwards time stamp carries no new phase
        if self.t and (t - self.t[-1]) * self.fps > 1.5:
            self.run_length.reset()  # a gap: the run-length rules count samples, not time
        self.t.append(float(t))
        self.x.append(float(x))
        while self.t[-1] - self.t[0] > self.window_s:
            self.t.pop(0)
            self.x.pop(0)
        out = self._early(x)
        self.since_search += 1
        # a locked track only needs one detection per packet period, and an unlocked one's full
        # search costs more as the window grows: search less often then
        if self.locked_rate is not None and self.last_fit is not None:
            # locked: twice per packet period (one detection per period is reported)
            every = max(3 * self.stride, int(self.last_fit["packet_s"] * self.fps / 2))
        else:
            every = max(self.stride, len(self.t) // 8)
        if self.since_search < every:
            return out
        self.since_search = 0
        fit = self.fit()
        if fit is None:
            if self.locked_rate is not None:
                self.lock_misses += 1
                if self.lock_misses >= LOCK_MISSES:
                    self.locked_rate = None
            return out
        self.last_fit = fit
        self.locked_rate = fit["rate"]
        self.lock_misses = 0
        self.seed_id = None
        return out + self._emit(fit["id"], fit["packet_s"])

    def _early(self, x: float) -> list[Detection]:
        """The run-length decoder's packets, while the sampling is within its band and the
        packet it read has the nominal length (a slip outside the band changes it)."""
        dets = self.run_length.push(x)
        last = self.run_length.framer.last
        if not dets or last is None or not self.in_run_length_band:
            return []
        if abs(last[2] - self.m / abs(self.slip0)) > self._length_tolerance:
            return []
        if self.locked_rate is None:
            self.seed_id = dets[-1].id  # the fold may look near the nominal rate only
            self.seed_t = self.t[-1]
        return self._emit(dets[-1].id, self.m / (abs(self.slip0) * self.fps))

    def _emit(self, bid: int, packet_s: float) -> list[Detection]:
        """One detection per packet period and ID, whichever path found it."""
        now = self.t[-1]
        if self.last_id == bid and self.last_emit_t is not None:
            if now - self.last_emit_t < 0.95 * packet_s:
                return []
        self.last_emit_t = now
        self.last_id = bid
        return [Detection(bid, self.index - 1)]

    def partial_bits(self) -> list[int] | None:
        """The run-length decoder's bits of the packet being received (prefix identification),
        only while the sampling is within its band."""
        return self.run_length.partial_bits() if self.in_run_length_band else None

    def header_start(self) -> int | None:
        return self.run_length.header_start()

    @property
    def warmup_samples(self) -> int:
        return self.run_length.warmup_samples

    # -- the search ---------------------------------------------------------------------------
    def fit(self) -> dict | None:
        """Best fold of the samples at hand, decoded and checked, or None. A locked track is
        searched near its rate over the whole window; otherwise the recent ``SHORT_WINDOW_S``
        (fast slips) every time and the whole window (slow slips) every fourth time."""
        t = np.asarray(self.t)
        x = np.asarray(self.x)
        if t.size < 8 or x.max() - x.min() <= self.min_swing:
            return None
        if self.locked_rate is not None:
            got = self._search(t, x, self.locked_rate, 4)
            if got is not None or self.lock_misses + 1 < LOCK_MISSES:
                return got
        span = t[-1] - t[0]
        if self.seed_id is not None and t[-1] - self.seed_t > 2.5 * self.m / (
            abs(self.slip0) * self.fps
        ):
            self.seed_id = None  # the run-length path has lost the track: search everywhere again
        if self.seed_id is not None:
            # the run-length path read a packet of the nominal length: the slip is within its
            # band, so search only that band (and trust the fold only if it agrees)
            half = math.ceil(RUN_LENGTH_BAND * abs(self.slip0) * self.fps * span / PHASE_STEP) + 1
            got = self._search(t, x, self.rate0, half)
            # the run-length path decodes this track: no full search is needed
            return got if got is not None and got["id"] == self.seed_id else None
        # the fold needs 1.5 sweeps through the packet at the fastest slip of the search
        if span * self.fps * self.slip_max < 1.5 * self.m:
            return None
        self.searches += 1
        windows = [min(SHORT_WINDOW_S, self.window_s)]
        if self.searches % 8 == 0 and t[-1] - t[0] > windows[0]:
            windows.append(self.window_s)
        for w in windows:
            sel = t >= t[-1] - w
            got = self._search(t[sel], x[sel], None)
            if got is not None:
                return got
        return None

    def _search(
        self, t: np.ndarray, x: np.ndarray, near: float | None, half_steps: int = 4
    ) -> dict | None:
        """Fold ``t, x`` over the rate grid (all of it, or ``half_steps`` steps either side of
        ``near``)."""
        if t.size < 8:
            return None
        if self.threshold is not None:
            z = (x >= self.threshold).astype(np.float64)
        else:
            z = normalise(x, math.ceil(3.5 / self.slip_min))
        span = max(t[-1] - t[0], 1e-9)
        step = PHASE_STEP / span
        if near is not None:
            rates = near + step * np.arange(-half_steps, half_steps + 1)
            cost = self._costs(t, z, rates)
        else:
            # coarse grid first (phase error ≤ COARSE_STEP), then the fine grid around the best
            # few coarse minima
            coarse = np.arange(
                self.rate0 * (1 - self.tol), self.rate0 * (1 + self.tol), COARSE_STEP / span
            )
            c_cost = self._costs(t, z, coarse, COARSE_BINS)
            order = np.argsort(c_cost)
            rates = np.concatenate(
                [coarse[k] + step * np.arange(-3, 4) for k in order[:REFINE_CANDIDATES]]
            )
            cost = self._costs(t, z, rates)
        j = int(np.argmin(cost))
        best = float(cost[j])
        if best > self.max_disagreement * t.size:
            return None
        if near is None:
            # uniqueness: every rate that moves the phase at the window's ends by more than two
            # symbols must fold clearly worse (else the samples do not pin the rate down yet)
            others = np.concatenate(
                [
                    c_cost[np.abs(coarse - rates[j]) * span > 2.0],
                    cost[np.abs(rates - rates[j]) * span > 2.0],
                ]
            )
            other = float(others.min()) if others.size else np.inf
            if other < self.separation * best or other - best < 0.03 * t.size:
                return None
        got = self._decode(t, z, float(rates[j]))
        if got is not None:
            got["disagreement"] = best / t.size
        return got

    def _costs(
        self, t: np.ndarray, z: np.ndarray, rates: np.ndarray, bins: int = BINS_PER_SYMBOL
    ) -> np.ndarray:
        chunk = max(1, 200_000 // t.size)
        return np.concatenate(
            [
                fold_costs(t, z, rates[i : i + chunk], self.m, bins)[0]
                for i in range(0, rates.size, chunk)
            ]
        )

    def _decode(self, t: np.ndarray, z: np.ndarray, rate: float) -> dict | None:
        m, nb = self.m, self.m * BINS_PER_SYMBOL
        u = rate * (t - t[0])  # unwrapped phase (symbols)
        b = np.floor(np.mod(u, m) * BINS_PER_SYMBOL).astype(np.int64) % nb
        ones = np.bincount(b, weights=z, minlength=nb)
        cnt = np.bincount(b, minlength=nb).astype(np.float64)
        # symbol boundaries: the offset whose symbols are most homogeneous
        sums = symbol_sums(np.stack([ones, cnt]), m)  # (2, offsets, M)
        o = int(np.argmax(np.abs(2 * sums[0] - sums[1]).sum(axis=1)))
        so, sc = sums[0, o], sums[1, o]
        if np.any(sc < 2):
            return None
        sym = "".join("H" if 2 * a > c else "L" for a, c in zip(so, sc, strict=True))
        at = header_run(sym)
        if at is None:
            return None
        ring = sym + sym
        seg = ring[at + 3 : at + m]  # symbols after HHH up to the next HHH
        bid = parse_segment(seg, self.bits, self.header)
        if bid is None:
            return None
        slip = float(self._slips(np.array([rate]))[0])
        packet_s = math.inf if abs(slip) < 1e-9 else m / (abs(slip) * self.fps)
        # repetition: every symbol seen in two sweeps of the sampling through the packet (one
        # sweep stays on a symbol for 1/|slip| frames, consecutive sweeps are packet_s apart)
        start = (at % m) * BINS_PER_SYMBOL + o  # bin where the header's HHH starts
        symb = np.floor(np.mod(u - start / BINS_PER_SYMBOL, m)).astype(np.int64) % m
        first = np.full(m, np.inf)
        last = np.full(m, -np.inf)
        np.minimum.at(first, symb, t)
        np.maximum.at(last, symb, t)
        if np.mean(last - first >= 0.5 * packet_s) < self.min_repeated:
            return None
        return {
            "id": int(bid),
            "rate": rate,
            "slip": slip,
            "spb": 2.0 / abs(slip) if slip else math.inf,
            "packet_s": packet_s,
            "symbols": sym,
        }
