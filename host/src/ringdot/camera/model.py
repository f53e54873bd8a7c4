"""The interface every camera model implements: pixels <-> unit bearing vectors.

Camera frame (all models): +z along the optical axis (up for an upward-looking camera), +x toward
increasing u (image column), +y toward increasing v (image row); right-handed. Pixel coordinates are
(u, v) = (column, row) with (0, 0) at the centre of the top-left pixel.

Fisheye lenses see more than a hemisphere, so rays are unit vectors and no code path divides by z.

The mount: ``mount_tilt`` = (tilt_x, tilt_y), radians, is the camera's tilt on the vehicle,
R_vehicle_from_camera = Rx(tilt_x) Ry(tilt_y) (the attitude convention of
``ringdot.position.rotation`` with heading 0; a yaw on the mount is part of the heading). Poses
are the vehicle's: :meth:`CameraModel.on_vehicle` is the model whose rays are in the vehicle frame;
``pixel_to_ray`` / ``ray_to_pixel`` of the model itself are the bare camera.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace

import numpy as np

DEFAULT_FPS = 30.0
DEFAULT_EXPOSURE_S = 1e-3


def as_points(arr: object, width: int, name: str) -> np.ndarray:
    """``arr`` as a float (N, width) array; a single point of shape (width,) becomes (1, width)."""
    a = np.asarray(arr, dtype=float)
    if a.ndim == 1 and a.shape[0] == width:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name}: expected an (N, {width}) array, got shape {a.shape}")
    return a


def normalize_rays(rays: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (zero rows become NaN)."""
    n = np.linalg.norm(rays, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = rays / n
    out[(n[:, 0] == 0)] = np.nan
    return out


def off_axis_angle(rays: np.ndarray) -> np.ndarray:
    """Angle between each ray and the optical axis +z, in [0, pi] (atan2: valid beyond 90 deg)."""
    return np.arctan2(np.hypot(rays[:, 0], rays[:, 1]), rays[:, 2])


@dataclass(frozen=True)
class CameraModel(ABC):
    """A calibrated camera: geometry (subclass) plus sensor size and timing.

    ``max_angle`` is the largest off-axis angle (radians) the model maps; rays beyond it project to
    NaN. Pixels of rays inside it may still fall outside the sensor (see :meth:`contains`).
    """

    width: int
    height: int
    fps: float = field(default=DEFAULT_FPS, kw_only=True)
    exposure_s: float = field(default=DEFAULT_EXPOSURE_S, kw_only=True)
    mount_tilt: tuple[float, float] = field(default=(0.0, 0.0), kw_only=True)
    gain: float | None = field(default=None, kw_only=True)
    """Sensor gain to set on a live camera (the device's own units, V4L2 ``gain``); None: leave
    the device's setting."""

    @property
    @abstractmethod
    def max_angle(self) -> float:
        """Largest off-axis angle (radians) inside the model's field of view."""

    @abstractmethod
    def pixel_to_ray(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) pixels (u = column, v = row) -> (N, 3) unit rays in the camera frame.

        Pixels beyond the model's valid image radius give NaN rows.
        """

    @abstractmethod
    def ray_to_pixel(self, rays: np.ndarray) -> np.ndarray:
        """(N, 3) rays (any length > 0) -> (N, 2) pixels; NaN rows outside the field of view."""

    @abstractmethod
    def to_dict(self) -> dict:
        """The model as a ``camera.yaml`` mapping (inline form)."""

    def with_timing(self, fps: float | None = None, exposure_s: float | None = None) -> CameraModel:
        """A copy with another frame rate and/or exposure time."""
        return replace(
            self,
            fps=self.fps if fps is None else float(fps),
            exposure_s=self.exposure_s if exposure_s is None else float(exposure_s),
        )

    @property
    def mount_rotation(self) -> np.ndarray:
        """R_vehicle_from_camera = Rx(tilt_x) Ry(tilt_y) of :attr:`mount_tilt`."""
        tx, ty = (float(v) for v in self.mount_tilt)
        cx, sx, cy, sy = np.cos(tx), np.sin(tx), np.cos(ty), np.sin(ty)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
        ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
        return rx @ ry

    def on_vehicle(self) -> CameraModel:
        """The camera seen from the vehicle: a model whose rays are in the vehicle frame (the
        mount applied); this model itself when the mount is level."""
        if not any(self.mount_tilt):
            return self
        return MountedCamera(
            self.width, self.height, fps=self.fps, exposure_s=self.exposure_s, camera=self
        )

    def to_vehicle(self, vector: np.ndarray) -> np.ndarray:
        """A camera-frame direction (e.g. a gravity reading) in the frame of :meth:`on_vehicle`."""
        if not any(self.mount_tilt):
            return vector
        return self.mount_rotation @ np.asarray(vector, dtype=float).reshape(3)

    def from_vehicle(self, vector: np.ndarray) -> np.ndarray:
        """A direction in the frame of :meth:`on_vehicle` in camera axes (:meth:`to_vehicle`
        undone)."""
        if not any(self.mount_tilt):
            return vector
        return self.mount_rotation.T @ np.asarray(vector, dtype=float).reshape(3)

    def contains(self, uv: np.ndarray) -> np.ndarray:
        """(N,) bool: the pixel lies on the sensor (pixel centres span 0..width-1, 0..height-1)."""
        uv = as_points(uv, 2, "uv")
        with np.errstate(invalid="ignore"):
            return (
                (uv[:, 0] >= -0.5)
                & (uv[:, 0] < self.width - 0.5)
                & (uv[:, 1] >= -0.5)
                & (uv[:, 1] < self.height - 0.5)
            )

    @property
    def field_of_view_deg(self) -> float:
        """Full field of view (twice ``max_angle``), in degrees."""
        return float(np.degrees(2.0 * self.max_angle))

    def _timing_dict(self) -> dict:
        d = {
            "width": int(self.width),
            "height": int(self.height),
            "fps": float(self.fps),
            "exposure_s": float(self.exposure_s),
        }
        if any(self.mount_tilt):
            d["mount_tilt"] = [float(v) for v in self.mount_tilt]
        if self.gain is not None:
            d["gain"] = float(self.gain)
        return d


@dataclass(frozen=True)
class MountedCamera(CameraModel):
    """A camera model in the vehicle frame: the bare ``camera`` behind its mount rotation.

    Pixels map to rays r_vehicle = R r_camera, R = ``camera.mount_rotation``
    (R_vehicle_from_camera), and back, so everything positioning does with a camera model
    (bearings, back-projection, field-of-view checks on pixels) yields the vehicle's pose;
    ``to_dict`` is the wrapped camera's, mount included.
    """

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

    def to_vehicle(self, vector: np.ndarray) -> np.ndarray:
        """A camera-frame direction (e.g. gravity) in the vehicle frame."""
        return self.camera.mount_rotation @ np.asarray(vector, dtype=float).reshape(3)

    def from_vehicle(self, vector: np.ndarray) -> np.ndarray:
        """A vehicle-frame direction in the camera's axes."""
        return self.camera.mount_rotation.T @ np.asarray(vector, dtype=float).reshape(3)
