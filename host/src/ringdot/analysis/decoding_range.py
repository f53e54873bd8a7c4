"""How far away a ring/dot beacon can be decoded (the decoding range), per fixture geometry.

Photometry of the renderer and of eq. 2.3–2.5: a pixel fully covered by an LED that is on for the
whole exposure reads ``gain`` LSB above the black level. A disc of area A at distance d, seen at
off-axis angle θ by an upward camera with the fixture facing straight down, covers

    A_px = A·cos θ / d² · f_r · f_t        (f_r = f radially; f_t = f·θ / sin θ tangentially)

pixels of an equidistant fisheye (r = f·θ); the ring (annulus) and the dot likewise. Two limits:

* detection: the X frames (ring lit) must pass the detector's adaptive threshold. A blob smaller
  than the Gaussian kernel is spread over about ``BLUR_AREA_PX`` pixels, so its blurred peak is
  ``gain·min(1, A_px/BLUR_AREA_PX)`` and must exceed ``max(noise_k·σ, min_contrast)``;
* decoding: the aperture intensity (:mod:`ringdot.vision.aperture`) swings by gain·(A_ring −
  A_dot)_px between X and Y frames, against the aperture noise σ·(2r + 1); the swing must be
  ``snr`` noise units.

The range is the smaller of the two distances; both scale as 1/d², so each is a square root.
"""

from __future__ import annotations

import math

from ringdot.vision.aperture import MIN_RADIUS

#: pixels a point-like blob is spread over by the detector's 5×5 Gaussian (σ ≈ 1.1 px: 2πσ²)
BLUR_AREA_PX = 7.6
DEFAULT_SNR = 10.0
DEFAULT_ANGLES_DEG = (0.0, 30.0, 60.0, 80.0)


def _pixel_scale(f_px: float, theta: float) -> float:
    """Pixels per steradian-ish area factor f_r · f_t of an equidistant lens at angle θ."""
    tangential = f_px * (theta / math.sin(theta) if theta > 1e-9 else 1.0)
    return f_px * tangential


def decoding_range(
    dot_diameter: float,
    ring_inner: float,
    ring_outer: float,
    f_px: float,
    *,
    gain: float = 200.0,
    read_noise: float = 2.0,
    noise_k: float = 6.0,
    min_contrast: float = 8.0,
    snr: float = DEFAULT_SNR,
    angle_deg: float = 0.0,
) -> dict[str, float]:
    """Decoding range (m) of one fixture at one off-axis angle, and which limit sets it."""
    theta = math.radians(angle_deg)
    ring = math.pi * (ring_outer**2 - ring_inner**2) / 4.0
    dot = math.pi * dot_diameter**2 / 4.0
    k = math.cos(theta) * _pixel_scale(f_px, theta)  # A_px = area · k / d²
    if k <= 0:
        return {"angle_deg": angle_deg, "range_m": 0.0, "detect_m": 0.0, "decode_m": 0.0}
    q = max(noise_k * read_noise, min_contrast)
    # detection: gain·A_px/BLUR_AREA ≥ q (point-like), or gain ≥ q (resolved)
    detect = math.sqrt(ring * k * gain / (q * BLUR_AREA_PX)) if gain > q else 0.0
    noise = read_noise * (2 * MIN_RADIUS + 1)
    swing = abs(ring - dot) * k * gain
    decode = math.sqrt(swing / (snr * noise)) if noise > 0 else math.inf
    return {
        "angle_deg": angle_deg,
        "range_m": min(detect, decode),
        "detect_m": detect,
        "decode_m": decode,
    }


def range_table(
    geometries: dict[str, tuple[float, float, float]],
    f_px: float,
    angles_deg=DEFAULT_ANGLES_DEG,
    **kw,
) -> list[dict[str, float | str]]:
    """:func:`decoding_range` for every named geometry (dot, ring inner, ring outer diameters, m)
    and angle."""
    rows: list[dict[str, float | str]] = []
    for name, (dot, inner, outer) in geometries.items():
        for a in angles_deg:
            rows.append(
                {"geometry": name, **decoding_range(dot, inner, outer, f_px, angle_deg=a, **kw)}
            )
    return rows
