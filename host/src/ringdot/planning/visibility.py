"""Which beacons a level, upward-looking camera sees from each floor cell.

A beacon is in view when its off-axis angle is inside the part of the lens's field of view that
lands on the sensor at every heading (:func:`view_limit`), its elevation is at least the planner's
minimum, and no obstacle box cuts the line of sight.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.formats.obstacles import Obstacle

_AZIMUTHS = 180
_ANGLES = 600


def view_limit(camera: CameraModel) -> float:
    """Largest off-axis angle (radians) whose whole circle of directions images onto the sensor:
    beyond it some heading of the vehicle would put a beacon off the sensor."""
    theta = np.linspace(0.0, camera.max_angle, _ANGLES)
    az = np.linspace(0.0, 2.0 * np.pi, _AZIMUTHS, endpoint=False)
    st = np.sin(theta)[None, :]
    shape = (_AZIMUTHS, _ANGLES)
    rays = np.stack(
        [
            np.cos(az)[:, None] * st,
            np.sin(az)[:, None] * st,
            np.broadcast_to(np.cos(theta)[None, :], shape),
        ],
        axis=-1,
    ).reshape(-1, 3)
    uv = camera.ray_to_pixel(rays)
    ok = (np.all(np.isfinite(uv), axis=1) & camera.contains(uv)).reshape(_AZIMUTHS, _ANGLES)
    first_off = np.where(ok.all(axis=1), _ANGLES, np.argmin(ok, axis=1))
    last_on = int(first_off.min()) - 1
    return float(theta[last_on]) if last_on >= 0 else 0.0


def blocked(points: np.ndarray, beacons: np.ndarray, obstacles: Sequence[Obstacle]) -> np.ndarray:
    """(G, N) True where the segment from point g to beacon n passes through an obstacle box
    (the slab test on every pair at once)."""
    p = np.asarray(points, dtype=float)[:, None, :]
    d = np.asarray(beacons, dtype=float)[None, :, :] - p
    out = np.zeros(d.shape[:2], dtype=bool)
    for box in obstacles:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (box.lo - p) * inv
            t2 = (box.hi - p) * inv
        # a zero direction component: inside the slab for all t, or never
        inside = (p >= box.lo) & (p <= box.hi)
        lo = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
        hi = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
        enter = np.max(lo, axis=2)
        leave = np.min(hi, axis=2)
        out |= (enter <= leave) & (leave > 0.0) & (enter < 1.0)
    return out


def visible(
    points: np.ndarray,
    beacons: np.ndarray,
    off_axis_limit: float,
    min_elevation: float,
    obstacles: Sequence[Obstacle] = (),
) -> np.ndarray:
    """(G, N) bool: beacon n is in view of a level camera at point g (rows x, y, z)."""
    p = np.asarray(points, dtype=float)
    b = np.asarray(beacons, dtype=float).reshape(-1, 3)
    dx = b[None, :, 0] - p[:, None, 0]
    dy = b[None, :, 1] - p[:, None, 1]
    dz = b[None, :, 2] - p[:, None, 2]
    elevation = np.arctan2(dz, np.hypot(dx, dy))
    ok = (elevation >= min_elevation) & (np.pi / 2 - elevation <= off_axis_limit)
    if obstacles and ok.any():
        ok &= ~blocked(p, b, obstacles)
    return ok
