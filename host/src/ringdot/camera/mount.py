"""A camera model in the vehicle frame: the bare camera behind its mount rotation.

``MountedCamera(camera)`` maps pixels to rays in the vehicle frame, r_vehicle = R r_camera with
R = ``camera.mount_rotation`` (R_vehicle_from_camera), and back. Everything positioning does
with a camera model (bearings, back-projection, field-of-view checks on pixels) then yields the
vehicle's pose; ``to_dict`` is the wrapped camera's, mount included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringdot.camera.model import CameraModel, as_points


@dataclass(frozen=True)
class MountedCamera(CameraModel):
    camera: CameraModel | None = None

    def __post_init__(self) -> None:
        if self.camera is None:
            raise ValueError("MountedCamera needs the camera behind the mount")

    @property
    def max_angle(self) -> float:
        return self.camera.max_angle

    def pixel_to_ray(self, uv: np.ndarray) -> np.ndarray:
        return self.camera.pixel_to_ray(uv) @ self.camera.mount_rotation.T

    def ray_to_pixel(self, rays: np.ndarray) -> np.ndarray:
        return self.camera.ray_to_pixel(as_points(rays, 3, "rays") @ self.camera.mount_rotation)

    def to_dict(self) -> dict:
        return self.camera.to_dict()

    def on_vehicle(self) -> CameraModel:
        return self
