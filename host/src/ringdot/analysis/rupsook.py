"""RUPSOOK design math (dissertation §5.1, §5.3): robust c range, c_opt, SPB, symbol period,
response time, SPB under camera frequency error, and the SPB-pattern conversion for odd/even packet
length.

Notation: T_CAM = 1/fps, T_B symbol period, M = N_HEAD + 2B symbols (eq. 5.2), T_CAM = T_B (M + c)
(eq. 5.3), δ_E = c T_B (eq. 5.4), SPB = 2/c (eq. 5.21), λ = a_λ T_B unsafe width (eq. 5.13).
"""

from __future__ import annotations

import math

from ringdot.errors import RingdotError
from ringdot.protocol.rupsook import packet_length
from ringdot.protocol.timing import DEFAULT_CLOCK_HZ, Timing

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


def spb_real(
    spb: float, fps: float, bits: int, header: str, cam_freq_error_hz: float
) -> dict[str, float]:
    """Real SPB when the camera runs at fps + Δf instead of fps (eq. 5.23, sign: Δf = f_real −
    f_nominal).

    Returns ``approx`` (eq. 5.23 first form), ``linear`` (its second form) and ``exact`` (c' =
    T̃_CAM / T_B − M).
    """
    m = packet_length(bits, header)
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


def design(
    fps: float,
    bits: int,
    header: str = "long",
    *,
    exposure_s: float = DEFAULTS["exposure_s"],
    low: float = DEFAULTS["low"],
    high: float = DEFAULTS["high"],
    threshold_error: float = DEFAULTS["threshold_error"],
    noise_max: float = DEFAULTS["noise_max"],
    jitter_s: float = DEFAULTS["jitter_s"],
    spb: float | None = None,
    cam_freq_error_hz: float | None = None,
) -> dict[str, float | int | bool]:
    """RUPSOOK design for a camera at ``fps`` (eq. 5.2–5.17, 5.21, 5.23).

    With ``spb`` the symbol period follows from it (c = 2/spb); otherwise from c_opt. a_λ = λ/T_B
    depends on T_B, which depends on c; the fixed point is found by iteration. ``response_time_s``
    is the worst-case time to the first decoded packet as §5.3.4 counts it: almost two packets,
    2·ceil(M/c) frames. ``response_time_decoder_s`` adds what a real single-packet decoder also
    waits for when the recording starts inside a header run (the ≥ 5 H samples of HHH cannot be
    recognized from a partial run): ceil(3/c) frames.
    """
    from ringdot.protocol.packet import check_bits

    bits = check_bits(bits)
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    if spb is not None and not spb > 0:
        raise RingdotError(f"spb must be positive, got {spb!r}")
    m = packet_length(bits, header)
    t_cam = 1.0 / fps
    lam = unsafe_width_s(exposure_s, low, high, threshold_error, noise_max, jitter_s)
    c = 2.0 / spb if spb is not None else 0.55
    for _ in range(50):
        t_b = t_cam / (m + c)
        a = lam / t_b
        c_new = 2.0 / spb if spb is not None else 0.55 + 0.15 * a
        if abs(c_new - c) < 1e-15:
            break
        c = c_new
    t_b = t_cam / (m + c)
    a = lam / t_b
    c_min, c_max, c_opt = c_range(a)
    samples_per_packet = m / c
    out: dict[str, float | int | bool] = {
        "M": m,
        "lambda_s": lam,
        "a_lambda": a,
        "c_min": c_min,
        "c_max": c_max,
        "c_opt": c_opt,
        "c": c,
        "spb_min": 2.0 / c_max if c_max > 0 else math.inf,
        "spb_max": 2.0 / c_min,
        "spb_opt": 2.0 / c_opt,
        "spb": 2.0 / c,
        "feasible": bool(a < 1.0 / 7.0),
        "robust": bool(c_min < c < c_max),
        "symbol_period_s": t_b,
        "samples_per_packet": samples_per_packet,
        "response_time_s": 2.0 * math.ceil(samples_per_packet - 1e-9) * t_cam,
        "response_time_decoder_s": (2.0 * math.ceil(samples_per_packet - 1e-9) + math.ceil(3.0 / c))
        * t_cam,
    }
    if cam_freq_error_hz is not None:
        r = spb_real(2.0 / c, fps, bits, header, cam_freq_error_hz)
        out["spb_real"] = r["approx"]
        out["spb_real_exact"] = r["exact"]
    return out


def timing_for(
    fps: float,
    bits: int,
    header: str,
    spb: float,
    clock_hz: float = DEFAULT_CLOCK_HZ,
    led_keys: str = "ring_dot",
    *,
    carrier_n: int = 4,
    hf_half_period: int = 400,
) -> Timing:
    """Beacon timing for a RUPSOOK design: T_B = T_CAM / (M + 2/spb), rounded to Q16 ticks (eq. 5.3,
    5.21).

    ``led_keys`` does not change the timing; it is validated so that a design names a complete
    program.
    """
    from ringdot.protocol.packet import LED_KEYS, check_bits

    if led_keys not in LED_KEYS:
        raise RingdotError(f"led_keys must be one of {', '.join(LED_KEYS)}, got {led_keys!r}")
    bits = check_bits(bits)
    if not fps > 0:
        raise RingdotError(f"fps must be positive, got {fps!r}")
    if not spb > 0:
        raise RingdotError(f"spb must be positive, got {spb!r}")
    m = packet_length(bits, header)
    t_b = 1.0 / (fps * (m + 2.0 / spb))
    return Timing.from_seconds(
        t_b, clock_hz=clock_hz, carrier_n=carrier_n, hf_half_period=hf_half_period
    )


def pattern_spb_from_protocol(spb: float, m: int) -> float:
    """SPB read on the HL… measurement pattern when the beacon keeps the protocol's T_B (§5.3.3).

    The pattern has period 2 T_B and the camera step is (M + c) T_B: for even M the equivalent step
    is c T_B (reads the protocol SPB), for odd M it aliases to (1 − c) T_B, which reads 2 / (1 − c).
    """
    c = 2.0 / spb
    if m % 2 == 0:
        return spb
    if not 0 < c < 1:
        raise RingdotError(f"spb {spb} gives c={c}, outside 0..1")
    return 2.0 / (1.0 - c)


def protocol_spb_from_pattern(pattern_spb: float, m: int) -> float:
    """Inverse of :func:`pattern_spb_from_protocol`: protocol SPB from the SPB measured on the
    pattern."""
    if m % 2 == 0:
        return pattern_spb
    if not pattern_spb > 2:
        raise RingdotError(f"a pattern SPB must exceed 2 for odd M, got {pattern_spb}")
    return 2.0 * pattern_spb / (pattern_spb - 2.0)
