"""Camera self-calibration from a drive under surveyed beacons (bundle adjustment).

Unknowns: the intrinsic adjustment of :mod:`.intrinsics` (principal point, focal scale, aspect),
the camera's tilt on the vehicle (mount_tilt), the camera height above the floor (one value: the
floor is taken as flat) and, per frame, the vehicle's x, y, heading and tilt. Each identified
beacon gives the two pixel components of reprojection error R_c^T (P - C) -> pixel, with
R_c = R_vehicle(heading, tilt) R_mount, over the pixel std; each frame's vehicle tilt has a
zero-mean prior (``vehicle_tilt_std``), which is what separates the mount's constant tilt from the
vehicle's rocking. A yaw of the mount is the same as a heading offset and is not estimated.

scipy ``least_squares`` (trf, robust loss, finite differences through ``jac_sparsity``: each
observation depends on the global parameters and its own frame's five) starts from per-frame
full-attitude poses of :func:`ringdot.position.locate` with the input camera; observations that
fail RBL's inlier test there, or end with a residual beyond ``outlier_sigma``, are left out. A
second solve predicts the imaged LED centre instead of the fixture centre (:mod:`.beacon_centre`,
offsets from the site's fixture geometry at the first solution). The covariance of the global
parameters is (J^T J)^-1 scaled by the a-posteriori variance factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import coo_matrix

from ringdot.camera.model import CameraModel
from ringdot.errors import RingdotError
from ringdot.position import locate
from ringdot.site import Site

from .beacon_centre import centre_offsets
from .intrinsics import adjusted, principal_point, supported
from .observations import DriveObservations
from .projection import project
from .rotations import rotations

GLOBALS = ("du", "dv", "ln_scale", "ln_aspect", "mount_tilt_x", "mount_tilt_y", "height")
PER_FRAME = 5  # x, y, heading, tilt_x, tilt_y


@dataclass(frozen=True)
class CalibrationOptions:
    pixel_std: float = 0.3  # px: the centroid noise (residual unit)
    vehicle_tilt_std: float = math.radians(0.2)
    loss: str = "soft_l1"
    loss_scale: float = 3.0  # in pixel stds
    outlier_sigma: float = 6.0
    fit: tuple[str, ...] = GLOBALS  # which global parameters are free
    min_frames: int = 5
    centre_compensation: bool = True  # model the imaged LED centre (site fixture geometry)


@dataclass
class CameraCalibration:
    camera: CameraModel  # refined, with the mount tilt
    initial: CameraModel
    values: dict[str, float]
    std: dict[str, float]
    frames: np.ndarray  # frame numbers used
    poses: np.ndarray  # (F, 5) x, y, heading, tilt_x, tilt_y of the vehicle
    height: float
    rms_before: float  # px, input camera at its own per-frame poses
    rms_after: float
    observations: int
    rejected: int
    uv: np.ndarray = field(repr=False)  # (K, 2) observed pixels used
    residual_before: np.ndarray = field(repr=False)  # (K, 2) px
    residual_after: np.ndarray = field(repr=False)

    def to_json(self) -> dict[str, Any]:
        u0, v0 = principal_point(self.initial)
        u1, v1 = principal_point(self.camera)
        return {
            "frames": int(len(self.frames)),
            "observations": self.observations,
            "rejected": self.rejected,
            "principal_point": {"before": [u0, v0], "after": [u1, v1],
                                "std": [self.std.get("du"), self.std.get("dv")]},
            "focal_scale": {"value": math.exp(self.values["ln_scale"]),
                            "std": self.std.get("ln_scale")},
            "aspect": {"value": math.exp(self.values["ln_aspect"]),
                       "std": self.std.get("ln_aspect")},
            "mount_tilt_deg": {
                "value": [math.degrees(v) for v in self.camera.mount_tilt],
                "std": [None if self.std.get(k) is None else math.degrees(self.std[k])
                        for k in ("mount_tilt_x", "mount_tilt_y")],
            },
            "height": {"value": self.height, "std": self.std.get("height")},
            "reprojection_rms_px": {"before": self.rms_before, "after": self.rms_after},
        }  # fmt: skip


def initial_poses(
    obs: DriveObservations, site: Site, camera: CameraModel
) -> tuple[np.ndarray, np.ndarray]:
    """Per frame row: (x, y, z, heading, tilt_x, tilt_y) of ``locate`` with ``camera`` (NaN where
    it failed) and the observation mask of its inliers."""
    vehicle = camera.on_vehicle()
    poses = np.full((len(obs.frames), 6), np.nan)
    inlier = np.zeros(len(obs), dtype=bool)
    for f in range(len(obs.frames)):
        rows = obs.rows_of(f)
        rays = vehicle.pixel_to_ray(obs.uv[rows])
        ok = np.all(np.isfinite(rays), axis=1)
        rows, rays = rows[ok], rays[ok]
        if len(rows) < 3:
            continue
        ids = obs.ids[rows].tolist()
        pose = locate(site.positions(ids), rays, ids=ids, refine="full-attitude")
        if not pose.valid or pose.z is None:
            continue
        tilt = pose.tilt or (0.0, 0.0)
        poses[f] = (pose.x, pose.y, pose.z, pose.heading, tilt[0], tilt[1])
        inlier[rows[np.asarray(pose.inliers, dtype=int)]] = True
    return poses, inlier


class _Problem:
    """The residual function of the module doc over the observations ``obs`` (all used)."""

    def __init__(
        self, obs: DriveObservations, site: Site, camera: CameraModel, opts: CalibrationOptions
    ):
        self.obs, self.camera, self.opts = obs, camera, opts
        self.points = site.positions(obs.ids.tolist())
        self.free = [k for k, name in enumerate(GLOBALS) if name in opts.fit]
        self.n_frames = len(obs.frames)
        self.geometries = [site.by_id[int(i)].geometry for i in obs.ids]
        self.offset = np.zeros((len(obs), 2))

    def split(self, x: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = base.copy()
        g[self.free] = x[: len(self.free)]
        return g, x[len(self.free) :].reshape(self.n_frames, PER_FRAME)

    def residuals(self, x: np.ndarray, base: np.ndarray) -> np.ndarray:
        g, per = self.split(x, base)
        cam = adjusted(self.camera, g[:4], (0.0, 0.0))
        rot, centre = self.attitudes(g, per)
        uv = project(cam, rot, centre, self.obs.frame, self.points) + self.offset
        r = (uv - self.obs.uv) / self.opts.pixel_std
        r = np.where(np.isfinite(r), r, 100.0)  # outside the field of view: a large miss
        prior = per[:, 3:5] / self.opts.vehicle_tilt_std
        return np.concatenate([r.ravel(), prior.ravel()])

    def attitudes(self, g: np.ndarray, per: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per frame R_world_from_camera (vehicle attitude x mount) and the camera centre."""
        mount = rotations(np.zeros(1), g[4:5], g[5:6])[0]
        rot = rotations(per[:, 2], per[:, 3], per[:, 4]) @ mount
        return rot, np.column_stack([per[:, 0], per[:, 1], np.full(self.n_frames, g[6])])

    def compensate(self, x: np.ndarray, base: np.ndarray) -> None:
        """Beacon-centre offsets (:mod:`.beacon_centre`) at the parameters ``x``."""
        g, per = self.split(x, base)
        rot, centre = self.attitudes(g, per)
        cam = adjusted(self.camera, g[:4], (0.0, 0.0))
        self.offset = centre_offsets(cam, rot, centre, self.obs.frame, self.points, self.geometries)

    def sparsity(self) -> coo_matrix:
        """Observation k's two rows depend on the free global parameters and its frame's five
        columns; each frame's two prior rows on its tilt columns."""
        k, f, nf = len(self.obs), self.n_frames, len(self.free)
        obs = np.arange(k)
        glob_r = np.repeat(obs, nf)
        glob_c = np.tile(np.arange(nf), k)
        own_r = np.repeat(obs, PER_FRAME)
        own_c = (nf + PER_FRAME * self.obs.frame[:, None] + np.arange(PER_FRAME)).ravel()
        r = np.concatenate([glob_r, own_r])
        c = np.concatenate([glob_c, own_c])
        frames = np.arange(f)
        prior_r = np.concatenate([2 * k + 2 * frames, 2 * k + 2 * frames + 1])
        prior_c = np.concatenate([nf + PER_FRAME * frames + 3, nf + PER_FRAME * frames + 4])
        rows = np.concatenate([2 * r, 2 * r + 1, prior_r])
        cols = np.concatenate([c, c, prior_c])
        shape = (2 * k + 2 * f, nf + PER_FRAME * f)
        return coo_matrix((np.ones(len(rows), dtype=int), (rows, cols)), shape=shape)


def _solve(problem: _Problem, base: np.ndarray, per: np.ndarray):
    x0 = np.concatenate([base[problem.free], per.ravel()])
    return least_squares(
        problem.residuals,
        x0,
        args=(base,),
        jac_sparsity=problem.sparsity(),
        method="trf",
        loss=problem.opts.loss,
        f_scale=problem.opts.loss_scale,
        x_scale="jac",
        max_nfev=200,
    )


def calibrate_camera(
    obs: DriveObservations,
    site: Site,
    camera: CameraModel,
    options: CalibrationOptions | None = None,
) -> CameraCalibration:
    """Refine ``camera`` from the drive ``obs`` under the surveyed beacons of ``site``."""
    opts = options or CalibrationOptions()
    supported(camera)
    unknown = set(opts.fit) - set(GLOBALS)
    if unknown:
        raise ValueError(f"unknown calibration parameters {sorted(unknown)}")
    if not np.isin(obs.ids, site.ids).all():  # beacons the site does not know
        obs = obs.select(np.isin(obs.ids, site.ids))
    poses, inlier = initial_poses(obs, site, camera)
    good_frames = np.all(np.isfinite(poses), axis=1)
    keep = inlier & good_frames[obs.frame]
    if good_frames.sum() < opts.min_frames:
        raise RingdotError(
            f"calibration needs {opts.min_frames} frames with a pose, got {int(good_frames.sum())}"
        )
    rejected = int(len(obs) - keep.sum())
    used = obs.select(keep)
    poses = poses[np.unique(obs.frame[keep])]
    # before: the input camera at its own per-frame poses
    base = np.zeros(len(GLOBALS))
    base[4:6] = camera.mount_tilt
    base[6] = float(np.median(poses[:, 2]))
    bare = adjusted(camera, np.zeros(4), (0.0, 0.0))
    per = poses[:, [0, 1, 3, 4, 5]].copy()
    problem = _Problem(used, site, bare, opts)
    # the located tilts are the vehicle's with the input mount: their mean is the prior's bias
    res_before = _reprojection(problem, base, poses, camera)
    fit = _solve(problem, base, per)
    r = fit.fun[: 2 * len(used)].reshape(-1, 2)
    bad = np.hypot(r[:, 0], r[:, 1]) > opts.outlier_sigma
    if bad.any() and (~bad).sum() >= 3 * opts.min_frames:
        rejected += int(bad.sum())
        sub = used.select(~bad)
        rows = np.unique(used.frame[~bad])
        g, per_fit = problem.split(fit.x, base)
        problem = _Problem(sub, site, bare, opts)
        res_before = res_before[~bad]
        used = sub
        base, per = g, per_fit[rows]
        fit = _solve(problem, base, per)
    if opts.centre_compensation:
        problem.compensate(fit.x, base)
        g, per_fit = problem.split(fit.x, base)
        base, fit = g, _solve(problem, g, per_fit)
    g, per_fit = problem.split(fit.x, base)
    std = _global_std(problem, fit)
    refined = adjusted(bare, g[:4], (float(g[4]), float(g[5])))
    refined = _with_timing(refined, camera)
    after = fit.fun[: 2 * len(used)].reshape(-1, 2) * opts.pixel_std
    return CameraCalibration(
        camera=refined,
        initial=camera,
        values={name: float(g[k]) for k, name in enumerate(GLOBALS)},
        std=std,
        frames=used.frames,
        poses=per_fit,
        height=float(g[6]),
        rms_before=_rms(res_before),
        rms_after=_rms(after),
        observations=len(used),
        rejected=rejected,
        uv=used.uv,
        residual_before=res_before,
        residual_after=after,
    )


def _with_timing(cam: CameraModel, like: CameraModel) -> CameraModel:
    return cam.with_timing(like.fps, like.exposure_s)


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(r * r, axis=1)))) if len(r) else math.nan


def _reprojection(
    problem: _Problem, base: np.ndarray, poses: np.ndarray, camera: CameraModel
) -> np.ndarray:
    """(K, 2) pixel residuals of ``camera`` (mount included) at poses (x, y, z, heading, tilts)."""
    obs = problem.obs
    rot = rotations(poses[:, 3], poses[:, 4], poses[:, 5])
    return project(camera.on_vehicle(), rot, poses[:, :3], obs.frame, problem.points) - obs.uv


def _global_std(problem: _Problem, fit) -> dict[str, float]:
    j = fit.jac
    jtj = (j.T @ j).toarray() if hasattr(j, "toarray") else j.T @ j
    m, n = len(fit.fun), len(fit.x)
    factor = 2.0 * fit.cost / max(m - n, 1)
    try:
        cov = np.linalg.inv(jtj) * factor
    except np.linalg.LinAlgError:
        return {}
    out = {}
    for k, col in enumerate(problem.free):
        v = cov[k, k]
        out[GLOBALS[col]] = float(math.sqrt(v)) if v >= 0 else math.nan
    return out
