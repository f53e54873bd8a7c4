"""Survey refinement (auto-registration, dissertation §8.2): positions of new or badly surveyed
beacons from a drive, with the trusted beacons held fixed.

1. Which beacons to estimate: IDs seen but not in the site (new), the ``refine`` list, and — with
   ``auto`` — beacons whose reprojection error at the poses from the other beacons is large
   (:func:`suspects`). At least ``min_fixed`` (3) of the site's beacons must stay fixed.
2. Per frame, the vehicle pose from the fixed beacons alone (:func:`ringdot.position.locate`).
3. A start for each estimated beacon: the point nearest (least squares) to its world rays.
4. Bundle adjustment (scipy ``least_squares``, soft_l1, ``jac_sparsity``) of every frame's
   (x, y, z, heading, tilt_x, tilt_y) and the estimated beacons' (X, Y, Z), on the pixel
   reprojection errors of all observations; the camera file (mount included) is fixed.
   Observations beyond ``outlier_sigma`` after the first solve are dropped; with the fixture
   geometry of the site, the second solve predicts the imaged LED centre (:mod:`.beacon_centre`).
5. Each beacon's covariance: the (X, Y, Z) block of (J^T J)^-1 (the frames eliminated by their
   Schur complement), scaled by the a-posteriori variance factor.

With ``survey_std`` (a network adjustment) every seen site beacon is estimated and none is held
fixed: each keeps its surveyed position as a prior of that std per axis, which also fixes the
datum (where the map is, its heading and scale) to the survey's mean. A survey whose every beacon
is off by a few centimetres (tape and laser) so becomes one consistent with the drive: with the
beacons' errors independent the datum error is about survey_std / sqrt(beacons).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import coo_matrix

from ringdot.camera.model import CameraModel
from ringdot.errors import ConfigError, RingdotError
from ringdot.position import locate
from ringdot.site import Beacon, Site

from .beacon_centre import centre_offsets
from .observations import DriveObservations
from .projection import project
from .rotations import rotations

PER_FRAME = 6  # x, y, z, heading, tilt_x, tilt_y


@dataclass(frozen=True)
class SurveyOptions:
    refine: tuple[int, ...] = ()  # beacons to estimate besides the new ones
    auto: bool = True  # also the beacons RBL keeps rejecting
    suspect_px: float = 1.5  # median reprojection error that marks a beacon as misplaced
    judge_frames: int = 120  # frames (evenly spread) the suspect search uses at most
    min_frames: int = 10  # frames a beacon needs to be judged or estimated
    min_fixed: int = 3
    pixel_std: float = 0.3
    loss_scale: float = 3.0
    outlier_sigma: float = 6.0
    centre_compensation: bool = True
    survey_std: float | None = None  # metres per axis: estimate every beacon with this prior


@dataclass
class RefinedBeacon:
    id: int
    position: np.ndarray  # (3,)
    covariance: np.ndarray  # (3, 3)
    site_position: np.ndarray | None  # None for a new beacon
    frames: int
    reason: str  # "new", "listed" or "suspect: ..."

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def shift(self) -> float:
        """Metres from the site position (NaN for a new beacon)."""
        if self.site_position is None:
            return math.nan
        return float(np.linalg.norm(self.position - self.site_position))

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "position": [float(v) for v in self.position],
            "std_m": [float(v) for v in self.std],
            "site_position": None
            if self.site_position is None
            else [float(v) for v in self.site_position],
            "shift_m": None if self.site_position is None else self.shift,
            "frames": self.frames,
            "reason": self.reason,
        }


@dataclass
class SurveyResult:
    site: Site  # the refined site
    beacons: list[RefinedBeacon]
    fixed: list[int]
    skipped: dict[int, str]  # beacons that could not be estimated, with the reason
    frames: int
    observations: int
    rejected: int
    rms_before: float  # px: fixed beacons only, per-frame poses from them
    rms_after: float
    path: np.ndarray = field(repr=False)  # (F, 2) vehicle positions

    def to_json(self) -> dict[str, Any]:
        return {
            "frames": self.frames,
            "observations": self.observations,
            "rejected": self.rejected,
            "fixed": self.fixed,
            "refined": [b.to_json() for b in self.beacons],
            "skipped": {str(k): v for k, v in self.skipped.items()},
            "reprojection_rms_px": {"fixed_only": self.rms_before, "after": self.rms_after},
        }


def _pose_rows(obs: DriveObservations, f: int, wanted: set[int]) -> np.ndarray:
    rows = obs.rows_of(f)
    return rows[np.isin(obs.ids[rows], list(wanted))]


def frame_poses(
    obs: DriveObservations, site: Site, vehicle: CameraModel, trusted: set[int]
) -> np.ndarray:
    """(F, 6) per-frame (x, y, z, heading, tilt_x, tilt_y) from the ``trusted`` beacons alone
    (full attitude, :func:`ringdot.position.locate`); NaN rows where no pose could be had."""
    poses = np.full((len(obs.frames), PER_FRAME), np.nan)
    for f in range(len(obs.frames)):
        rows = _pose_rows(obs, f, trusted)
        if len(rows) < 3:
            continue
        ids = obs.ids[rows].tolist()
        pose = locate(site.positions(ids), vehicle.pixel_to_ray(obs.uv[rows]), ids=ids,
                      refine="full-attitude")  # fmt: skip
        if pose.valid and pose.z is not None:
            tilt = pose.tilt or (0.0, 0.0)
            poses[f] = (pose.x, pose.y, pose.z, pose.heading, tilt[0], tilt[1])
    return poses


def _median_errors(
    obs: DriveObservations, site: Site, vehicle: CameraModel, trusted: set[int], judged: list[int]
) -> dict[int, float]:
    """Median reprojection error (px) of each ``judged`` beacon at the poses from ``trusted``."""
    poses = frame_poses(obs, site, vehicle, trusted)
    good = np.all(np.isfinite(poses), axis=1)
    rows = np.flatnonzero(good[obs.frame] & np.isin(obs.ids, judged))
    if rows.size == 0:
        return {}
    rot = rotations(poses[:, 3], poses[:, 4], poses[:, 5])
    pts = site.positions(obs.ids[rows].tolist())
    uv = project(vehicle, rot, poses[:, :3], obs.frame[rows], pts)
    err = np.hypot(*(uv - obs.uv[rows]).T)
    out = {}
    for i in judged:
        e = err[obs.ids[rows] == i]
        e = e[np.isfinite(e)]
        if e.size:
            out[i] = float(np.median(e))
    return out


def suspects(
    obs: DriveObservations, site: Site, camera: CameraModel, opts: SurveyOptions
) -> dict[int, str]:
    """Site beacons whose position disagrees with the others (RBL's azimuth tolerance alone lets
    a beacon 30 cm off pass beyond ~15 m; its pixel residual does not).

    Each round: the median reprojection error of every trusted beacon at the poses from all
    trusted ones; those above half of ``suspect_px`` are judged again at poses from the others
    without them (a misplaced beacon also pulls the poses, so the others' errors grow too); the
    worst of those above ``suspect_px`` is set aside, until none is."""
    vehicle = camera.on_vehicle()
    if len(obs.frames) > opts.judge_frames:  # evenly spread frames are enough to judge
        every = np.unique(np.linspace(0, len(obs.frames) - 1, opts.judge_frames).astype(int))
        obs = obs.select(np.isin(obs.frame, every))
    counts = {i: int(np.count_nonzero(obs.ids == i)) for i in site.ids}
    trusted = {i for i, n in counts.items() if n >= opts.min_frames}
    out: dict[int, str] = {}
    while len(trusted) > opts.min_fixed:
        together = _median_errors(obs, site, vehicle, trusted, sorted(trusted))
        worst, worst_err = None, opts.suspect_px
        for i in sorted(trusted):
            if together.get(i, 0.0) <= 0.5 * opts.suspect_px:
                continue
            seeing = obs.select(np.isin(obs.frame, np.unique(obs.frame[obs.ids == i])))
            alone = _median_errors(seeing, site, vehicle, trusted - {i}, [i]).get(i, 0.0)
            if alone > worst_err:
                worst, worst_err = i, alone
        if worst is None:
            break
        trusted.discard(worst)
        out[worst] = f"suspect: median reprojection error {worst_err:.1f} px"
    return out


def _triangulate(origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Least-squares point nearest to the lines, and the smallest eigenvalue of the normal
    matrix per line (near 0: the lines are parallel, no depth)."""
    a = np.zeros((3, 3))
    b = np.zeros(3)
    for o, d in zip(origins, dirs, strict=True):
        m = np.eye(3) - np.outer(d, d)
        a += m
        b += m @ o
    lam = float(np.linalg.eigvalsh(a)[0]) / max(len(dirs), 1)
    if lam < 1e-6:
        return None, lam
    return np.linalg.solve(a, b), lam


class _Problem:
    def __init__(
        self, obs, points, estimated_rows, n_beacons, camera, geometries, opts, prior=None
    ):
        self.obs = obs
        self.prior = prior  # (beacon indices (P,), surveyed positions (P, 3)), or None
        self.points = points  # (K, 3) site positions (used for fixed beacons)
        self.beacon = estimated_rows  # (K,) index of the estimated beacon, -1 for fixed ones
        self.n_beacons = n_beacons
        self.camera = camera
        self.geometries = geometries
        self.opts = opts
        self.n_frames = len(obs.frames)
        self.offset = np.zeros((len(obs), 2))

    def split(self, x):
        nf = PER_FRAME * self.n_frames
        return x[:nf].reshape(self.n_frames, PER_FRAME), x[nf:].reshape(self.n_beacons, 3)

    def geometry(self, x):
        per, xyz = self.split(x)
        rot = rotations(per[:, 3], per[:, 4], per[:, 5])
        pts = self.points.copy()
        est = self.beacon >= 0
        pts[est] = xyz[self.beacon[est]]
        return rot, per[:, :3], pts

    def residuals(self, x):
        rot, centre, pts = self.geometry(x)
        uv = project(self.camera, rot, centre, self.obs.frame, pts) + self.offset
        r = (uv - self.obs.uv) / self.opts.pixel_std
        r = np.where(np.isfinite(r), r, 100.0).ravel()
        if self.prior is None:
            return r
        _, xyz = self.split(x)
        index, surveyed = self.prior
        return np.concatenate([r, ((xyz[index] - surveyed) / self.opts.survey_std).ravel()])

    def pixel_residuals(self, fun: np.ndarray) -> np.ndarray:
        """The (K, 2) observation part of a residual vector (without the survey prior)."""
        return fun[: 2 * len(self.obs)].reshape(-1, 2)

    def compensate(self, x):
        rot, centre, pts = self.geometry(x)
        self.offset = centre_offsets(self.camera, rot, centre, self.obs.frame, pts, self.geometries)

    def sparsity(self) -> coo_matrix:
        """Observation k's two rows depend on its frame's six columns and, for an estimated
        beacon, that beacon's three."""
        k = len(self.obs)
        nf = PER_FRAME * self.n_frames
        obs = np.arange(k)
        rows = [np.repeat(obs, PER_FRAME)]
        cols = [(PER_FRAME * self.obs.frame[:, None] + np.arange(PER_FRAME)).ravel()]
        est = np.flatnonzero(self.beacon >= 0)
        rows.append(np.repeat(est, 3))
        cols.append((nf + 3 * self.beacon[est][:, None] + np.arange(3)).ravel())
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        r2 = np.concatenate([2 * r, 2 * r + 1])
        c2 = np.concatenate([c, c])
        n_rows = 2 * k
        if self.prior is not None:  # prior row 3p + a: coordinate a of surveyed beacon p
            cols_p = (nf + 3 * self.prior[0][:, None] + np.arange(3)).ravel()
            r2 = np.concatenate([r2, 2 * k + np.arange(len(cols_p))])
            c2 = np.concatenate([c2, cols_p])
            n_rows += len(cols_p)
        shape = (n_rows, nf + 3 * self.n_beacons)
        return coo_matrix((np.ones(len(r2), dtype=int), (r2, c2)), shape=shape)

    def solve(self, x0):
        return least_squares(
            self.residuals,
            x0,
            jac_sparsity=self.sparsity(),
            method="trf",
            loss="soft_l1",
            f_scale=self.opts.loss_scale,
            x_scale="jac",
            max_nfev=100,
        )


def _beacon_covariances(problem: _Problem, fit) -> np.ndarray:
    """(B, 3, 3): the beacon block of (J^T J)^-1, frames eliminated frame by frame (Schur)."""
    j = fit.jac.tocsc()
    h = (j.T @ j).toarray()
    nf = PER_FRAME * problem.n_frames
    hbb = h[nf:, nf:].copy()
    for f in range(problem.n_frames):
        sl = slice(PER_FRAME * f, PER_FRAME * (f + 1))
        hfb = h[sl, nf:]
        if not np.any(hfb):
            continue
        hbb -= hfb.T @ np.linalg.solve(h[sl, sl], hfb)
    m, n = len(fit.fun), len(fit.x)
    factor = 2.0 * fit.cost / max(m - n, 1)
    cov = np.linalg.inv(hbb) * factor
    b = problem.n_beacons
    return np.array([cov[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] for i in range(b)])


def refine_survey(
    obs: DriveObservations,
    site: Site,
    camera: CameraModel,
    options: SurveyOptions | None = None,
) -> SurveyResult:
    """Estimate the positions of new, listed and (``auto``) suspect beacons (see the module doc)."""
    opts = options or SurveyOptions()
    known = set(site.ids)
    seen_counts = {
        int(i): int(n) for i, n in zip(*np.unique(obs.ids, return_counts=True), strict=True)
    }
    unknown_listed = sorted(set(opts.refine) - known - set(seen_counts))
    if unknown_listed:
        raise ConfigError(
            f"beacon {unknown_listed[0]} is neither in the site nor seen in the drive"
        )
    network = opts.survey_std is not None
    if network and not (math.isfinite(opts.survey_std) and opts.survey_std > 0):
        raise ConfigError(f"survey std must be a positive number of metres, got {opts.survey_std}")
    reasons: dict[int, str] = {i: "new" for i in seen_counts if i not in known}
    reasons.update({int(i): "listed" for i in opts.refine if i not in reasons})
    if network:
        for i in site.ids:
            if i in seen_counts:
                reasons.setdefault(i, f"network: survey prior {100 * opts.survey_std:.1f} cm")
    elif opts.auto:
        for i, why in suspects(obs, site, camera, opts).items():
            reasons.setdefault(i, why)
    fixed = [i for i in site.ids if i not in reasons and i in seen_counts]
    if network:
        if len([i for i in seen_counts if i in known]) < opts.min_fixed:
            raise RingdotError(
                f"a network adjustment needs {opts.min_fixed} surveyed beacons in the drive"
            )
    elif len(fixed) < opts.min_fixed:
        raise RingdotError(
            f"survey refinement keeps at least {opts.min_fixed} beacons fixed; only"
            f" {len(fixed)} seen beacon(s) are left ({', '.join(map(str, fixed)) or 'none'})"
        )
    vehicle = camera.on_vehicle()
    # 2. per-frame poses from the fixed beacons (network: from every surveyed one)
    fixed_set = set(fixed)
    poses = frame_poses(obs, site, vehicle, known if network else fixed_set)
    good = np.all(np.isfinite(poses), axis=1)
    if not good.any():
        raise RingdotError("no frame could be located from the fixed beacons")
    # 3. starts for the estimated beacons
    rot = rotations(poses[:, 3], poses[:, 4], poses[:, 5])
    starts: dict[int, np.ndarray] = {}
    skipped: dict[int, str] = {}
    for i in sorted(reasons):
        rows = np.flatnonzero((obs.ids == i) & good[obs.frame])
        if len(rows) < opts.min_frames:
            skipped[i] = f"seen in {len(rows)} located frames, {opts.min_frames} needed"
            continue
        if network and i in known:  # the survey is the start
            starts[i] = np.asarray(site.by_id[i].position, dtype=float)
            continue
        rays = vehicle.pixel_to_ray(obs.uv[rows])
        ok = np.all(np.isfinite(rays), axis=1)
        dirs = np.einsum("kij,kj->ki", rot[obs.frame[rows[ok]]], rays[ok])
        point, spread = _triangulate(poses[obs.frame[rows[ok]], :3], dirs)
        if point is None:
            skipped[i] = "no parallax: its rays are parallel (drive past it, not towards it)"
            continue
        starts[i] = point
    order = sorted(starts)
    index = {i: k for k, i in enumerate(order)}
    use = good[obs.frame] & np.isin(obs.ids, fixed + order)
    used = obs.select(use)
    poses = poses[np.unique(obs.frame[use])]
    default_geometry = site.geometry
    points = np.array(
        [site.by_id[i].position if i in site.by_id else np.zeros(3) for i in used.ids.tolist()]
    ).reshape(-1, 3)
    beacon_rows = np.array(
        [index.get(i, -1) if i not in fixed_set else -1 for i in used.ids.tolist()]
    )
    geometries = [
        site.by_id[i].geometry if i in site.by_id else default_geometry for i in used.ids.tolist()
    ]
    prior = None
    if network:  # beacons the site does not list (new ones) have no survey to hold them
        surveyed = [k for k, i in enumerate(order) if i in known]
        positions = np.array([starts[order[k]] for k in surveyed]).reshape(-1, 3)
        prior = (np.array(surveyed, dtype=int), positions)
    problem = _Problem(used, points, beacon_rows, len(order), vehicle, geometries, opts, prior)
    # before: the fixed beacons (network: all of them, at their surveyed positions)
    judged_rows = np.ones(len(used), bool) if network else beacon_rows < 0
    x0 = np.concatenate([poses.ravel(), np.array([starts[i] for i in order]).reshape(-1)])
    before = problem.pixel_residuals(problem.residuals(x0))[judged_rows] * opts.pixel_std
    fit = problem.solve(x0)
    rejected = int(len(obs) - len(used))
    r = problem.pixel_residuals(fit.fun)
    bad = np.hypot(r[:, 0], r[:, 1]) > opts.outlier_sigma
    if bad.any():
        per, xyz = problem.split(fit.x)
        rows_kept = np.unique(used.frame[~bad])
        used = used.select(~bad)
        kept_geometries = [g for g, b in zip(geometries, bad, strict=True) if not b]
        problem = _Problem(
            used, points[~bad], beacon_rows[~bad], len(order), vehicle, kept_geometries, opts,
            prior,
        )  # fmt: skip
        x0 = np.concatenate([per[rows_kept].ravel(), xyz.ravel()])
        rejected += int(bad.sum())
        fit = problem.solve(x0)
    if opts.centre_compensation:
        problem.compensate(fit.x)
        fit = problem.solve(fit.x)
    per, xyz = problem.split(fit.x)
    cov = _beacon_covariances(problem, fit) if order else np.zeros((0, 3, 3))
    after = problem.pixel_residuals(fit.fun) * opts.pixel_std
    refined = []
    for i in order:
        k = index[i]
        old = site.by_id[i].position if i in site.by_id else None
        frames = int(np.unique(used.frame[used.ids == i]).size)
        refined.append(
            RefinedBeacon(
                i, xyz[k].copy(), cov[k], None if old is None else np.array(old), frames, reasons[i]
            )  # fmt: skip
        )
    return SurveyResult(
        site=_updated_site(site, refined),
        beacons=refined,
        fixed=fixed,
        skipped=skipped,
        frames=int(len(used.frames)),
        observations=len(used),
        rejected=rejected,
        rms_before=_rms(before),
        rms_after=_rms(after),
        path=per[:, :2].copy(),
    )


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(r * r, axis=1)))) if len(r) else math.nan


def _updated_site(site: Site, refined: Sequence[RefinedBeacon]) -> Site:
    """``site`` with the refined positions; new beacons appended with the site defaults."""
    moved = {b.id: b.position for b in refined}
    beacons = [
        replace(b, position=np.array(moved[b.id])) if b.id in moved else b for b in site.beacons
    ]
    beacons += [
        Beacon(b.id, np.array(b.position), geometry=site.geometry)
        for b in refined
        if b.site_position is None
    ]
    return replace(site, beacons=beacons)
