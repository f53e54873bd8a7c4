"""The positioner stage: one call from identified beacon observations to a pose.

:func:`locate` runs a level method with outlier rejection (RBL by default, PnP-RANSAC, HIAL or
Lookup) on the gravity-compensated bearings, then, by default, the full-attitude refinement
(:mod:`ringdot.position.attitude`) on the inlier rays, falling back to the level pose where the
tilt is not observable. The returned :class:`~ringdot.position.pose.Pose` says which in
``solution`` and carries the covariance and the inliers.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from .attitude import AttitudeOptions, refine_full_attitude
from .backproject import bearings_to_rays
from .bearings import rays_to_bearings
from .error_model import AngularErrorModel
from .hial import locate_hial
from .lookup import locate_lookup
from .mex import locate_mex
from .pnp import locate_pnp
from .pose import Pose
from .rbl import locate_rbl

LEVEL_METHODS = ("rbl", "pnp-ransac", "hial", "lookup", "mex", "pnp")
REFINEMENTS = ("auto", "full-attitude", "level")
# PnP-RANSAC threshold: the inlier tolerance of eq. 7.25 for a beacon this far away
PNP_TYPICAL_DISTANCE = 5.0  # metres


def locate(
    beacons: Any,
    rays: Any = None,
    *,
    ids: Any = None,
    azimuths: Any = None,
    elevations: Any = None,
    method: str = "rbl",
    refine: str = "auto",
    gravity: Any = None,
    height_prior: float | None = None,
    error_model: AngularErrorModel | None = None,
    attitude: AttitudeOptions | None = None,
    **method_options: Any,
) -> Pose:
    """Pose of the camera from identified beacons.

    ``beacons``: (N, 3) world positions, or a :class:`~ringdot.site.Site` together with ``ids``.
    ``rays``: (N, 3) unit rays in the camera frame (any direction, also beyond 90 degrees off
    axis); or, instead, ``azimuths`` / ``elevations`` (N,) of the level frame, in which case only
    the level solution exists. ``method``: one of :data:`LEVEL_METHODS`. ``refine``: ``"auto"``
    (full attitude where the tilt std is within ``attitude.max_tilt_std``, else the level pose),
    ``"full-attitude"`` (the joint solution unless the tilt is not determined at all, e.g.
    beacons in one row) or ``"level"``.
    ``gravity``: a gravity reading in the camera frame (either sign), used to level the bearings
    and as a prior on the tilt. ``height_prior``: camera height (metres), a prior with std
    ``attitude.height_std``. ``method_options`` go to the level method (e.g. RBL's ``trials``).
    Bad geometry gives an invalid pose with its reason, never an exception.
    """
    if method not in LEVEL_METHODS:
        raise ValueError(f"method must be one of {', '.join(LEVEL_METHODS)}, got {method!r}")
    if refine not in REFINEMENTS:
        raise ValueError(f"refine must be one of {', '.join(REFINEMENTS)}, got {refine!r}")
    model = error_model or (attitude.error_model if attitude else AngularErrorModel())
    attitude = replace(attitude or AttitudeOptions(), error_model=model)
    xyz = _positions(beacons, ids)
    n = len(xyz)
    if rays is not None:
        r = np.asarray(rays, dtype=float).reshape(-1, 3)
        if len(r) != n:
            raise ValueError(f"rays has {len(r)} rows for {n} beacons")
        az, el = rays_to_bearings(r, gravity) if n else (np.zeros(0), np.zeros(0))
    elif azimuths is not None:
        r = None
        az = np.asarray(azimuths, dtype=float).reshape(-1)
        el = None if elevations is None else np.asarray(elevations, dtype=float).reshape(-1)
    else:
        raise ValueError("locate needs rays or azimuths")
    level = _level_pose(method, xyz, az, el, r, ids, gravity, height_prior, model, method_options)
    if not level.valid or refine == "level":
        return replace(level, solution=level.solution or "level") if level.valid else level
    if r is None:
        return replace(level, solution="level-fallback: no rays given (azimuths only)")
    opts = replace(attitude, check_observable=refine == "auto")
    return refine_full_attitude(xyz, r, level, gravity, height_prior, opts)


def _positions(beacons: Any, ids: Any) -> np.ndarray:
    if hasattr(beacons, "positions") and not isinstance(beacons, np.ndarray):
        if ids is None:
            raise ValueError("locate: a site needs the observations' beacon ids")
        return beacons.positions(ids)
    return np.asarray(beacons, dtype=float).reshape(-1, 3)


def _level_pose(method, xyz, az, el, rays, ids, gravity, height_prior, model, options) -> Pose:
    """The level method's pose (inliers index the caller's rows)."""
    if method == "rbl":
        opts = {"delta_alpha_d": model.delta_alpha_d, "beacon_width": model.beacon_width}
        return locate_rbl(xyz, az, el, ids, **{**opts, **options})
    if method in ("pnp-ransac", "pnp"):
        if rays is None:
            rays = bearings_to_rays(az, el) if el is not None else None
        if rays is None:
            return Pose.invalid("PnP needs rays or elevations", method, len(xyz))
        threshold = float(model.tolerance(PNP_TYPICAL_DISTANCE))
        opts = {"reprojection_error": threshold, "ransac": method == "pnp-ransac"}
        pose = locate_pnp(xyz, ids=ids, rays=rays, **{**opts, **options})
        return replace(pose, method=method)
    if method == "hial":
        return locate_hial(xyz, az, el, ids, **options)
    if method == "lookup":
        opts = {} if height_prior is None else {"camera_z": height_prior}
        return locate_lookup(xyz, az, el, ids, **{**opts, **options})
    return locate_mex(xyz, az, el, ids, **options)


__all__ = ["LEVEL_METHODS", "REFINEMENTS", "locate"]
