"""Plain least squares without outlier rejection (eq. 7.31 over every beacon): a reference."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..observations import height_from_elevations, prepare
from ..pose import Pose
from .inliers import angle_errors
from .linear import initial_estimates
from .normalise import Normaliser
from .refine import refine_lm
from .sampling import all_triplets

METHOD = "lsq"


def locate_least_squares(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, ids: Any = None, max_iter: int = 50
) -> Pose:
    """Eq. 7.31 minimised over *all* beacons, starting from the median of every triplet's linear
    estimate. Shows why RANSAC is needed; on the true inliers it is the "oracle" of §7.3.1."""
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        return Pose.invalid(reason, METHOD, len(np.asarray(azimuths).reshape(-1)))
    norm = Normaliser(obs.xyz[:, :2])
    xy = norm.fwd(obs.xyz[:, :2])
    az = obs.azimuth[None, :]
    x0, y0, phi, ok = initial_estimates(xy, az, all_triplets(len(xy)))
    if not ok.any():
        return Pose.invalid("every beacon triplet is degenerate", METHOD, obs.n_total)
    sx, sy = np.median(x0[ok]), np.median(y0[ok])
    eps, _ = angle_errors(xy, az, np.array([sx]), np.array([sy]), np.zeros(1))
    sphi = -float(np.arctan2(np.sin(eps).sum(), np.cos(eps).sum()))
    w = np.ones_like(az)
    rx, ry, rphi = refine_lm(xy, az, w, np.array([sx]), np.array([sy]), np.array([sphi]), max_iter)
    e, _ = angle_errors(xy, az, rx, ry, rphi)
    rows = np.arange(len(xy))
    x, y = float(norm.back_x(rx[0])), float(norm.back_y(ry[0]))
    return Pose(
        x=x,
        y=y,
        z=height_from_elevations(obs.xyz, obs.elevation, x, y, rows),
        heading=float(rphi[0]),
        inliers=obs.to_caller(rows),
        outliers=obs.outliers_of(rows),
        residual_rms=float(np.sqrt(np.mean(e * e))),
        method=METHOD,
        solution="level",
    )
