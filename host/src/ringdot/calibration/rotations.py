"""Batched attitude rotations R = Rz(heading) Rx(tilt_x) Ry(tilt_y) (the convention of
:mod:`ringdot.position.rotation`) for many frames at once."""

from __future__ import annotations

import numpy as np


def rotations(heading: np.ndarray, tilt_x: np.ndarray, tilt_y: np.ndarray) -> np.ndarray:
    """(F, 3, 3) R_world_from_body for F attitudes."""
    ch, sh = np.cos(heading), np.sin(heading)
    cx, sx = np.cos(tilt_x), np.sin(tilt_x)
    cy, sy = np.cos(tilt_y), np.sin(tilt_y)
    z, o = np.zeros_like(ch), np.ones_like(ch)
    rz = np.stack([ch, -sh, z, sh, ch, z, z, z, o], axis=-1).reshape(-1, 3, 3)
    rx = np.stack([o, z, z, z, cx, -sx, z, sx, cx], axis=-1).reshape(-1, 3, 3)
    ry = np.stack([cy, z, sy, z, o, z, -sy, z, cy], axis=-1).reshape(-1, 3, 3)
    return rz @ rx @ ry
