"""What the renderer puts into the world besides the beacons: mirrors, occluders, hidden intervals,
and the sensor/timing settings (gain, noise, bit depth, blur, frame-rate error, jitter, drops)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _vec3(v: object, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected 3 finite numbers, got {v!r}")
    return a


@dataclass(frozen=True, eq=False)
class Mirror:
    """A specular plane (polished floor, glass wall) through ``point`` with unit ``normal``
    toward the room. Beacons in front of it appear a second time, mirrored, ``reflectance``
    times as bright, while the camera is in front of it too. ``ids`` limits which beacons reflect
    (None: all). ``bounds`` = (min xyz, max xyz) limits the reflecting part of the plane to a box
    (a rack face, a window): an image is seen only where its light meets the plane inside it."""

    point: np.ndarray
    normal: np.ndarray
    reflectance: float = 0.3
    ids: frozenset[int] | None = None
    bounds: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(self.point, "mirror point"))
        n = _vec3(self.normal, "mirror normal")
        if np.linalg.norm(n) == 0:
            raise ValueError("mirror normal: zero vector")
        object.__setattr__(self, "normal", n / np.linalg.norm(n))
        if not 0 <= self.reflectance <= 1:
            raise ValueError("mirror reflectance: expected 0..1")
        if self.ids is not None:
            object.__setattr__(self, "ids", frozenset(int(i) for i in self.ids))
        if self.bounds is not None:
            lo, hi = (_vec3(b, "mirror bounds") for b in self.bounds)
            if np.any(hi < lo):
                raise ValueError("mirror bounds: expected (min xyz, max xyz)")
            object.__setattr__(self, "bounds", (lo, hi))

    def reflect_point(self, p: np.ndarray) -> np.ndarray:
        return p - 2.0 * float(np.dot(p - self.point, self.normal)) * self.normal

    def reflect_direction(self, d: np.ndarray) -> np.ndarray:
        return d - 2.0 * float(np.dot(d, self.normal)) * self.normal

    def in_front(self, p: np.ndarray) -> bool:
        return float(np.dot(p - self.point, self.normal)) > 0

    def reflects(self, origin: np.ndarray, image: np.ndarray) -> bool:
        """Whether a camera at ``origin`` sees the mirror image at ``image`` (a reflected point):
        in front of the plane, and the line of sight meets the plane inside ``bounds``."""
        if not self.in_front(origin):
            return False
        if self.bounds is None:
            return True
        d = image - origin
        denom = float(np.dot(d, self.normal))
        if denom == 0:
            return False
        s = float(np.dot(self.point - origin, self.normal)) / denom
        hit = origin + s * d
        lo, hi = self.bounds
        return bool(0 < s < 1 and np.all(hit >= lo - 1e-9) and np.all(hit <= hi + 1e-9))


@dataclass(frozen=True, eq=False)
class Occluder:
    """An opaque parallelogram ``corner + a*edge_u + b*edge_v`` (0 <= a, b <= 1) in the world,
    present while ``t_start <= t < t_end`` (camera time)."""

    corner: np.ndarray
    edge_u: np.ndarray
    edge_v: np.ndarray
    t_start: float = -math.inf
    t_end: float = math.inf

    def __post_init__(self) -> None:
        for name in ("corner", "edge_u", "edge_v"):
            object.__setattr__(self, name, _vec3(getattr(self, name), f"occluder {name}"))
        if np.linalg.norm(np.cross(self.edge_u, self.edge_v)) == 0:
            raise ValueError("occluder: edges are parallel")

    @staticmethod
    def horizontal(
        x0: float,
        y0: float,
        x1: float,
        y1: float,
        z: float,
        t_start: float = -math.inf,
        t_end: float = math.inf,
    ) -> Occluder:
        """Axis-aligned horizontal rectangle [x0, x1] x [y0, y1] at height z (a shelf, a beam)."""
        return Occluder(
            np.array([x0, y0, z]),
            np.array([x1 - x0, 0.0, 0.0]),
            np.array([0.0, y1 - y0, 0.0]),
            t_start,
            t_end,
        )

    def active(self, t: float) -> bool:
        return self.t_start <= t < self.t_end

    def hit_distance(self, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(M,) ray parameter s > 0 where origin + s*dir hits the parallelogram; inf on a miss."""
        n = np.cross(self.edge_u, self.edge_v)
        denom = dirs @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            s = float(np.dot(self.corner - origin, n)) / denom
        p = origin + s[:, None] * dirs - self.corner
        # coordinates in the (edge_u, edge_v) basis via the 2x2 Gram system
        uu, uv, vv = self.edge_u @ self.edge_u, self.edge_u @ self.edge_v, self.edge_v @ self.edge_v
        pu, pv = p @ self.edge_u, p @ self.edge_v
        det = uu * vv - uv * uv
        a = (pu * vv - pv * uv) / det
        b = (pv * uu - pu * uv) / det
        hit = (denom != 0) & (s > 0) & (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)
        return np.where(hit, s, np.inf)


@dataclass(frozen=True)
class Hidden:
    """Beacon ``id`` is not seen directly while ``t_start <= t < t_end`` (reflections still are)."""

    id: int
    t_start: float
    t_end: float


@dataclass(frozen=True)
class RenderSettings:
    """Sensor, timing and randomness settings of the renderer (all optional).

    Photometry (eq. 2.3-2.5): a pixel fully covered by an LED that is on for the whole exposure
    reads ``gain * led_gain`` DN above ``black_level``; partial cover and partial on-time scale it
    linearly. Noise: shot variance ``shot_noise * signal`` (DN^2) plus read noise ``read_noise``
    DN rms, then rounding, clipping to [0, saturation] (default 2^bit_depth - 1).
    Timing: frame k starts its exposure at k / (fps + fps_error_hz) + jitter (uniform in
    +-jitter_s); frames in ``drop_frames`` or drawn with probability ``drop_prob`` are skipped.
    Beacon k's clock reads phase_k + t * (1 + e_k): phase_k uniform in [0, phase_max_s) (default one
    frame period; ``phases`` overrides per id), e_k normal with ``clock_ppm`` ppm rms.
    """

    gain: float = 200.0
    ring_gain: float = 1.0
    dot_gain: float = 1.0
    black_level: float = 0.0
    read_noise: float = 0.0
    shot_noise: float = 0.0
    bit_depth: int = 8
    saturation: float | None = None
    blur_sigma: float = 0.0
    supersample: int = 4
    fps: float | None = None
    exposure_s: float | None = None
    fps_error_hz: float = 0.0
    jitter_s: float = 0.0
    drop_prob: float = 0.0
    drop_frames: frozenset[int] = field(default_factory=frozenset)
    phase_max_s: float | None = None
    phases: dict[int, float] | None = None
    clock_ppm: float = 0.0
    passive_diameter: float = 0.10
    passive_gain: float = 1.0
    noise_pool: int = 4
    max_patch_px: int = 512
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.bit_depth <= 16:
            raise ValueError("bit_depth: expected 1..16")
        if self.supersample < 1:
            raise ValueError("supersample: expected >= 1")
        for name in (
            "gain",
            "read_noise",
            "shot_noise",
            "blur_sigma",
            "jitter_s",
            "clock_ppm",
            "black_level",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: expected >= 0")
        if not 0 <= self.drop_prob < 1:
            raise ValueError("drop_prob: expected 0 <= p < 1")

    @property
    def full_scale(self) -> float:
        top = float(2**self.bit_depth - 1)
        return top if self.saturation is None else min(top, float(self.saturation))
