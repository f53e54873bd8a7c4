"""Samples per bit (SPB): every formula of the RUPSOOK camera slip and of its measurement
(dissertation §5.1, §5.3), as functions of the packet length ``M``.

* Slip design: ``T_CAM = T_B (M + c)`` (eq. 5.3), ``SPB = 2/c`` (eq. 5.21), the robust range
  of ``c`` and its optimum (eq. 5.13–5.17, :func:`design_point`), the symbol period of a design
  (:func:`slip_symbol_period`) and the SPB under a camera frequency error (eq. 5.23,
  :func:`spb_real`).
* Measurement on the service pattern (odd/even ``M``, the counter of eq. 5.24 and our phase fit),
  described below.

The bench's closed loop lives in :mod:`ringdot.device.spb`; this module only computes.


During an SPB measurement the beacon sends the service pattern ``HLHL…`` (no header, SPEC §3.6):
a square wave of period ``2·T_B``. A camera with frame period ``T_CAM`` samples it; the phase of
frame ``k`` inside the pattern (in pattern periods) is ``p + k·Δ (mod 1)`` with
``Δ = frac(T_CAM / (2·T_B))``. Because the square wave looks the same played backwards, only the
folded step ``u = min(Δ, 1 − Δ)`` can be observed, and the pattern SPB is ``1/u`` samples per
``2·T_B``.

Two estimators are provided:

* :func:`estimate_count` — the counter method of eq. 5.24: ``SPB = N_f/N_b ± 1/N_b`` (frames
  per full bit).
* :func:`estimate_phase_fit` — ours: an equivalent-time phase-line fit. Each run of equal
  binarized samples is one half of a period of the pattern, so after unwrapping (the run index
  increases by one at every level change) each frame ``k`` satisfies
  ``j ≤ p + k·u ≤ j + d`` for an H run of period ``j`` and ``j + d ≤ p + k·u ≤ j + 1`` for an L
  run (``d``: the share of a period read as H, ½ up to threshold offset and exposure blur). These
  are linear constraints on ``(p, u, d)``; two tiny linear programs give the exact interval of
  steps that explain every sample (a digital straight-line recognition). Its width shrinks like
  ``1/K²`` in the number of frames ``K``, whereas the counter's ``1/N_b`` shrinks like ``1/K``, so
  it reaches ±0.01 several times sooner. A slack, from a floor (``edge_margin``) and from the
  noise and ramp width measured in the record itself (:func:`signal_stats`), tolerates samples
  taken right at an edge that noise put on the wrong side of the threshold.

The protocol SPB that a RUPSOOK packet of ``M`` symbols will see with the same ``T_B`` and camera
follows from eq. 5.3/5.21: ``T_CAM = T_B (M + c)``, ``SPB = 2/c``. With even ``M`` the packet
spans whole pattern periods and the pattern is sampled with step ``c·T_B`` (same SPB); with odd
``M`` (long header) the step within the pattern is ``(1 + c)·T_B``, which folds to
``(1 − c)·T_B``: ``SPB_pattern = 2/(1 − c)`` (:func:`protocol_spb_from_pattern`). Both
conversions assume ``0 < c < 1`` (a working RUPSOOK link); the calibration loop does not need
that assumption (:func:`unfold_frame_ratio`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linprog

from ringdot.errors import RingdotError

#: default slack, in pattern periods, for samples whose exposure straddled an LED edge
DEFAULT_EDGE_MARGIN = 0.004
#: a fit that needs more slack than this is not an alternating pattern (noise flips, wrong ROI)
MAX_SLACK = 0.12


class SpbError(RingdotError):
    """The samples cannot give an SPB value (too few transitions, not an alternating pattern)."""


@dataclass(frozen=True)
class SpbEstimate:
    """One SPB estimate on the alternating pattern: ``spb ± uncertainty`` samples per bit."""

    method: str
    spb: float
    uncertainty: float
    frames: int
    detail: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "spb": self.spb,
            "uncertainty": self.uncertainty,
            "frames": self.frames,
            **self.detail,
        }


# -----------------------------------------------------------------------------------------------
# slip design (eq. 5.3, 5.13-5.17, 5.21, 5.23)

DEFAULTS = {
    "exposure_s": 100e-6,
    "low": 40.0,
    "high": 160.0,
    "threshold_error": 0.0,
    "noise_max": 0.0,
    "jitter_s": 0.0,
}


def unsafe_width_s(
    exposure_s: float,
    low: float,
    high: float,
    threshold_error: float,
    noise_max: float,
    jitter_s: float,
) -> float:
    """λ = λ_Q + λ_n + λ_j (eq. 3.8–3.10, 3.14 with λ_f = 0 for RUPSOOK, §5.1)."""
    if not high > low:
        raise RingdotError(f"high amplitude must exceed low amplitude, got low={low}, high={high}")
    if exposure_s < 0 or noise_max < 0 or jitter_s < 0:
        raise RingdotError("exposure, noise amplitude and jitter must not be negative")
    span = high - low
    lam_q = 2.0 * abs(threshold_error) / span * exposure_s
    lam_n = 2.0 * noise_max / span * exposure_s
    lam_j = 2.0 * jitter_s
    return lam_q + lam_n + lam_j


def c_range(a_lambda: float) -> tuple[float, float, float]:
    """(c_min, c_max, c_opt) of eq. 5.14 and 5.17: (1+a)/2 < c < 3/5 (1 − a/3), c_opt = 0.55 + 0.15
    a."""
    return 0.5 * (1.0 + a_lambda), 0.6 * (1.0 - a_lambda / 3.0), 0.55 + 0.15 * a_lambda


def design_point(
    fps: float, m: int, lam: float, spb: float | None = None
) -> tuple[float, float, float]:
    """``(c, T_B, a_λ)`` of a RUPSOOK design with ``M = m`` for a camera at ``fps``.

    With ``spb`` the slip is fixed, ``c = 2/spb`` (eq. 5.21); otherwise ``c = c_opt`` (eq. 5.17),
    whose ``a_λ = λ/T_B`` depends on ``T_B = T_CAM/(M + c)`` (eq. 5.3): the fixed point is found by
    iteration (it converges in a few steps since ``dc/da = 0.15``).
    """
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    if spb is not None and not spb > 0:
        raise RingdotError(f"spb must be positive, got {spb!r}")
    t_cam = 1.0 / fps
    c = 2.0 / spb if spb is not None else 0.55
    for _ in range(50):
        a = lam / (t_cam / (m + c))
        c_new = 2.0 / spb if spb is not None else c_range(a)[2]
        if abs(c_new - c) < 1e-15:
            break
        c = c_new
    t_b = t_cam / (m + c)
    return c, t_b, lam / t_b


def default_spb(fps: float, m: int) -> float:
    """The SPB of the c_opt design with the default link budget (:data:`DEFAULTS`)."""
    c, _, _ = design_point(fps, m, unsafe_width_s(**DEFAULTS))
    return 2.0 / c


def slip_symbol_period(fps: float, m: int, spb: float) -> float:
    """``T_B = T_CAM / (M + 2/spb)`` in seconds (eq. 5.3, 5.21)."""
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    if not spb > 0:
        raise RingdotError(f"spb must be positive, got {spb!r}")
    return 1.0 / (fps * (m + 2.0 / spb))


def spb_real(spb: float, fps: float, m: int, cam_freq_error_hz: float) -> dict[str, float]:
    """Real SPB when the camera runs at fps + Δf instead of fps (eq. 5.23, sign: Δf = f_real −
    f_nominal), for a RUPSOOK packet of ``m`` symbols.

    Returns ``approx`` (eq. 5.23 first form), ``linear`` (its second form) and ``exact`` (c' =
    T̃_CAM / T_B − M).
    """
    c = 2.0 / spb
    t_b = 1.0 / (fps * (m + c))
    df = cam_freq_error_hz
    k = spb / (2.0 * t_b) * df / fps**2
    f_real = fps + df
    if not f_real > 0:
        raise RingdotError(f"camera frequency fps + error must be positive, got {f_real}")
    c_real = 1.0 / (f_real * t_b) - m
    return {
        "approx": spb / (1.0 - k),
        "linear": spb + spb * k,
        "exact": 2.0 / c_real if c_real > 0 else math.inf,
    }


# -----------------------------------------------------------------------------------------------
# measurement on the service pattern: odd/even M (§5.3.3) and the estimators (eq. 5.24)


def protocol_spb_from_pattern(spb_pattern: float, m_symbols: int) -> float:
    """SPB a RUPSOOK packet of ``m_symbols`` symbols sees, from the SPB measured on ``HLHL…``.

    Even M: the same value. Odd M: the pattern is sampled with step ``(1 − c)·T_B``, so ``c = 1 −
    2/SPB_pattern`` and ``SPB = 2/c`` (eq. 5.21).

    """
    if spb_pattern < 2.0:
        raise SpbError(
            f"pattern SPB {spb_pattern:g} below 2 is impossible (folded step > half period)"
        )
    if m_symbols % 2 == 0:
        return float(spb_pattern)
    c = 1.0 - 2.0 / spb_pattern
    if c <= 0.0:
        return math.inf
    return 2.0 / c


def pattern_spb_from_protocol(spb_protocol: float, m_symbols: int) -> float:
    """Inverse of :func:`protocol_spb_from_pattern` (for targets and tests)."""
    if spb_protocol <= 2.0:
        raise SpbError(f"protocol SPB must exceed 2 (0 < c < 1), got {spb_protocol:g}")
    if m_symbols % 2 == 0:
        return float(spb_protocol)
    c = 2.0 / spb_protocol
    return 2.0 / (1.0 - c)


def protocol_uncertainty(spb_pattern: float, uncertainty: float, m_symbols: int) -> float:
    """A pattern-SPB half-width mapped to the protocol SPB (exact interval image)."""
    if m_symbols % 2 == 0:
        return uncertainty
    lo = max(spb_pattern - uncertainty, 2.0 + 1e-12)
    hi = spb_pattern + uncertainty
    a, b = protocol_spb_from_pattern(lo, m_symbols), protocol_spb_from_pattern(hi, m_symbols)
    centre = protocol_spb_from_pattern(spb_pattern, m_symbols)
    return max(abs(a - centre), abs(b - centre))


def symbol_period_update(
    period: float, spb_protocol_measured: float, spb_target: float, m_symbols: int
) -> float:
    """The symbol period that puts the protocol SPB on target, from one measurement (eq. 5.3, 5.21).

    The measurement fixes the real camera period: ``T_CAM = T_B (M + c)`` with ``c = 2/SPB``.
    Keeping ``T_CAM`` and asking for ``c_t = 2/SPB_target`` gives ``T_B' = T_B (M + c)/(M + c_t)``.
    ``period`` may be in any unit proportional to time (the register's fixed-point value). One step
    is exact up to the measurement error, so the loop converges in one to three steps.

    """
    if spb_target <= 2.0:
        raise RingdotError(f"target SPB must exceed 2, got {spb_target:g}")
    c_meas = 2.0 / spb_protocol_measured
    c_target = 2.0 / spb_target
    return period * (m_symbols + c_meas) / (m_symbols + c_target)


def unfold_frame_ratio(spb_pattern: float, ratio_nominal: float) -> float:
    """The period ratio ``x = T_CAM/T_B`` from a pattern measurement, unfolded near a guess.

    The pattern only shows ``u = 1/SPB_pattern = fold(frac(x/2))``, so ``x/2`` is ``k + u`` or ``k +
    1 − u`` for some integer ``k``. ``ratio_nominal`` (from the nominal frame rate,
    ``1/(fps_nominal·T_B)``) picks the candidate; it is right whenever the camera's real period is
    within a quarter symbol of the nominal one (0.5 % at M ≈ 23). Unlike
    :func:`protocol_spb_from_pattern` this also works when the current setting is so far off that
    ``c`` is outside (0, 1), e.g. a long-header timing running a short-header packet.

    """
    u = 1.0 / spb_pattern
    half = ratio_nominal / 2.0
    k0 = math.floor(half)
    candidates = [2.0 * (k + u) for k in (k0 - 1, k0, k0 + 1)] + [
        2.0 * (k + 1 - u) for k in (k0 - 1, k0, k0 + 1)
    ]
    return min(candidates, key=lambda x: abs(x - ratio_nominal))


def protocol_spb_from_ratio(ratio: float, m_symbols: int) -> float:
    """``SPB = 2/c`` with ``c = T_CAM/T_B − M`` (eq. 5.3, 5.21); infinite when ``c ≤ 0``."""
    c = ratio - m_symbols
    return math.inf if c <= 0 else 2.0 / c


def expected_pattern_spb(frame_period_s: float, symbol_period_s: float) -> float:
    """Pattern SPB a camera of period ``frame_period_s`` sees on ``HLHL…`` of symbol ``T_B``."""
    delta = math.fmod(frame_period_s / (2.0 * symbol_period_s), 1.0)
    u = min(delta, 1.0 - delta)
    return math.inf if u <= 0 else 1.0 / u


def expected_protocol_spb(frame_period_s: float, symbol_period_s: float, m_symbols: int) -> float:
    """Protocol SPB ``2/c`` with ``c = T_CAM/T_B − M`` (eq. 5.3, 5.21)."""
    c = frame_period_s / symbol_period_s - m_symbols
    return math.inf if c <= 0 else 2.0 / c


# -----------------------------------------------------------------------------------------------
# samples


def binarize(samples: np.ndarray, threshold: float | None = None) -> np.ndarray:
    """H/L decisions: above the threshold is H.

    Default threshold: the mid-range of eq. 5.20 over the whole record (the bench has a steady
    amplitude), taken between the 1st and 99th percentiles so a stray pixel value does not move it.

    """
    x = np.asarray(samples, dtype=float).ravel()
    if x.size == 0:
        raise SpbError("no samples")
    if not np.all(np.isfinite(x)):
        raise SpbError("samples contain NaN or infinite values")
    if threshold is None:
        threshold = default_threshold(x)
    return x > threshold


def default_threshold(samples: np.ndarray) -> float:
    """Mid-range threshold (eq. 5.20 over the whole record) between the 1st and 99th percentiles."""
    x = np.asarray(samples, dtype=float).ravel()
    if x.size == 0:
        raise SpbError("no samples")
    lo, hi = np.percentile(x, [1.0, 99.0])
    if hi - lo <= 1e-9 * max(1.0, abs(hi)):
        raise SpbError("samples are constant: the beacon is not blinking or the ROI misses it")
    return float(0.5 * (lo + hi))


def _runs(levels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (inclusive) frame index of every run of equal levels."""
    lv = np.asarray(levels, dtype=bool)
    change = np.flatnonzero(lv[1:] != lv[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change - 1, [lv.size - 1]))
    return starts, ends


def estimate_count(levels: np.ndarray) -> SpbEstimate:
    """Eq. 5.24: counters of frames ``N_f`` and full bits ``N_b`` from the first level change on.

    A full bit is two level changes (one period of ``HL``). ``N_f`` counts frames from the first
    change to the change that completes the last full bit; each end of that span is known to one
    frame, so ``SPB = N_f/N_b ± 1/N_b``.

    """
    lv = np.asarray(levels, dtype=bool)
    change = np.flatnonzero(lv[1:] != lv[:-1]) + 1
    n_bits = (change.size - 1) // 2
    if n_bits < 1:
        raise SpbError(f"need at least 3 level changes for one full bit, got {change.size}")
    n_frames = int(change[2 * n_bits] - change[0])
    return SpbEstimate(
        method="count",
        spb=n_frames / n_bits,
        uncertainty=1.0 / n_bits,
        frames=int(lv.size),
        detail={"n_frames_counted": n_frames, "n_bits": int(n_bits)},
    )


def _run_constraints(
    starts: np.ndarray, ends: np.ndarray, first_high: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``A x ≤ b`` in ``x = (p, u, d, s)`` that the runs impose (phase in pattern periods).

    In period ``j`` the H part is ``[j, j + d)`` and the L part ``[j + d, j + 1)`` (``d``: the share
    of the period read as H, free so that a threshold off the middle or unequal LED rise and fall
    times do not bias the step). A run can break its bounds only at its first frame ``a`` (lower
    bound) and its last frame ``b`` (upper bound), because ``u > 0``; ``s`` is a common slack.
    """
    r = np.arange(starts.size)
    high = (r % 2 == 0) if first_high else (r % 2 == 1)
    j = (r // 2) if first_high else ((r + 1) // 2)
    a = starts.astype(float)
    b = ends.astype(float)
    one = np.ones_like(a)
    # lower bound: p + a·u ≥ j (H) or j + d (L)   →   −p − a·u + [d] − s ≤ −j
    lower = np.column_stack((-one, -a, np.where(high, 0.0, 1.0), -one))
    # upper bound: p + b·u ≤ j + d (H) or j + 1 (L)   →   p + b·u − [d] − s ≤ j (+1)
    upper = np.column_stack((one, b, np.where(high, -1.0, 0.0), -one))
    rows = np.concatenate((lower, upper))
    rhs = np.concatenate((-j.astype(float), j + np.where(high, 0.0, 1.0)))
    return rows, rhs


def _min_slack(rows: np.ndarray, rhs: np.ndarray, bounds: list) -> float:
    """Smallest common slack that makes every run consistent with one phase line (Chebyshev fit)."""
    res = linprog(c=[0, 0, 0, 1.0], A_ub=rows, b_ub=rhs, bounds=bounds + [(-0.5, None)])
    if not res.success:
        raise SpbError(f"phase fit failed: {res.message}")
    return float(res.x[3])


def _step_range(
    rows: np.ndarray, rhs: np.ndarray, slack: float, bounds: list
) -> tuple[float, float]:
    """Smallest and largest step ``u`` feasible with the given slack (two small LPs)."""
    a_ub = rows[:, :3]
    b_ub = rhs + slack
    out = []
    for sign in (1.0, -1.0):
        res = linprog(c=[0.0, sign, 0.0], A_ub=a_ub, b_ub=b_ub, bounds=bounds)
        if not res.success:
            raise SpbError(f"phase fit failed: {res.message}")
        out.append(float(res.x[1]))
    return out[0], out[1]


def signal_stats(samples: np.ndarray, threshold: float) -> tuple[float, float]:
    """``(σ, r)``: noise relative to the H−L swing, and the ramp width in pattern periods.

    A sample whose exposure straddles an edge reads in between; it ramps over ``r`` pattern periods
    (``r = S/(2·T_B)``), estimated as the share of in-between samples over the two ramps of a
    period. ``σ`` comes from the spread (MAD) of the plateau samples.
    """
    x = np.asarray(samples, dtype=float).ravel()
    hi_level = float(np.median(x[x > threshold])) if np.any(x > threshold) else threshold
    lo_level = float(np.median(x[x <= threshold])) if np.any(x <= threshold) else threshold
    span = hi_level - lo_level
    if span <= 0:
        return 0.0, 0.0
    y = (x - lo_level) / span
    mads = [np.median(np.abs(v - np.median(v))) for v in (y[y > 0.8], y[y < 0.2]) if v.size >= 5]
    sigma = 1.4826 * float(max(mads)) if mads else 0.0
    a = min(0.25, max(0.1, 3.0 * sigma))
    ramp_share = float(np.mean((y > a) & (y < 1.0 - a))) / (1.0 - 2.0 * a)
    return sigma, min(0.5, ramp_share / 2.0)


def noise_margin(sigma: float, ramp: float, k: float = 4.0) -> float:
    """Phase slack (pattern periods) within which noise can flip a decision: ``k·σ·r``."""
    return k * sigma * ramp


def duty_tolerance(sigma: float, ramp: float, offset: float = 0.0) -> float:
    """How far the H share of a period may be from ½.

    A threshold off the middle of the swing by ``offset`` (plus an allowance of ``0.1 + 3σ`` for the
    level estimates) moves both edges of a ramp of width ``r``; 1 % more covers LED rise/fall
    asymmetry.
    """
    return min(0.48, 2.0 * ramp * (abs(offset) + 0.1 + 3.0 * sigma) + 0.01)


def estimate_phase_fit(
    levels: np.ndarray,
    edge_margin: float = DEFAULT_EDGE_MARGIN,
    noise_slack: float = 0.0,
    duty_tol: float = 0.48,
) -> SpbEstimate:
    """Equivalent-time phase-line fit (our estimator; see the module docstring).

    Returns the centre of the exact interval of pattern SPB values consistent with every binarized
    sample and its half-width as the uncertainty. Each sample gets a slack of
    ``max(edge_margin, noise_slack)`` pattern periods (``noise_slack``: :func:`noise_margin`), plus
    twice the slack the data themselves need when a decision near an edge was visibly wrong. The H
    share ``d`` of a period is fitted within ``½ ± duty_tol`` (:func:`duty_tolerance`).
    """
    lv = np.asarray(levels, dtype=bool)
    starts, ends = _runs(lv)
    if starts.size < 3:
        raise SpbError(f"need at least 3 runs of equal samples, got {starts.size}")
    rows, rhs = _run_constraints(starts, ends, bool(lv[0]))
    bounds = [(None, None), (0.0, 0.5), (0.5 - duty_tol, 0.5 + duty_tol)]
    s_star = _min_slack(rows, rhs, bounds)
    if s_star > MAX_SLACK:
        raise SpbError(
            f"samples are not an alternating HLHL pattern (phase fit needs slack {s_star:.3f} "
            "periods)"
        )
    slack = max(edge_margin, noise_slack) + 2.0 * max(s_star, 0.0)
    u_lo, u_hi = _step_range(rows, rhs, slack, bounds)
    u_lo = max(u_lo, 1e-12)
    spb_hi = 1.0 / u_lo
    spb_lo = 1.0 / u_hi
    return SpbEstimate(
        method="phase_fit",
        spb=0.5 * (spb_lo + spb_hi),
        uncertainty=0.5 * (spb_hi - spb_lo),
        frames=int(lv.size),
        detail={
            "step_periods": [u_lo, u_hi],
            "slack_needed": s_star,
            "slack_used": slack,
            "runs": int(starts.size),
        },
    )


def frames_to_reach(
    levels: np.ndarray,
    tolerance: float,
    method: str = "phase_fit",
    start: int = 8,
    step: int = 2,
    **fit_params: float,
) -> int | None:
    """Shortest prefix (frames) whose uncertainty is ≤ ``tolerance``; None if none is.

    ``fit_params`` go to :func:`estimate_phase_fit` (see :func:`fit_params`).
    """
    lv = np.asarray(levels, dtype=bool)

    def estimator(x: np.ndarray) -> SpbEstimate:
        if method == "phase_fit":
            return estimate_phase_fit(x, **fit_params)
        return estimate_count(x)

    # coarse geometric search, then a linear refinement (uncertainty shrinks almost monotonically)
    k = start
    prev = start
    while k <= lv.size:
        if _reaches(estimator, lv[:k], tolerance):
            break
        prev, k = k, int(k * 1.5) + 1
    else:
        if not _reaches(estimator, lv, tolerance):
            return None
        k = lv.size
    for j in range(prev, min(k, lv.size) + 1, step):
        if _reaches(estimator, lv[:j], tolerance):
            return j
    return min(k, lv.size)


def _reaches(estimator: Any, lv: np.ndarray, tolerance: float) -> bool:
    try:
        return estimator(lv).uncertainty <= tolerance
    except SpbError:
        return False


def fit_params(samples: np.ndarray, threshold: float | None = None) -> dict[str, float]:
    """Slack and duty tolerance of the phase fit derived from a record (noise, exposure ramps)."""
    x = np.asarray(samples, dtype=float).ravel()
    q = default_threshold(x) if threshold is None else float(threshold)
    sigma, ramp = signal_stats(x, q)
    lo, hi = np.percentile(x, [1.0, 99.0])
    offset = (q - 0.5 * (lo + hi)) / (hi - lo) if hi > lo else 0.0
    return {
        "noise_slack": noise_margin(sigma, ramp),
        "duty_tol": duty_tolerance(sigma, ramp, float(offset)),
    }


def running_estimates(
    levels: np.ndarray, points: int = 40, **params: float
) -> dict[str, list[list[float]]]:
    """Both estimators on growing prefixes: ``{method: [[frames, spb, uncertainty], ...]}``."""
    lv = np.asarray(levels, dtype=bool)
    sizes = np.unique(np.geomspace(8, max(lv.size, 9), points).astype(int))
    out: dict[str, list[list[float]]] = {"count": [], "phase_fit": []}
    for k in sizes:
        for name in ("count", "phase_fit"):
            try:
                e = (
                    estimate_count(lv[:k])
                    if name == "count"
                    else estimate_phase_fit(lv[:k], **params)
                )
            except SpbError:
                continue
            out[name].append([int(k), e.spb, e.uncertainty])
    return out


@dataclass(frozen=True)
class SpbMeasurement:
    """Everything ``ringdot spb measure`` reports for one record of samples."""

    count: SpbEstimate
    fit: SpbEstimate
    m_symbols: int | None
    threshold: float
    fps: float | None
    params: dict[str, float] = field(default_factory=dict)

    @property
    def spb_pattern(self) -> float:
        """Best pattern SPB: the phase fit (narrower) unless the counter is narrower."""
        return self.best.spb

    @property
    def best(self) -> SpbEstimate:
        return self.fit if self.fit.uncertainty <= self.count.uncertainty else self.count

    def spb_protocol(self, estimate: SpbEstimate | None = None) -> float | None:
        e = estimate or self.best
        if self.m_symbols is None:
            return None
        return protocol_spb_from_pattern(e.spb, self.m_symbols)

    def protocol_uncertainty(self, estimate: SpbEstimate | None = None) -> float | None:
        e = estimate or self.best
        if self.m_symbols is None:
            return None
        return protocol_uncertainty(e.spb, e.uncertainty, self.m_symbols)

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "frames": self.fit.frames,
            "fps": self.fps,
            "threshold": self.threshold,
            "spb_pattern": self.spb_pattern,
            "uncertainty": self.best.uncertainty,
            "method": self.best.method,
            "spb_count": self.count.spb,
            "spb_count_uncertainty": self.count.uncertainty,
            "spb_fit": self.fit.spb,
            "spb_fit_uncertainty": self.fit.uncertainty,
            "M": self.m_symbols,
            "spb_protocol": self.spb_protocol(),
            "spb_protocol_uncertainty": self.protocol_uncertainty(),
            "spb_protocol_count": self.spb_protocol(self.count),
            "spb_protocol_count_uncertainty": self.protocol_uncertainty(self.count),
            "estimators": {"count": self.count.as_dict(), "phase_fit": self.fit.as_dict()},
        }
        if self.m_symbols is not None:
            spb = d["spb_protocol"]
            d["c"] = 2.0 / spb if spb and math.isfinite(spb) else None
        return d


def measure(
    samples: np.ndarray,
    m_symbols: int | None = None,
    fps: float | None = None,
    threshold: float | None = None,
    edge_margin: float = DEFAULT_EDGE_MARGIN,
) -> SpbMeasurement:
    """Run both estimators on a record of per-frame samples of the ``HLHL…`` pattern."""
    x = np.asarray(samples, dtype=float).ravel()
    if threshold is None:
        threshold = default_threshold(x)
    levels = binarize(x, threshold)
    count = estimate_count(levels)
    params = {"edge_margin": edge_margin, **fit_params(x, float(threshold))}
    fit = estimate_phase_fit(levels, **params)
    return SpbMeasurement(
        count=count,
        fit=fit,
        m_symbols=m_symbols,
        threshold=float(threshold),
        fps=fps,
        params=params,
    )
