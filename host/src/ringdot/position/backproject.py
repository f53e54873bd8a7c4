"""Back-projection: where a beacon (or a passive light) should appear from a given pose.

The localiser uses it to name blobs once a pose exists: it predicts each known light's
azimuth/elevation and pixel (through a camera model's ``ray_to_pixel``); the naming rule that
matches tracks to those pixels is :func:`ringdot.localization.naming.backproject_names`.
Conventions as in :mod:`ringdot.position.bearings`: azimuth = world direction - heading.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .angles import wrap


def predict_bearings(
    points_xyz: Any, x: float, y: float, z: float, heading: float
) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame azimuths and elevations (radians) of world points (N, 3) from a level camera."""
    p = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
    dx, dy, dz = p[:, 0] - x, p[:, 1] - y, p[:, 2] - z
    az = wrap(np.arctan2(dy, dx) - heading)
    el = np.arctan2(dz, np.hypot(dx, dy))
    return np.asarray(az), el


def bearings_to_rays(azimuth: Any, elevation: Any) -> np.ndarray:
    """Unit rays (N, 3) in the level camera frame from azimuth/elevation."""
    a = np.asarray(azimuth, dtype=float)
    e = np.asarray(elevation, dtype=float)
    ce = np.cos(e)
    return np.stack([ce * np.cos(a), ce * np.sin(a), np.sin(e)], axis=-1)


def predict_rays(
    points_xyz: Any, x: float, y: float, z: float, heading: float, tilt: np.ndarray | None = None
) -> np.ndarray:
    """Unit rays (N, 3) towards world points in the *physical* camera frame.

    ``tilt``: optional 3x3 rotation taking physical-camera coordinates to the level frame (the
    matrix :func:`ringdot.position.bearings.tilt_matrix` builds from gravity); its transpose is
    applied here.
    """
    az, el = predict_bearings(points_xyz, x, y, z, heading)
    rays = bearings_to_rays(az, el)
    if tilt is not None:
        rays = rays @ np.asarray(tilt, dtype=float)  # R^T v for each row v
    return rays


def predict_pixels(
    camera: Any,
    points_xyz: Any,
    x: float,
    y: float,
    z: float,
    heading: float,
    tilt: np.ndarray | None = None,
) -> np.ndarray:
    """Pixel positions (N, 2) of world points through ``camera.ray_to_pixel``."""
    return np.asarray(
        camera.ray_to_pixel(predict_rays(points_xyz, x, y, z, heading, tilt)), dtype=float
    )
