"""UPSOOK unsafe intervals and outages (dissertation §3.2–§3.3, eq. 3.8–3.18).

The slip δ between the camera period and n·T_data (eq. 3.11) makes the sampling phase sweep over the
data waveform; samples within λ of an edge may decode wrongly. With λ the worst-case unsafe width
the link fails for T_unsafe = T̃_CAM·λ/δ every T_P = T̃_CAM·T_data/(2δ).
"""

from __future__ import annotations

from ringdot.errors import RingdotError


def unsafe_widths(
    *,
    exposure_s: float,
    low: float,
    high: float,
    threshold: float,
    noise_max: float = 0.0,
    jitter_s: float = 0.0,
    slip_s: float = 0.0,
    bit_index: int = 1,
) -> dict[str, float]:
    """λ_Q (eq. 3.8), λ_n (3.9), λ_j (3.10), λ_f = kδ (3.12) and the MARK/SPACE sums (3.13, 3.14).

    ΔQ is measured from the ideal threshold Q0 = (A_L + A_H)/2, the midpoint of the trapezoid (eq.
    3.7 prints the difference; the midpoint is what Figure 3.2 and §2 use).
    """
    if not high > low:
        raise RingdotError(f"high amplitude must exceed low amplitude, got low={low}, high={high}")
    if exposure_s < 0 or noise_max < 0 or jitter_s < 0:
        raise RingdotError("exposure, noise amplitude and jitter must not be negative")
    span = high - low
    q0 = 0.5 * (low + high)
    lam_q = 2.0 * abs(threshold - q0) / span * exposure_s
    lam_n = 2.0 * noise_max / span * exposure_s
    lam_j = 2.0 * jitter_s
    lam_f = bit_index * abs(slip_s)
    return {
        "q0": q0,
        "lambda_q_s": lam_q,
        "lambda_n_s": lam_n,
        "lambda_j_s": lam_j,
        "lambda_f_s": lam_f,
        "lambda_mark_s": lam_n + lam_j + lam_f,
        "lambda_space_s": lam_q + lam_n + lam_j + lam_f,
    }


def outage(
    *,
    fps: float,
    n: int,
    slip_s: float,
    exposure_s: float,
    low: float,
    high: float,
    threshold: float,
    noise_max: float = 0.0,
    jitter_s: float = 0.0,
    bits: int = 9,
) -> dict[str, float]:
    """Worst-case outage period and length of a B-bit UPSOOK link (eq. 3.15–3.18).

    The worst case is the SPACE width (eq. 3.14) of the last bit (k = B).
    """
    from ringdot.protocol.packet import check_bits

    bits = check_bits(bits)
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    if int(n) != n or n < 1:
        raise RingdotError(f"n must be a positive integer, got {n!r}")
    if slip_s == 0:
        raise RingdotError(
            "slip must not be zero (a synchronized link never changes phase: eq. 3.17 diverges)"
        )
    w = unsafe_widths(
        exposure_s=exposure_s,
        low=low,
        high=high,
        threshold=threshold,
        noise_max=noise_max,
        jitter_s=jitter_s,
        slip_s=slip_s,
        bit_index=bits,
    )
    delta = abs(slip_s)
    t_data = 1.0 / (n * fps)  # eq. 3.1
    t_cam_real = 1.0 / fps + slip_s  # eq. 3.11
    lam = w["lambda_space_s"]
    n_unsafe = lam / delta  # eq. 3.15
    n_safe = (t_data - 2 * lam) / (2 * delta)  # eq. 3.16
    out = dict(w)
    out.update(
        {
            "lambda_s": lam,
            "t_data_s": t_data,
            "n_unsafe": n_unsafe,
            "n_safe": n_safe,
            "period_s": t_cam_real * t_data / (2 * delta),  # eq. 3.17
            "unsafe_s": t_cam_real * n_unsafe,  # eq. 3.18
        }
    )
    return out
