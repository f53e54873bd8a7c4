"""RUPSOOK design for a program (dissertation §5.1, §5.3): :func:`design` (robust c range, c_opt,
SPB, symbol period, response time, SPB under camera frequency error) and :func:`timing_for`, for
B bits and a header. The formulas themselves, in terms of the packet length M, are in
:mod:`ringdot.analysis.spb`.

Notation: T_CAM = 1/fps, T_B symbol period, M = N_HEAD + 2B symbols (eq. 5.2), T_CAM = T_B (M + c)
(eq. 5.3), δ_E = c T_B (eq. 5.4), SPB = 2/c (eq. 5.21), λ = a_λ T_B unsafe width (eq. 5.13).
"""

from __future__ import annotations

import math

from ringdot.analysis.spb import (
    DEFAULTS,
    c_range,
    design_point,
    slip_symbol_period,
    spb_real,
    unsafe_width_s,
)
from ringdot.errors import RingdotError
from ringdot.protocol.packet import LED_KEYS, check_bits
from ringdot.protocol.rupsook import packet_length
from ringdot.protocol.timing import DEFAULT_CLOCK_HZ, Timing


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
    2·ceil(M/c) frames (the early-ID mode's worst case). ``response_time_decoder_s`` adds what a
    real single-packet decoder also waits for when the recording starts inside a header run (the
    ≥ 5 H samples of HHH cannot be recognized from a partial run): ceil(3/c) frames; it also bounds
    the frame-rate-adaptive decoder's first ID at the nominal rate. ``response_time_confirmed_s``
    adds one packet for the identifier's default confirmation (two agreeing packets).
    ``adaptive_fps_error_min/max``: :func:`adaptive_fps_band`.
    """
    bits = check_bits(bits)
    m = packet_length(bits, header)
    lam = unsafe_width_s(exposure_s, low, high, threshold_error, noise_max, jitter_s)
    c, t_b, a = design_point(fps, m, lam, spb)
    t_cam = 1.0 / fps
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
    packet_frames = math.ceil(samples_per_packet - 1e-9)
    out["response_time_confirmed_s"] = out["response_time_decoder_s"] + packet_frames * t_cam
    lo, hi = adaptive_fps_band(m, c)
    out["adaptive_fps_error_min"] = lo
    out["adaptive_fps_error_max"] = hi
    if cam_freq_error_hz is not None:
        r = spb_real(2.0 / c, fps, m, cam_freq_error_hz)
        out["spb_real"] = r["approx"]
        out["spb_real_exact"] = r["exact"]
    return out


def adaptive_fps_band(m: int, c: float) -> tuple[float, float]:
    """Relative camera frame-rate errors (ε = f_real/f_nominal − 1) the frame-rate-adaptive decoder
    covers for a slip design c: its rate search (±``DEFAULT_RATE_TOLERANCE``) and a slip of at least
    ``SLIP_FLOOR`` symbols per frame, c'(ε) = (M + c)/(1 + ε) − M (eq. 5.23, exact form)."""
    from ringdot.protocol.rate_adaptive import DEFAULT_RATE_TOLERANCE, SLIP_FLOOR

    tol = DEFAULT_RATE_TOLERANCE
    # c' falls as ε grows: it reaches +floor at ε₊ and −floor at ε₋ (a backwards sweep)
    up = (m + c) / (m + SLIP_FLOOR) - 1.0
    if c < SLIP_FLOOR:  # the design itself sweeps too slowly
        return 0.0, 0.0
    return -tol, min(tol, up)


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
    if led_keys not in LED_KEYS:
        raise RingdotError(f"led_keys must be one of {', '.join(LED_KEYS)}, got {led_keys!r}")
    bits = check_bits(bits)
    t_b = slip_symbol_period(fps, packet_length(bits, header), spb)
    return Timing.from_seconds(
        t_b, clock_hz=clock_hz, carrier_n=carrier_n, hf_half_period=hf_half_period
    )
