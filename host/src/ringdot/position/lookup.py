"""Lookup positioning (Simon, Zachar, Vakulya 2017, §III-C/D): 1, 2 or >= 3 beacons.

Beacons are first placed in the camera-centred horizontal frame CC (Lookup eq. 1-2): a beacon at
height z_b seen at azimuth alpha and elevation e from a camera at height z_c is at
P_C = D (cos alpha, sin alpha), D = (z_b - z_c) / tan(e). The camera height must be known
(``camera_z``); with two beacons at one height the scale error it causes is absorbed by T1.

* 1 beacon + compass heading (eq. 10-12): the camera is D away from the beacon, opposite to the
  world direction alpha + heading.
* 2 beacons (eq. 13-17): similarity transform (scale r12, rotation, translation) mapping the two CC
  points onto the beacons; the camera is the image of the CC origin, the heading the rotation.
* >= 3 beacons (eq. 18-28): consensus grid. A beacon pair (i, j) supports a grid point when the
  angle under which it would be seen from there is within Delta_i + Delta_j of the measured
  alpha_ij (the union of arcs Omega_ij, eq. 21-25); pairs failing the scale consistency check
  |1 - r_ij| < q_lim (eq. 6-9, needs elevations) do not vote. The centroid of the grid points with
  the most votes (eq. 27-28) is the estimate (then, unless ``refine=False``, polished by least
  squares over the consistent beacons, an addition to the paper). The grid is searched
  coarse-to-fine: a coarse pass
  with tolerances widened by the cell size finds the candidate area, a fine pass at ``grid_step``
  scores exactly.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Any

import numpy as np

from .angles import TWO_PI, circular_mean, wrap
from .mex import default_bounds
from .observations import height_from_elevations, prepare
from .pose import Pose
from .rbl import refine_lm
from .rbl.refine import geometry_problem

METHOD = "lookup"
DEFAULT_ANGLE_TOL = math.radians(0.5)  # per-beacon angle error bound (replaces eq. 21)


def camera_plane_points(
    xyz: np.ndarray, az: np.ndarray, el: np.ndarray, camera_z: float
) -> np.ndarray:
    """Beacon positions in the camera-centred horizontal frame CC (Lookup eq. 1-2), NaN if not."""
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (xyz[:, 2] - camera_z) / np.tan(el)
    d = np.where((el > 1e-9) & (el < math.pi / 2 - 1e-9) & (d > 0), d, np.nan)
    return np.column_stack([d * np.cos(az), d * np.sin(az)])


def pair_consistency(xy: np.ndarray, pc: np.ndarray, q_lim: float) -> np.ndarray:
    """q_ij of eq. 9 for all pairs (N, N): 1 when the CC distance matches the world distance."""
    dw = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    dc = np.hypot(pc[:, None, 0] - pc[None, :, 0], pc[:, None, 1] - pc[None, :, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = dw / dc  # eq. 8
    q = np.abs(1.0 - r) < q_lim
    return np.where(np.isfinite(r), q, True)  # no elevation: cannot check, keep the pair


def _one_beacon(obs, compass_heading: float, camera_z: float) -> Pose:
    pc = camera_plane_points(obs.xyz, obs.azimuth, obs.elevation, camera_z)[0]
    dist = float(np.hypot(*pc))  # eq. 10
    if not math.isfinite(dist):
        return Pose.invalid(
            "1-beacon Lookup needs the beacon's elevation above the camera", METHOD, obs.n_total
        )
    world_dir = obs.azimuth[0] + compass_heading  # direction camera -> beacon in the world
    x = obs.xyz[0, 0] - dist * math.cos(world_dir)  # eq. 12 (gamma = pi + direction)
    y = obs.xyz[0, 1] - dist * math.sin(world_dir)
    return Pose(
        x=float(x),
        y=float(y),
        z=float(camera_z),
        heading=float(wrap(compass_heading)),
        inliers=obs.to_caller([0]),
        outliers=obs.outliers_of([0]),
        residual_rms=0.0,
        method=METHOD,
    )


def _two_beacons(obs, camera_z: float) -> Pose:
    pc = camera_plane_points(obs.xyz, obs.azimuth, obs.elevation, camera_z)
    if not np.all(np.isfinite(pc)):
        return Pose.invalid(
            "2-beacon Lookup needs both beacons' elevations above the camera", METHOD, obs.n_total
        )
    pr = obs.xyz[:, :2]
    dc, dr = pc[1] - pc[0], pr[1] - pr[0]
    lc, lr = float(np.hypot(*dc)), float(np.hypot(*dr))
    if lc < 1e-12 or lr < 1e-12:
        return Pose.invalid(
            "the two beacons coincide in the image or in the site", METHOD, obs.n_total
        )
    r12 = lr / lc  # eq. 8, T1 (eq. 13)
    dphi = math.atan2(dr[1], dr[0]) - math.atan2(dc[1], dc[0])  # T2 (eq. 14)
    c, s = math.cos(dphi), math.sin(dphi)
    rot = np.array([[c, -s], [s, c]])
    shift = pr[0] - rot @ (r12 * pc[0])  # T3 (eq. 15)
    x, y = shift  # eq. 17: T applied to the camera centre (0, 0)
    zb = obs.xyz[:, 2]
    z = float(zb[0] - r12 * (zb[0] - camera_z)) if abs(zb[0] - zb[1]) < 1e-9 else float(camera_z)
    return Pose(
        x=float(x),
        y=float(y),
        z=z,
        heading=float(wrap(dphi)),
        inliers=obs.to_caller([0, 1]),
        outliers=obs.outliers_of([0, 1]),
        residual_rms=abs(1.0 - r12),
        method=METHOD,
    )


def _votes(
    xy: np.ndarray,
    az: np.ndarray,
    pairs: np.ndarray,
    tol: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    widen: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Consensus index (eq. 26/28) at grid points and the per-pair support matrix (G, P)."""
    dx = xy[None, :, 0] - gx[:, None]
    dy = xy[None, :, 1] - gy[:, None]
    beta = np.arctan2(dy, dx)  # (G, N)
    i, j = pairs[:, 0], pairs[:, 1]
    seen = (beta[:, j] - beta[:, i] + np.pi) % TWO_PI - np.pi
    meas = wrap(az[j] - az[i])
    t = tol[i] + tol[j]  # eq. 22
    if widen > 0:
        dist = np.hypot(dx, dy)
        extra = np.arcsin(np.clip(widen / np.maximum(dist, 1e-9), 0.0, 1.0))
        t = t + extra[:, i] + extra[:, j]
    f = np.abs((seen - meas + np.pi) % TWO_PI - np.pi) <= t  # eq. 23-25
    return f.sum(1), f


def _grid(box: tuple[float, float, float, float], step: float) -> tuple[np.ndarray, np.ndarray]:
    xs = np.arange(box[0], box[1] + 0.5 * step, step)
    ys = np.arange(box[2], box[3] + 0.5 * step, step)
    gx, gy = np.meshgrid(xs, ys)
    return gx.ravel(), gy.ravel()


def _consensus(
    obs,
    angle_tol: Any,
    q_lim: float,
    camera_z: float,
    grid_step: float,
    coarse_step: float,
    bounds: tuple[float, float, float, float] | None,
    refine: bool,
) -> Pose:
    xy, az = obs.xyz[:, :2], obs.azimuth
    n = len(az)
    tol = np.broadcast_to(np.asarray(angle_tol, dtype=float), (n,)).copy()
    pairs = np.array(list(combinations(range(n), 2)), dtype=int)
    if obs.elevation is not None:
        pc = camera_plane_points(obs.xyz, az, obs.elevation, camera_z)
        q = pair_consistency(xy, pc, q_lim)
        pairs = pairs[q[pairs[:, 0], pairs[:, 1]]]
    if len(pairs) < 2:
        return Pose.invalid("fewer than two consistent beacon pairs", METHOD, obs.n_total)
    box = default_bounds(obs.xyz) if bounds is None else tuple(float(v) for v in bounds)
    # coarse pass, tolerances widened by half a cell diagonal seen from each beacon
    gx, gy = _grid(box, coarse_step)
    lam, _ = _votes(xy, az, pairs, tol, gx, gy, widen=coarse_step * math.sqrt(0.5))
    top = lam == lam.max()
    fx0, fx1 = gx[top].min() - coarse_step, gx[top].max() + coarse_step
    fy0, fy1 = gy[top].min() - coarse_step, gy[top].max() + coarse_step
    if (fx1 - fx0) * (fy1 - fy0) / (grid_step * grid_step) > 4e6:
        return Pose.invalid("consensus is not localised (ambiguous geometry)", METHOD, obs.n_total)
    gx, gy = _grid((fx0, fx1, fy0, fy1), grid_step)
    lam, f = _votes(xy, az, pairs, tol, gx, gy, widen=0.0)
    best = int(lam.max())
    if best < 2:
        return Pose.invalid("no two beacon pairs agree on a position", METHOD, obs.n_total)
    top = lam == best
    x, y = float(gx[top].mean()), float(gy[top].mean())  # eq. 27: centroid of the maxima
    support = f[top].any(axis=0)
    used = np.unique(pairs[support].ravel())
    beta = np.arctan2(xy[used, 1] - y, xy[used, 0] - x)
    heading = float(circular_mean(beta - az[used]))
    if refine and len(used) >= 3:
        # addition to the paper: least squares (eq. 7.31) over the consistent beacons removes the
        # grid quantisation; kept only when it stays within the winning grid cells' area
        w = np.zeros((1, n))
        w[0, used] = 1.0
        rx, ry, rh = refine_lm(
            xy, az[None, :], w, np.array([x]), np.array([y]), np.array([heading])
        )
        reach = grid_step + float(np.max(np.hypot(gx[top] - x, gy[top] - y)))
        if np.isfinite(rx[0]) and math.hypot(rx[0] - x, ry[0] - y) <= 2 * reach:
            x, y, heading = float(rx[0]), float(ry[0]), float(rh[0])
            beta = np.arctan2(xy[used, 1] - y, xy[used, 0] - x)
    eps = wrap(az[used] - beta + heading)
    problem = geometry_problem(xy, used, x, y)
    if problem:
        return Pose.invalid(problem, METHOD, obs.n_total)
    return Pose(
        x=x,
        y=y,
        z=height_from_elevations(obs.xyz, obs.elevation, x, y, used),
        heading=heading,
        inliers=obs.to_caller(used),
        outliers=obs.outliers_of(used),
        residual_rms=float(math.sqrt(np.mean(eps * eps))),
        method=METHOD,
    )


def locate_lookup(
    beacons_xyz: Any,
    azimuths: Any,
    elevations: Any = None,
    ids: Any = None,
    compass_heading: float | None = None,
    camera_z: float = 0.0,
    angle_tol: Any = DEFAULT_ANGLE_TOL,
    q_lim: float = 0.1,
    grid_step: float = 0.02,
    coarse_step: float = 0.25,
    bounds: tuple[float, float, float, float] | None = None,
    refine: bool = True,
) -> Pose:
    """Lookup pose: 1 beacon needs ``compass_heading`` (world heading, radians) and an elevation,
    2 beacons need elevations, 3 or more use the consensus grid (elevations optional)."""
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=1)
    if obs is None:
        return Pose.invalid(reason, METHOD, len(np.asarray(azimuths).reshape(-1)))
    n = len(obs.azimuth)
    if n == 1:
        if compass_heading is None or not math.isfinite(compass_heading):
            return Pose.invalid("1-beacon Lookup needs a compass heading", METHOD, obs.n_total)
        if obs.elevation is None:
            return Pose.invalid("1-beacon Lookup needs the beacon's elevation", METHOD, obs.n_total)
        return _one_beacon(obs, float(compass_heading), camera_z)
    if n == 2:
        if obs.elevation is None:
            return Pose.invalid("2-beacon Lookup needs elevations", METHOD, obs.n_total)
        return _two_beacons(obs, camera_z)
    return _consensus(obs, angle_tol, q_lim, camera_z, grid_step, coarse_step, bounds, refine)
