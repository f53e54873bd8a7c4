"""Tilt (inclination) compensation from a measured gravity vector, Lookup paper §III-C2, eq. 3-4.

``gravity`` is the direction of gravitational acceleration expressed in the camera frame: for a
level, upward-looking camera it is (0, 0, -1). An accelerometer at rest reports the opposite vector
(the specific force); since ringdot's camera looks up (tilt below 90 degrees), the "up" vector n is
taken as whichever of +-gravity / |gravity| points into the camera's upper hemisphere, so either
reading works (the same rule as ``ringdot.position.bearings``). n has azimuth
alpha = atan2(n_y, n_x) and off-axis angle beta = atan2(|(n_x, n_y)|, n_z); eq. 3 composes

    T_inc = Rz(alpha) @ Ry(-beta) @ Rz(-alpha)

which turns n onto +z by the smallest rotation (about the horizontal axis perpendicular to the
tilt), so the camera's heading is not changed. Eq. 4 applies it to every detected ray.
"""

from __future__ import annotations

import numpy as np

from ringdot.camera.model import as_points


def tilt_rotation(gravity: np.ndarray) -> np.ndarray:
    """The 3x3 matrix T_inc of eq. 3 for a gravity vector in the camera frame (any length > 0)."""
    g = np.asarray(gravity, dtype=float).reshape(-1)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity: expected 3 finite numbers, got {gravity!r}")
    norm = float(np.linalg.norm(g))
    if norm == 0:
        raise ValueError("gravity: the zero vector has no direction")
    nx, ny, nz = -g / norm
    if nz < 0:  # an accelerometer's specific force (pointing up) was given: same up vector
        nx, ny, nz = -nx, -ny, -nz
    alpha = np.arctan2(ny, nx)
    beta = np.arctan2(np.hypot(nx, ny), nz)
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    rz = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cb, 0.0, -sb], [0.0, 1.0, 0.0], [sb, 0.0, cb]])
    return rz @ ry @ rz.T


def level_rays(rays: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) camera rays into the levelled frame whose +z is opposite to gravity (eq. 4)."""
    rays = as_points(rays, 3, "rays")
    return rays @ tilt_rotation(gravity).T
