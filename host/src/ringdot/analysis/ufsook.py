"""UFSOOK bit error rates (dissertation §2.2): frequency error (eq. 2.9, 2.12–2.13, 2.25, 2.28) and
noise (eq. 2.32–2.39).

Times are fractions of the symbol's own square-wave period T (T_SPACE = 1/(n f_CAM), T_MARK = 1/((n
− ½) f_CAM)), as in Figures 2.4–2.6: ``slip_frac`` = δ/T, ``exposure_frac`` = S/T.
"""

from __future__ import annotations

import math

import numpy as np

from ringdot.errors import RingdotError


def _check(slip_frac: float, exposure_frac: float, low: float, high: float) -> None:
    if not high > low:
        raise RingdotError(f"high amplitude must exceed low amplitude, got low={low}, high={high}")
    if not 0 < exposure_frac < 0.5:
        raise RingdotError(f"exposure fraction S/T must be in (0, 0.5), got {exposure_frac}")
    if not 0 <= abs(slip_frac) < 0.5:
        raise RingdotError(f"slip fraction δ/T must be in [0, 0.5), got {slip_frac}")


def closed_form(
    thresholds: np.ndarray, *, slip_frac: float, exposure_frac: float, low: float, high: float
) -> dict[str, np.ndarray | float]:
    """Noise-free BER of SPACE (eq. 2.9) and MARK (eq. 2.25 for δ < S, 2.28 for δ ≥ S) vs threshold
    Q.

    Outside [A_L, A_H) every symbol reads as SPACE: μ_SPACE = 0, μ_MARK = 1.
    """
    _check(slip_frac, exposure_frac, low, high)
    q = np.asarray(thresholds, dtype=np.float64)
    d, s = abs(slip_frac), exposure_frac
    span = high - low
    inside = (q >= low) & (q < high)
    space = np.where(inside, 2 * d, 0.0)
    q0a = (high + low) / 2 - span / 2 * d / s  # eq. 2.12
    q0b = (high + low) / 2 + span / 2 * d / s  # eq. 2.13
    if d < s:
        mid = (q >= q0a) & (q <= q0b)
        mark = np.where(mid, 2 * d, 2 * s * np.abs(high + low - 2 * q) / span)
    else:
        mark = np.full(q.shape, 2 * d)
    mark = np.where(inside, np.minimum(mark, 1.0), 1.0)
    return {"space": space, "mark": mark, "q0a": q0a, "q0b": q0b}


def _trapezoid(phase: np.ndarray, s: float, low: float, high: float) -> np.ndarray:
    """d(t) = A_L + (A_H − A_L)·(on fraction of [t − S, t]) for a 50 % wave of period 1 that is on
    in [0, ½)."""

    def on_cum(x):  # on-time of the wave over [0, x]
        k = np.floor(x)
        r = x - k
        return 0.5 * k + np.minimum(r, 0.5)

    frac = (on_cum(phase) - on_cum(phase - s)) / s
    return low + (high - low) * frac


def _qf(x: np.ndarray, sigma: float) -> np.ndarray:
    """Qf(x) = P(N(0, σ²) > x) (eq. 2.32); a step function for σ = 0 (strict: d > Q is ON)."""
    if sigma <= 0:
        return (x < 0).astype(np.float64)
    from scipy.special import erfc

    return 0.5 * erfc(x / (sigma * math.sqrt(2.0)))


def ber_with_noise(
    thresholds: np.ndarray,
    *,
    slip_frac: float,
    exposure_frac: float,
    low: float,
    high: float,
    noise_sigma: float,
    points: int = 4000,
) -> dict[str, np.ndarray]:
    """BER of SPACE and MARK with AWGN, eq. 2.33–2.39 (discrete average over ``points`` primary
    sampling times).

    SPACE: the second sample is taken δ later in the same phase (T_CAM = n T_SPACE); MARK: half a
    period + δ later (T_CAM = (n − ½) T_MARK).
    """
    _check(slip_frac, exposure_frac, low, high)
    if noise_sigma < 0:
        raise RingdotError(f"noise sigma must not be negative, got {noise_sigma}")
    q = np.asarray(thresholds, dtype=np.float64)[:, None]
    t = (np.arange(points) + 0.5) / points
    d1 = _trapezoid(t, exposure_frac, low, high)[None, :]
    d2_space = _trapezoid(t + slip_frac, exposure_frac, low, high)[None, :]
    d2_mark = _trapezoid(t + 0.5 + slip_frac, exposure_frac, low, high)[None, :]
    q1 = _qf(q - d1, noise_sigma)
    qs = _qf(q - d2_space, noise_sigma)
    qm = _qf(q - d2_mark, noise_sigma)
    space = q1 * (1 - qs) + (1 - q1) * qs  # eq. 2.33, 2.34, 2.37
    mark = q1 * qm + (1 - q1) * (1 - qm)  # eq. 2.35, 2.36, 2.38
    return {"space": space.mean(axis=1), "mark": mark.mean(axis=1)}  # eq. 2.39


def ber_table(
    thresholds: np.ndarray,
    *,
    n: int,
    fps: float,
    slip_frac: float,
    exposure_frac: float,
    low: float,
    high: float,
    noise_sigma: float = 0.0,
) -> dict[str, object]:
    """Everything ``ringdot analyze ufsook-ber`` reports."""
    if int(n) != n or n < 1:
        raise RingdotError(f"n must be a positive integer, got {n!r}")
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    cf = closed_form(
        thresholds, slip_frac=slip_frac, exposure_frac=exposure_frac, low=low, high=high
    )
    nz = ber_with_noise(
        thresholds,
        slip_frac=slip_frac,
        exposure_frac=exposure_frac,
        low=low,
        high=high,
        noise_sigma=noise_sigma,
    )
    t_space = 1.0 / (n * fps)
    t_mark = 1.0 / ((n - 0.5) * fps)
    return {
        "threshold": np.asarray(thresholds, dtype=float).tolist(),
        "ber_space": nz["space"].tolist(),
        "ber_mark": nz["mark"].tolist(),
        "ber_space_noise_free": cf["space"].tolist(),
        "ber_mark_noise_free": cf["mark"].tolist(),
        "q0a": cf["q0a"],
        "q0b": cf["q0b"],
        "f_space_hz": 1.0 / t_space,
        "f_mark_hz": 1.0 / t_mark,
        "slip_space_s": slip_frac * t_space,
        "slip_mark_s": slip_frac * t_mark,
        "exposure_space_s": exposure_frac * t_space,
        "exposure_mark_s": exposure_frac * t_mark,
    }
