"""Scene renderer: frames of ring/dot beacons seen through a fisheye camera model.

For every frame the camera pose comes from the trajectory; each beacon's dot disc and ring annulus
(site geometry, facing the beacon's normal) is rendered by *inverse* area sampling: only a small
bounding box around the beacon's projection is visited, every pixel of it is split into
``supersample^2`` sub-pixels, each sub-pixel's ray (camera model ``pixel_to_ray``) is intersected
with the beacon plane, and the covered fractions of ring and dot are averaged. So the geometry is
exactly the camera model's, at any off-axis angle, and a frame costs ~ the lit area, not the frame.

Brightness follows the camera sampling model (eq. 2.3-2.5): the integral of each LED's light over
the exposure window [t, t + S] of a frame stamped t (:func:`ringdot.sampling.exposure_window`, the
convention the sample model shares), i.e. its exact on-fraction from the source's
``on_time(t0, t1)`` (an edge trace of the firmware simulator or the Python encoders), times gain;
then shot + read noise, rounding, saturation and bit depth. Mirrors add dimmer mirrored copies of
beacons (outliers), occluders (world rectangles) and hidden intervals remove beacons or parts of
them.

In-process use (the demo, the vision tests)::

    r = Renderer(site, camera, trajectory, sources, read_noise=2.0, jitter_s=1e-4, seed=1)
    for index, t, image in r.frames(): ...          # uint8 (or uint16) H x W frames
    for image, truth in r.frames_with_truth(): ...  # truth.views: projected centres per beacon
    r.render_to("v.mkv", "truth.jsonl")             # lossless FFV1 (or a PNG folder) + JSONL
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.sampling import exposure_window
from ringdot.sim.scene import Hidden, Mirror, Occluder, RenderSettings
from ringdot.sim.trajectory import Pose, Trajectory
from ringdot.site import Site

_RIM_POINTS = 24


class LightSource(Protocol):
    """Anything with the ``EdgeTrace.on_time`` shape: on-fractions of (ring, dot) in [t0, t1)."""

    def on_time(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:  # (N, 2)
        ...


@dataclass(frozen=True)
class SteadySource:
    """A light that never changes: constant on-fractions of ring and dot (1 = fully on)."""

    ring: float = 1.0
    dot: float = 1.0

    def on_time(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        n = np.asarray(t0).shape[0] if np.ndim(t0) else 1
        return np.tile(np.array([[self.ring, self.dot]], dtype=float), (n, 1))


@dataclass(frozen=True)
class BeaconView:
    """Ground truth of one emitter in one frame: the projected centre of the beacon's disc."""

    id: int | str  # beacon id, or the passive light's name
    u: float
    v: float
    kind: str  # "beacon", "reflection" or "passive"
    in_image: bool  # the centre pixel lies on the sensor
    occluded: bool  # hidden, or the centre ray is blocked by an occluder

    def to_json(self) -> dict:
        return {
            "id": self.id,
            "u": round(self.u, 4),
            "v": round(self.v, 4),
            "kind": self.kind,
            "in_image": self.in_image,
            "occluded": self.occluded,
        }


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth of one frame: the ground-truth JSONL of docs/formats.md plus the projected
    centres."""

    frame: int
    t: float
    pose: Pose
    views: list[BeaconView] = field(default_factory=list)

    def to_json(self) -> dict:
        d = {
            "frame": self.frame,
            "t": self.t,
            "x": float(self.pose.position[0]),
            "y": float(self.pose.position[1]),
            "z": float(self.pose.position[2]),
            "heading": float(self.pose.heading),
        }
        if self.pose.tilt is not None:
            d["tilt"] = [float(self.pose.tilt[0]), float(self.pose.tilt[1])]
            d["gravity"] = [float(g) for g in self.pose.gravity_in_camera]  # camera frame, unit
        d["beacons"] = [v.to_json() for v in self.views]
        return d

    def centre_of(self, beacon_id: int, kind: str = "beacon") -> tuple[float, float] | None:
        for v in self.views:
            if v.id == beacon_id and v.kind == kind:
                return (v.u, v.v)
        return None


@dataclass
class _Emitter:
    key: int | str
    kind: str
    centre: np.ndarray
    normal: np.ndarray
    r_dot: float
    r_in: float
    r_out: float
    ring_level: float  # gain * fraction * scale for ring-covered area
    dot_level: float
    mirror: Mirror | None = None
    hidden: bool = False


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


class Renderer:
    """Render frames of ``site`` seen by ``camera`` moving along ``trajectory``.

    ``sources`` maps beacon id -> light source (an ``EdgeTrace`` or :class:`SteadySource`); beacons
    without a source are not drawn. Passive lights of the site are drawn steady. Keyword arguments
    override fields of :class:`RenderSettings`.
    """

    def __init__(
        self,
        site: Site,
        camera: CameraModel,
        trajectory: Trajectory,
        sources: Mapping[int, LightSource],
        settings: RenderSettings | None = None,
        *,
        mirrors: list[Mirror] | tuple[Mirror, ...] = (),
        occluders: list[Occluder] | tuple[Occluder, ...] = (),
        hidden: list[Hidden] | tuple[Hidden, ...] = (),
        duration: float | None = None,
        **overrides: object,
    ) -> None:
        self.settings = replace(settings or RenderSettings(), **overrides)  # type: ignore[arg-type]
        s = self.settings
        self.site = site
        self.camera = camera
        self.trajectory = trajectory
        self.sources = {int(k): v for k, v in sources.items()}
        unknown = set(self.sources) - set(site.by_id)
        if unknown:
            raise ValueError(f"sources for ids not in the site: {sorted(unknown)}")
        self.mirrors = list(mirrors)
        self.occluders = list(occluders)
        self.hidden = list(hidden)
        self.fps = float(s.fps if s.fps is not None else camera.fps)
        self.exposure_s = float(s.exposure_s if s.exposure_s is not None else camera.exposure_s)
        if self.fps <= 0 or self.exposure_s <= 0:
            raise ValueError("fps and exposure must be positive")
        self.duration = float(duration if duration is not None else trajectory.t[-1])
        rng = np.random.default_rng(s.seed)
        self._rng = np.random.default_rng(rng.integers(2**63))
        self._build_timing(np.random.default_rng(rng.integers(2**63)))
        self._build_clocks(np.random.default_rng(rng.integers(2**63)))
        self._pool = self._build_noise_pool(np.random.default_rng(rng.integers(2**63)))
        self._fractions: dict[int, np.ndarray] = {}
        self._canvas = np.zeros((camera.height, camera.width), dtype=np.float32)

    # ------------------------------------------------------------------ timing
    def _build_timing(self, rng: np.random.Generator) -> None:
        s = self.settings
        rate = self.fps + s.fps_error_hz
        if rate <= 0:
            raise ValueError("fps + fps_error_hz must be positive")
        n = int(math.floor(self.duration * rate + 1e-9))
        k = np.arange(max(n, 0))
        t = k / rate
        if s.jitter_s > 0:
            t = t + rng.uniform(-s.jitter_s, s.jitter_s, len(k))
        keep = np.ones(len(k), dtype=bool)
        if s.drop_prob > 0:
            keep &= rng.random(len(k)) >= s.drop_prob
        if s.drop_frames:
            keep &= ~np.isin(k, np.fromiter(s.drop_frames, dtype=int))
        self.frame_index = k[keep]
        self.frame_time = t[keep]

    def _build_clocks(self, rng: np.random.Generator) -> None:
        s = self.settings
        phase_max = s.phase_max_s if s.phase_max_s is not None else 1.0 / self.fps
        self.clock_phase: dict[int, float] = {}
        self.clock_rate: dict[int, float] = {}
        for (
            b
        ) in self.site.beacons:  # draw for every beacon so adding a source keeps the others' clocks
            phase = float(rng.uniform(0.0, phase_max)) if phase_max > 0 else 0.0
            rate = 1.0 + float(rng.normal(0.0, s.clock_ppm * 1e-6)) if s.clock_ppm > 0 else 1.0
            if s.phases is not None and b.id in s.phases:
                phase = float(s.phases[b.id])
            self.clock_phase[b.id] = phase
            self.clock_rate[b.id] = rate

    def fractions(self, beacon_id: int) -> np.ndarray:
        """(F, 2) on-fractions of ring and dot during every frame's exposure (cached)."""
        if beacon_id not in self._fractions:
            ph, rate = self.clock_phase[beacon_id], self.clock_rate[beacon_id]
            # the exposure window in camera time, then on the beacon's clock
            w0, w1 = exposure_window(self.frame_time, self.exposure_s)
            t0, t1 = ph + w0 * rate, ph + w1 * rate
            if len(t0):
                f = np.asarray(self.sources[beacon_id].on_time(t0, t1), dtype=float).reshape(
                    len(t0), 2
                )
            else:
                f = np.zeros((0, 2))
            self._fractions[beacon_id] = np.clip(f, 0.0, 1.0)
        return self._fractions[beacon_id]

    # ------------------------------------------------------------------ noise
    def _build_noise_pool(self, rng: np.random.Generator) -> list[np.ndarray]:
        """Background frames (black level + read noise, quantised), with margins for offsets."""
        s = self.settings
        h, w = self.camera.height, self.camera.width
        dtype = np.uint8 if s.bit_depth <= 8 else np.uint16
        if s.read_noise == 0:
            level = np.clip(np.round(s.black_level), 0, s.full_scale)
            return [np.full((h, w), level, dtype=dtype)]
        pool = []
        for _ in range(max(1, s.noise_pool)):
            frame = s.black_level + s.read_noise * rng.standard_normal(
                (h + 64, w + 64), dtype=np.float32
            )
            pool.append(np.clip(np.round(frame), 0, s.full_scale).astype(dtype))
        return pool

    def _background(self) -> np.ndarray:
        h, w = self.camera.height, self.camera.width
        if len(self._pool) == 1 and self._pool[0].shape == (h, w):
            return self._pool[0].copy()
        frame = self._pool[int(self._rng.integers(len(self._pool)))]
        dy, dx = (int(v) for v in self._rng.integers(0, 64, 2))
        return frame[dy : dy + h, dx : dx + w].copy()

    # ------------------------------------------------------------------ scene
    def pose_at(self, t: float) -> Pose:
        return self.trajectory.pose_at(t)

    def _emitters(self, frame_pos: int, t: float) -> list[_Emitter]:
        s = self.settings
        out: list[_Emitter] = []
        for b in self.site.beacons:
            if b.id not in self.sources:
                continue
            fr = self.fractions(b.id)[frame_pos]
            g = b.geometry
            base = _Emitter(
                key=b.id,
                kind="beacon",
                centre=np.asarray(b.position, dtype=float),
                normal=np.asarray(g.normal, dtype=float),
                r_dot=g.dot_diameter / 2,
                r_in=g.ring_inner / 2,
                r_out=g.ring_outer / 2,
                ring_level=s.gain * s.ring_gain * float(fr[0]),
                dot_level=s.gain * s.dot_gain * float(fr[1]),
            )
            if any(h.id == b.id and h.t_start <= t < h.t_end for h in self.hidden):
                out.append(replace(base, ring_level=0.0, dot_level=0.0, hidden=True))
            else:
                out.append(base)
            for m in self.mirrors:
                if m.ids is not None and b.id not in m.ids:
                    continue
                if not m.in_front(base.centre):
                    continue
                out.append(
                    replace(
                        base,
                        kind="reflection",
                        centre=m.reflect_point(base.centre),
                        normal=m.reflect_direction(base.normal),
                        ring_level=base.ring_level * m.reflectance,
                        dot_level=base.dot_level * m.reflectance,
                        mirror=m,
                    )
                )
        for p in self.site.passive:
            r = s.passive_diameter / 2
            level = s.gain * s.passive_gain
            out.append(
                _Emitter(
                    p.name,
                    "passive",
                    np.asarray(p.position, float),
                    np.array([0.0, 0.0, -1.0]),
                    r,
                    0.0,
                    r,
                    0.0,
                    level,
                )
            )
        return out

    # ------------------------------------------------------------------ rendering
    def render(self, frame_pos: int) -> tuple[np.ndarray, FrameTruth]:
        """Image and ground truth of the ``frame_pos``-th emitted frame (0 .. len(self) - 1)."""
        s = self.settings
        t = float(self.frame_time[frame_pos])
        pose = self.pose_at(t)
        rot = pose.rotation @ self.camera.mount_rotation  # world_from_camera (pose: vehicle)
        origin = np.asarray(pose.position, dtype=float)
        image = self._background()
        cam = self.camera
        ss = s.supersample
        occluders = [o for o in self.occluders if o.active(t)]
        emitters = [e for e in self._emitters(frame_pos, t) if self._faces_camera(e, origin)]

        # centres and rims of all emitters in one projection call
        rim_angles = np.linspace(0.0, 2 * np.pi, _RIM_POINTS, endpoint=False)
        pts = []
        for e in emitters:
            e1, e2 = _plane_basis(e.normal)
            rim = e.centre + e.r_out * (
                np.cos(rim_angles)[:, None] * e1 + np.sin(rim_angles)[:, None] * e2
            )
            pts.append(np.vstack([e.centre, rim]))
        views: list[BeaconView] = []
        patches: list[tuple[_Emitter, int, int, int, int]] = []
        if emitters:
            world = np.concatenate(pts)
            cam_rays = (world - origin) @ rot  # rows: R^T (p - c)
            uv_all = cam.ray_to_pixel(cam_rays).reshape(len(emitters), _RIM_POINTS + 1, 2)
            margin = 1.5 + 3.0 * s.blur_sigma
            for e, uv in zip(emitters, uv_all, strict=True):
                view = self._centre_view(e, uv[0], origin, occluders)
                if view is None:
                    continue
                views.append(view)
                cu, cv = view.u, view.v
                finite = uv[np.isfinite(uv).all(axis=1)]
                u0 = max(int(math.floor(finite[:, 0].min() - margin)), 0)
                u1 = min(int(math.ceil(finite[:, 0].max() + margin)), cam.width - 1)
                v0 = max(int(math.floor(finite[:, 1].min() - margin)), 0)
                v1 = min(int(math.ceil(finite[:, 1].max() + margin)), cam.height - 1)
                if u1 < u0 or v1 < v0 or (e.ring_level <= 0 and e.dot_level <= 0):
                    continue
                if (u1 - u0) > s.max_patch_px or (v1 - v0) > s.max_patch_px:
                    cu_i, cv_i = int(round(cu)), int(round(cv))
                    half = s.max_patch_px // 2
                    u0, u1 = max(u0, cu_i - half), min(u1, cu_i + half)
                    v0, v1 = max(v0, cv_i - half), min(v1, cv_i + half)
                patches.append((e, u0, u1, v0, v1))

        if patches:
            # sub-pixel sample grids of all patches, one pixel_to_ray call
            grids = []
            for _, u0, u1, v0, v1 in patches:
                us = u0 - 0.5 + (np.arange((u1 - u0 + 1) * ss) + 0.5) / ss
                vs = v0 - 0.5 + (np.arange((v1 - v0 + 1) * ss) + 0.5) / ss
                uu, vv = np.meshgrid(us, vs)
                grids.append(np.stack([uu.ravel(), vv.ravel()], axis=1))
            sizes = [len(g) for g in grids]
            boxes: list[tuple[int, int, int, int]] = []
            rays = cam.pixel_to_ray(np.concatenate(grids)) @ rot.T  # world directions
            start = 0
            for (e, u0, u1, v0, v1), n in zip(patches, sizes, strict=True):
                d = rays[start : start + n]
                start += n
                signal = self._patch_signal(e, origin, d, occluders)
                h, w = v1 - v0 + 1, u1 - u0 + 1
                patch = signal.reshape(h, ss, w, ss).mean(axis=(1, 3))
                if s.blur_sigma > 0:
                    patch = cv2.GaussianBlur(
                        patch, (0, 0), s.blur_sigma, borderType=cv2.BORDER_CONSTANT
                    )
                self._canvas[v0 : v1 + 1, u0 : u1 + 1] += patch
                boxes.append((u0, u1, v0, v1))
            self._finish_boxes(image, boxes)
        truth = FrameTruth(int(self.frame_index[frame_pos]), t, pose, views)
        return image, truth

    def _faces_camera(self, e: _Emitter, origin: np.ndarray) -> bool:
        if e.mirror is not None and not e.mirror.reflects(origin, e.centre):
            return False
        return float(np.dot(origin - e.centre, e.normal)) > 0

    def _blocked(
        self, e: _Emitter, origin: np.ndarray, dirs: np.ndarray, occluders: list[Occluder]
    ) -> np.ndarray:
        """(M,) rays (world, from the camera, as long as the path to the emitter): blocked?"""
        blocked = np.zeros(len(dirs), dtype=bool)
        if not occluders:
            return blocked
        limit = np.ones(len(dirs))
        if (
            e.mirror is not None
        ):  # the real light path bends at the mirror; test only the camera side
            m = e.mirror
            denom = dirs @ m.normal
            with np.errstate(divide="ignore", invalid="ignore"):
                limit = np.where(denom != 0, float(np.dot(m.point - origin, m.normal)) / denom, 1.0)
        for o in occluders:
            blocked |= o.hit_distance(origin, dirs) < limit
        return blocked

    def _patch_signal(
        self, e: _Emitter, origin: np.ndarray, dirs: np.ndarray, occluders: list[Occluder]
    ) -> np.ndarray:
        """Light (DN) of each sub-pixel ray: hits the dot disc or the ring annulus of ``e``."""
        denom = dirs @ e.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(denom < 0, float(np.dot(e.centre - origin, e.normal)) / denom, np.nan)
        hit = origin + s[:, None] * dirs
        rho = np.linalg.norm(hit - e.centre, axis=1)
        ok = np.isfinite(s) & (s > 0)
        in_dot = ok & (rho <= e.r_dot)
        in_ring = ok & (rho >= e.r_in) & (rho <= e.r_out)
        signal = np.where(in_ring, e.ring_level, 0.0) + np.where(in_dot, e.dot_level, 0.0)
        if occluders and np.any(signal > 0):
            lit = signal > 0
            blocked = self._blocked(e, origin, s[lit, None] * dirs[lit], occluders)
            signal[np.flatnonzero(lit)[blocked]] = 0.0
        return signal

    def _finish_boxes(self, image: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> None:
        """Turn the accumulated signal inside ``boxes`` into pixel values: black level, shot and
        read noise, rounding, saturation. Overlapping boxes are merged first (each pixel once)."""
        s = self.settings
        for u0, u1, v0, v1 in _merge_boxes(boxes):
            sig = self._canvas[v0 : v1 + 1, u0 : u1 + 1]
            value = s.black_level + sig.astype(np.float64)
            if s.shot_noise > 0:
                value += np.sqrt(s.shot_noise * np.maximum(sig, 0.0)) * self._rng.standard_normal(
                    sig.shape
                )
            if s.read_noise > 0:
                value += s.read_noise * self._rng.standard_normal(sig.shape)
            image[v0 : v1 + 1, u0 : u1 + 1] = np.clip(np.round(value), 0, s.full_scale).astype(
                image.dtype
            )
            sig[...] = 0.0

    # ------------------------------------------------------------------ iteration
    def __len__(self) -> int:
        return len(self.frame_time)

    def frames(self) -> Iterator[tuple[int, float, np.ndarray]]:
        """(sensor frame index, timestamp s, image HxW) for every emitted frame."""
        for i in range(len(self)):
            image, truth = self.render(i)
            yield truth.frame, truth.t, image

    def frames_with_truth(self) -> Iterator[tuple[np.ndarray, FrameTruth]]:
        """(image, ground truth) for every emitted frame."""
        for i in range(len(self)):
            yield self.render(i)

    def render_to(
        self,
        out: str | os.PathLike,
        truth: str | os.PathLike | None = None,
        progress: bool = True,
        codec: str = "raw",
    ) -> Path:
        """Write all frames to ``out`` (.mkv video, raw grey or FFV1, or a PNG folder) with their
        frame-time file, and optional truth JSONL."""
        from ringdot.sim.frame_writer import render_to

        return render_to(self, out, truth, progress, codec)

    def truth(self, frame_pos: int) -> FrameTruth:
        """Ground truth only (no image) of the ``frame_pos``-th emitted frame."""
        t = float(self.frame_time[frame_pos])
        pose = self.pose_at(t)
        origin = np.asarray(pose.position, dtype=float)
        occluders = [o for o in self.occluders if o.active(t)]
        emitters = [e for e in self._emitters(frame_pos, t) if self._faces_camera(e, origin)]
        views = []
        if emitters:
            centres = np.array([e.centre for e in emitters])
            uv = self.camera.on_vehicle().ray_to_pixel((centres - origin) @ pose.rotation)
            for e, c in zip(emitters, uv, strict=True):
                view = self._centre_view(e, c, origin, occluders)
                if view is not None:
                    views.append(view)
        return FrameTruth(int(self.frame_index[frame_pos]), t, pose, views)

    def _centre_view(
        self, e: _Emitter, uv: np.ndarray, origin: np.ndarray, occluders: list[Occluder]
    ) -> BeaconView | None:
        """Ground truth of an emitter from its projected centre (None outside the field of view)."""
        if not np.isfinite(uv).all():
            return None
        in_image = bool(self.camera.contains(uv[None, :])[0])
        occluded = e.hidden or bool(
            self._blocked(e, origin, (e.centre - origin)[None, :], occluders)[0]
        )
        return BeaconView(e.key, float(uv[0]), float(uv[1]), e.kind, in_image, occluded)


def _merge_boxes(boxes: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Merge inclusive pixel boxes (u0, u1, v0, v1) until none overlap."""
    out = list(boxes)
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]:
                    out[i] = (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out


def project_point(camera: CameraModel, pose: Pose, point: np.ndarray) -> np.ndarray:
    """Pixel (u, v) of a world point seen from ``pose`` (NaN outside the field of view)."""
    rays = (np.asarray(point, dtype=float).reshape(1, 3) - pose.position) @ pose.rotation
    return camera.on_vehicle().ray_to_pixel(rays)[0]
