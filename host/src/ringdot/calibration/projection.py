"""World points -> pixels for many frames at once: the prediction of every bundle adjustment here.

Observation k of frame ``frame[k]`` sees world point ``points[k]`` from a camera at
``centre[frame[k]]`` with R_world_from_camera ``rot[frame[k]]``: pixel = camera(R^T (P - C)).
"""

from __future__ import annotations

import numpy as np

from ringdot.camera.model import CameraModel


def camera_rays(rot: np.ndarray, centre: np.ndarray, frame: np.ndarray, points: np.ndarray):
    """(K, 3) rays R^T (P - C) in the camera frame (not normalised)."""
    return np.einsum("kji,kj->ki", rot[frame], points - centre[frame])


def project(
    camera: CameraModel, rot: np.ndarray, centre: np.ndarray, frame: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """(K, 2) pixels (NaN outside the field of view)."""
    return camera.ray_to_pixel(camera_rays(rot, centre, frame, points))
