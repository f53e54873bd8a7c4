"""Camera attitude: heading and tilt <-> the camera-to-world rotation.

The convention shared with the renderer's trajectories (:mod:`ringdot.sim.trajectory`)::

    R_world_from_camera = Rz(heading) @ Rx(tilt_x) @ Ry(tilt_y)

so the camera's up axis seen in its own frame is n = R^T e_z = (-sin ty cos tx, sin tx,
cos ty cos tx), and a gravity reading fixes (tilt_x, tilt_y) but not the heading.
"""

from __future__ import annotations

import math

import numpy as np


def rotation_world_from_camera(
    heading: float, tilt_x: float = 0.0, tilt_y: float = 0.0
) -> np.ndarray:
    """3x3 rotation whose columns are the camera axes in world coordinates."""
    ch, sh = math.cos(heading), math.sin(heading)
    cx, sx = math.cos(tilt_x), math.sin(tilt_x)
    cy, sy = math.cos(tilt_y), math.sin(tilt_y)
    rz = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    return rz @ rx @ ry


def up_in_camera(gravity: np.ndarray) -> np.ndarray:
    """Unit world-up vector in the camera frame from a gravity reading (either sign, as in
    :func:`ringdot.camera.tilt.tilt_rotation`: the upward one has positive z)."""
    g = np.asarray(gravity, dtype=float).reshape(3)
    norm = float(np.linalg.norm(g))
    if not (np.all(np.isfinite(g)) and norm > 0):
        raise ValueError(f"gravity: expected 3 finite numbers not all zero, got {gravity!r}")
    n = -g / norm
    return -n if n[2] < 0 else n


def tilt_from_up(up: np.ndarray) -> tuple[float, float]:
    """(tilt_x, tilt_y) of a camera whose frame sees world up along unit ``up``."""
    n = np.asarray(up, dtype=float)
    return math.asin(max(-1.0, min(1.0, float(n[1])))), math.atan2(-float(n[0]), float(n[2]))


def attitude_of(rotation: np.ndarray) -> tuple[float, float, float]:
    """(heading, tilt_x, tilt_y) of R_world_from_camera (inverse of the function above)."""
    r = np.asarray(rotation, dtype=float)
    tx, ty = tilt_from_up(r[2, :])  # row 2 of R = R^T e_z
    rest = r @ rotation_world_from_camera(0.0, tx, ty).T  # = Rz(heading)
    return math.atan2(rest[1, 0], rest[0, 0]), tx, ty
