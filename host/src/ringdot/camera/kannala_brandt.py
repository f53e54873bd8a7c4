"""Kannala-Brandt fisheye model (OpenCV's ``cv2.fisheye`` model), valid beyond 90 degrees.

For a ray (x, y, z) the off-axis angle is theta = atan2(|(x, y)|, z), so rays behind the image plane
(theta > pi/2) are handled; OpenCV's own projection uses atan(r) of the pinhole point and cannot.
The distorted angle is

    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)

and the pixel is u = fx (a + alpha b) + cx, v = fy b + cy with (a, b) = theta_d (x, y) / |(x, y)|
(alpha is OpenCV's skew, normally 0). With k1..k4 = 0 this is the equidistant lens r = f theta.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ringdot.camera.model import CameraModel, as_points, normalize_rays, off_axis_angle

_TABLE_SIZE = 4096
_NEWTON_STEPS = 6


@dataclass(frozen=True)
class KannalaBrandtModel(CameraModel):
    """Kannala-Brandt model; ``fov_deg`` (optional) limits the field of view below what the
    polynomial allows (otherwise valid while theta_d grows with theta, up to 180 deg)."""

    fx: float = 1.0
    fy: float = 1.0
    cx: float = 0.0
    cy: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0
    alpha: float = 0.0
    fov_deg: float | None = None

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError("kannala_brandt: fx and fy must be positive")
        if self.fov_deg is not None and not (0 < self.fov_deg <= 360):
            raise ValueError("kannala_brandt: fov_deg must be in (0, 360]")

    @property
    def k(self) -> np.ndarray:
        return np.array([self.k1, self.k2, self.k3, self.k4])

    def distort(self, theta: np.ndarray) -> np.ndarray:
        """theta_d(theta), the distorted angle."""
        t2 = theta * theta
        return theta * (1 + t2 * (self.k1 + t2 * (self.k2 + t2 * (self.k3 + t2 * self.k4))))

    def _distort_derivative(self, theta: np.ndarray) -> np.ndarray:
        t2 = theta * theta
        return 1 + t2 * (3 * self.k1 + t2 * (5 * self.k2 + t2 * (7 * self.k3 + t2 * 9 * self.k4)))

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        limit = np.pi if self.fov_deg is None else min(np.pi, np.radians(self.fov_deg) / 2)
        theta = np.linspace(0.0, limit, _TABLE_SIZE)
        td = self.distort(theta)
        rising = np.diff(td) > 0
        stop = len(theta) if rising.all() else int(np.argmin(rising)) + 1
        if stop < 2:
            raise ValueError("kannala_brandt: distortion coefficients give no usable field of view")
        return theta[:stop], td[:stop]

    @property
    def max_angle(self) -> float:
        return float(self._table[0][-1])

    def undistort_angle(self, theta_d: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`distort` on the monotonic range (table start, then Newton)."""
        th_tab, td_tab = self._table
        theta = np.interp(theta_d, td_tab, th_tab)
        for _ in range(_NEWTON_STEPS):
            f = self.distort(theta) - theta_d
            theta = np.clip(theta - f / self._distort_derivative(theta), 0.0, th_tab[-1])
        return theta

    def pixel_to_ray(self, uv: np.ndarray) -> np.ndarray:
        uv = as_points(uv, 2, "uv")
        b = (uv[:, 1] - self.cy) / self.fy
        a = (uv[:, 0] - self.cx) / self.fx - self.alpha * b
        theta_d = np.hypot(a, b)
        theta = self.undistort_angle(theta_d)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(theta_d > 0, np.sin(theta) / np.where(theta_d > 0, theta_d, 1.0), 0.0)
        rays = normalize_rays(np.stack([a * scale, b * scale, np.cos(theta)], axis=1))
        rays[theta_d > self._table[1][-1] * (1 + 1e-9)] = np.nan
        return rays

    def ray_to_pixel(self, rays: np.ndarray) -> np.ndarray:
        rays = as_points(rays, 3, "rays")
        rho = np.hypot(rays[:, 0], rays[:, 1])
        theta = off_axis_angle(rays)
        td = self.distort(theta)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(rho > 0, td / np.where(rho > 0, rho, 1.0), 0.0)
        a, b = rays[:, 0] * scale, rays[:, 1] * scale
        uv = np.stack([self.fx * (a + self.alpha * b) + self.cx, self.fy * b + self.cy], axis=1)
        outside = ~(theta <= self.max_angle * (1 + 1e-12))
        uv[outside | ~np.isfinite(rays).all(axis=1) | (np.linalg.norm(rays, axis=1) == 0)] = np.nan
        return uv

    def to_dict(self) -> dict:
        d: dict = {"model": "kannala_brandt"}
        for name in ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"):
            d[name] = float(getattr(self, name))
        if self.alpha:
            d["alpha"] = float(self.alpha)
        if self.fov_deg is not None:
            d["fov_deg"] = float(self.fov_deg)
        d.update(self._timing_dict())
        return d


def equidistant(
    width: int = 1280,
    height: int = 1024,
    fov_deg: float = 185.0,
    image_circle_px: float | None = None,
    *,
    fps: float = 30.0,
    exposure_s: float = 1e-3,
    mount_tilt: tuple[float, float] = (0.0, 0.0),
) -> KannalaBrandtModel:
    """An ideal equidistant fisheye (r = f theta) for simulations, e.g. the 185 degree lens.

    The image circle (diameter ``image_circle_px``, default the sensor's shorter side) spans
    the full field of view; the centre is the sensor centre.
    """
    circle = float(min(width, height) if image_circle_px is None else image_circle_px)
    f = (circle / 2.0) / np.radians(fov_deg / 2.0)
    return KannalaBrandtModel(
        int(width),
        int(height),
        fx=f,
        fy=f,
        cx=(width - 1) / 2.0,
        cy=(height - 1) / 2.0,
        fov_deg=float(fov_deg),
        fps=fps,
        exposure_s=exposure_s,
        mount_tilt=mount_tilt,
    )
