"""Integrated intensity of a tracked beacon in a fixed aperture (sub-threshold decoding).

A small, dim beacon is a blob of a few pixels; in the frames where only its smaller LED is lit (a
RUPSOOK ``Y`` with ring/dot keys) or where it is dimmer, the blob may fall below the detection
threshold Q and vanish, and the blob's own intensity sum changes with how many pixels pass Q. The
decoder needs one comparable number per frame instead: the sum of (raw − background floor) over a
square aperture around the track (its blob centroid, or the tracker's prediction when no blob was
found), the same aperture in every frame. That is the integral of eq. 2.3 over the beacon's image,
independent of Q, so a beacon is decoded as long as it is tracked.

Sub-threshold tracking: once a track is identified, a frame without its blob still measures it
when the aperture around the tracker's prediction holds a significant sum (``FAINT_SNR`` aperture
noise units): :func:`faint_centroid` gives the position (the centroid of the pixels clearly above
the floor), so the track is followed, and decoded, while its blob stays under Q.

Signal quality: the aperture's noise is σ·(2r + 1) (σ the frame's pixel noise, r the aperture
radius); the identifier reports the swing of a track's recent sums in units of it
(``TrackIdentity.signal_quality``).
"""

from __future__ import annotations

import math

import numpy as np

MIN_RADIUS = 3


def aperture_radius(max_area: float) -> int:
    """Half-width of the aperture for a track whose largest blob had ``max_area`` pixels: the
    blob's radius plus two pixels of blur margin, at least ``MIN_RADIUS``."""
    return max(MIN_RADIUS, int(math.ceil(math.sqrt(max(max_area, 0.0) / math.pi))) + 2)


def _window(raw: np.ndarray, u: float, v: float, radius: int) -> tuple[np.ndarray, int, int]:
    """The (2·radius + 1)² pixels around (u, v), clipped to the frame, and its corner (x0, y0)."""
    h, w = raw.shape
    cu, cv = int(round(u)), int(round(v))
    x0, y0 = max(0, cu - radius), max(0, cv - radius)
    x1, y1 = max(x0, min(w, cu + radius + 1)), max(y0, min(h, cv + radius + 1))  # empty off-frame
    return raw[y0:y1, x0:x1], x0, y0


def aperture_sum(raw: np.ndarray, u: float, v: float, radius: int, floor: float) -> float:
    """Σ (raw − floor) over the (2·radius + 1)² pixels around (u, v), clipped to the frame; pixels
    outside the frame count as the floor (0)."""
    patch, _, _ = _window(raw, u, v, radius)
    if patch.size == 0:
        return 0.0
    return float(patch.sum(dtype=np.float64)) - floor * patch.size


FAINT_SNR = 5.0
"""An aperture sum of at least this many aperture noise units σ·(2r + 1) shows a beacon."""
FAINT_PIXEL_SIGMAS = 2.0
"""Pixels this many σ above the floor weight the sub-threshold centroid (pure noise would pull it
to the aperture's centre)."""


def faint_centroid(
    raw: np.ndarray, u: float, v: float, radius: int, floor: float, sigma: float
) -> tuple[float, float] | None:
    """Where a beacon below the detection threshold lies in the aperture around (u, v): the
    weighted centroid of (raw − floor − 2σ)⁺, when the aperture sum is at least ``FAINT_SNR``
    aperture noise units; None when the aperture shows no beacon (or the noise is unknown)."""
    if not sigma > 0:
        return None
    total = aperture_sum(raw, u, v, radius, floor)
    if total < FAINT_SNR * sigma * (2 * radius + 1):
        return None
    patch, x0, y0 = _window(raw, u, v, radius)
    weight = np.clip(patch.astype(np.float64) - floor - FAINT_PIXEL_SIGMAS * sigma, 0.0, None)
    mass = float(weight.sum())
    if mass <= 0.0:
        return float(u), float(v)
    ys, xs = np.indices(weight.shape)
    return x0 + float((weight * xs).sum()) / mass, y0 + float((weight * ys).sum()) / mass
