"""RBL entry points: :func:`locate_rbl` (one frame) and :func:`locate_rbl_batch` (F frames).

Both check the input (:func:`~ringdot.position.observations.prepare`), run the one driver
(:func:`~ringdot.position.rbl.ransac.run_rbl`) over the matching kernels and turn the result into
a :class:`~ringdot.position.pose.Pose` with the final sanity checks. Degenerate geometry is an
invalid pose with its reason, never an exception.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..observations import Observations, height_from_elevations, prepare
from ..pose import Pose
from .normalise import Normaliser
from .options import RblOptions, parse_options
from .ransac import Hypotheses, run_rbl
from .refine import level_covariance, position_std
from .sampling import choose_triplets, may_stop_early
from .scalar import ScalarKernels
from .vector import FrameKernels

METHOD = "rbl"
SCALAR_UP_TO = 64  # beacons; beyond this the numpy kernels are faster for one frame too


def locate_rbl(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, ids: Any = None, **options: Any
) -> Pose:
    """Camera pose from the azimuths of at least 3 identified beacons with RBL (§7).

    ``beacons_xyz`` (N, 3) world positions, ``azimuths`` (N,) camera-frame azimuths (radians, see
    :mod:`ringdot.position.bearings`), optional ``elevations`` (N,) for the height, optional
    ``ids`` to refuse duplicates. ``options``: fields of :class:`RblOptions`.
    """
    opts = parse_options(options)
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        return Pose.invalid(reason, METHOD, len(np.asarray(azimuths).reshape(-1)))
    m = len(obs.azimuth)
    xy = obs.xyz[:, :2]
    norm = Normaliser(xy)
    triplets = choose_triplets(m, opts, obs.azimuth)
    kernels = (ScalarKernels if m <= SCALAR_UP_TO else FrameKernels)(norm, xy, obs.azimuth, opts)
    found = run_rbl(kernels, triplets, opts, may_stop_early(opts))
    return _to_pose(found, 0, obs, norm, opts)


def locate_rbl_batch(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, **options: Any
) -> list[Pose]:
    """RBL for F frames of the same N beacons at once: ``azimuths`` (F, N), NaN where not seen.

    Same results as calling :func:`locate_rbl` per frame when all triplets are used; with sampled
    triplets every frame uses the same uniform sample.
    """
    opts = parse_options(options)
    xyz = np.asarray(beacons_xyz, dtype=float)
    az = np.atleast_2d(np.asarray(azimuths, dtype=float))
    el = None if elevations is None else np.atleast_2d(np.asarray(elevations, dtype=float))
    f, n = az.shape
    if xyz.ndim != 2 or xyz.shape[0] != n:
        raise ValueError(f"beacons_xyz has {xyz.shape[0]} rows but azimuths has {n} columns")
    if n < 3:
        return [Pose.invalid(f"{n} beacon(s), at least 3 needed", METHOD, n) for _ in range(f)]
    norm = Normaliser(xyz[:, :2])
    found = run_rbl(
        FrameKernels(norm, xyz[:, :2], az, opts), choose_triplets(n, opts), opts, stop_early=False
    )
    poses: list[Pose] = []
    for k in range(f):
        obs, reason = prepare(xyz, az[k], None if el is None else el[k], None, min_count=3)
        if obs is None:
            poses.append(Pose.invalid(reason, METHOD, n))
            continue
        # results are indexed by the full beacon set; map to this frame's clean rows
        frame = Hypotheses(
            found.x[k : k + 1],
            found.y[k : k + 1],
            found.phi[k : k + 1],
            found.support[k : k + 1, obs.keep],
            found.valid[k : k + 1],
            found.any_triplet[k : k + 1],
            found.residual_rms[k : k + 1],
        )
        poses.append(_to_pose(frame, 0, obs, norm, opts))
    return poses


def _to_pose(
    found: Hypotheses, k: int, obs: Observations, norm: Normaliser, opts: RblOptions
) -> Pose:
    """Frame ``k`` of the driver's result as a Pose in metres, with the final sanity checks."""
    n = obs.n_total
    if not found.any_triplet[k]:
        return Pose.invalid(
            "every beacon triplet is degenerate"
            " (beacons on one line with the camera, or camera on their circle)",
            METHOD,
            n,
        )
    if not found.valid[k]:
        return Pose.invalid("no consistent triplet of beacons", METHOD, n)
    rows = np.flatnonzero(found.support[k])
    x, y = float(norm.back_x(found.x[k])), float(norm.back_y(found.y[k]))
    h = float(found.phi[k])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
        return Pose.invalid("refinement diverged", METHOD, n)
    xy = obs.xyz[:, :2]
    std = position_std(xy, rows, x, y, max(opts.delta_alpha_d, 1e-6))
    if not std <= opts.max_position_std:
        return Pose.invalid(
            "position not determined by the angles"
            f" (camera on the beacons' line or circle; std {std:.3g} m)",
            METHOD,
            n,
        )
    return Pose(
        x=x,
        y=y,
        z=height_from_elevations(obs.xyz, obs.elevation, x, y, rows),
        heading=h,
        inliers=obs.to_caller(rows),
        outliers=obs.outliers_of(rows),
        residual_rms=float(found.residual_rms[k]),
        valid=True,
        method=METHOD,
        covariance=level_covariance(xy, obs.azimuth, rows, x, y, h, opts.error_model),
        solution="level",
    )
