"""Pixels -> bearings.

Conventions (used by every module of :mod:`ringdot.position`):

* **Camera frame**: right-handed, z along the optical axis, which points *up* for a level camera;
  x and y span the image plane (the same axes as a camera model's ``pixel_to_ray`` and OpenCV's).
* **Level frame**: the camera frame rotated so that z is exactly world up (tilt compensated,
  Lookup eq. 3-4); for an ideally mounted camera the two coincide.
* **Azimuth** alpha = atan2(ray_y, ray_x) in the level frame: the direction of the ray projected on
  the horizontal plane, from the camera +x axis, counter-clockwise seen from above (z up), radians
  in [-pi, pi).
* **Elevation** = atan2(ray_z, hypot(ray_x, ray_y)): angle above the horizontal plane (0 on the
  camera's horizon, pi/2 straight up). Rays more than 90 deg off axis have negative elevation;
  nothing ever divides by ray_z.
* **Heading** phi = rotation of the camera x axis from the world x axis (counter-clockwise from
  above), so the world direction from the camera to a beacon is beta = alpha + phi (eq. 7.20).
* **Gravity**: a 3-vector in the camera frame along the vertical; either sign is accepted
  (accelerometer reading or gravity direction), the upward one being the one with positive z,
  since the camera looks upwards.

The bearings and poses JSONL files are read and written by :mod:`ringdot.formats.bearings` and
:mod:`ringdot.formats.poses`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ringdot.camera.tilt import tilt_rotation

from .angles import wrap


def tilt_matrix(gravity: Any) -> np.ndarray:
    """Rotation T_inc (Lookup eq. 3) taking tilted-camera coordinates to the level frame.

    One implementation serves the whole package: :func:`ringdot.camera.tilt.tilt_rotation`
    (either sign of the gravity reading is accepted; T maps the up vector to +z).
    """
    return tilt_rotation(gravity)


def level_rays(rays: Any, gravity: Any = None) -> np.ndarray:
    """Apply tilt compensation (Lookup eq. 4) to unit rays (N, 3); unchanged without gravity."""
    r = np.asarray(rays, dtype=float).reshape(-1, 3)
    return r if gravity is None else r @ tilt_rotation(gravity).T


def rays_to_bearings(rays: Any, gravity: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Azimuths, elevations (radians) of camera-frame rays (N, 3); tilt-compensated with gravity."""
    r = level_rays(rays, gravity)
    az = np.arctan2(r[:, 1], r[:, 0])
    el = np.arctan2(r[:, 2], np.hypot(r[:, 0], r[:, 1]))
    return np.asarray(wrap(az)) if az.size else az, el


def pixels_to_bearings(camera: Any, uv: Any, gravity: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) -> azimuths, elevations via ``camera.pixel_to_ray`` and tilt compensation."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    if len(uv) == 0:
        return np.zeros(0), np.zeros(0)
    return rays_to_bearings(camera.pixel_to_ray(uv), gravity)
