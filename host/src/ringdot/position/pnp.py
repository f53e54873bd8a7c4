"""PnP reference: OpenCV ``solvePnP`` (SQPnP, works from 3-4 points planar or not) /
``solvePnPRansac`` on beacon rays.

Rays with a positive optical-axis component (z > ``min_z``) become normalised image points
(x/z, y/z) for an identity camera matrix; rays at or beyond 90 deg from the axis cannot be used
(that is one reason the azimuth-only methods exist). OpenCV's camera frame and ours have the same
axes (x, y in the image plane, z along the optical axis), so R, t from OpenCV give the camera
centre C = -R^T t and R^T = R_world_from_camera, split into heading and tilt as in
:mod:`ringdot.position.rotation` (so a PnP pose is a full-attitude one, unweighted).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .angles import wrap
from .backproject import bearings_to_rays
from .observations import prepare
from .pose import Pose
from .rotation import attitude_of

METHOD = "pnp"


def locate_pnp(
    beacons_xyz: Any,
    azimuths: Any = None,
    elevations: Any = None,
    ids: Any = None,
    rays: Any = None,
    ransac: bool = False,
    reprojection_error: float = 0.01,
    min_z: float = 0.05,
    iterations: int = 200,
) -> Pose:
    """Pose from >= 4 beacons with rays in front of the camera. Give ``rays`` (N, 3) in the
    physical camera frame, or azimuths + elevations (level frame). ``reprojection_error`` is in
    normalised image units (about radians near the axis)."""
    import cv2

    xyz = np.asarray(beacons_xyz, dtype=float).reshape(-1, 3)
    n = len(xyz)
    if rays is None:
        if azimuths is None or elevations is None:
            return Pose.invalid("PnP needs rays or azimuths with elevations", METHOD, n)
        obs, reason = prepare(xyz, azimuths, elevations, ids, min_count=4)
        if obs is None:
            return Pose.invalid(reason, METHOD, n)
        r = bearings_to_rays(obs.azimuth, obs.elevation)
        keep = obs.keep
    else:
        r = np.asarray(rays, dtype=float).reshape(-1, 3)
        obs, reason = prepare(xyz, np.arctan2(r[:, 1], r[:, 0]), None, ids, min_count=4)
        if obs is None:
            return Pose.invalid(reason, METHOD, n)
        r = r[obs.keep]
        keep = obs.keep
    front = np.isfinite(r).all(axis=1) & (r[:, 2] > min_z * np.linalg.norm(r, axis=1))
    if front.sum() < 4:
        return Pose.invalid(
            f"{int(front.sum())} ray(s) in front of the camera, PnP needs 4", METHOD, n
        )
    obj = np.ascontiguousarray(xyz[keep][front], dtype=np.float64)
    img = np.ascontiguousarray(r[front, :2] / r[front, 2:3], dtype=np.float64)
    cam = np.eye(3)
    try:
        if ransac:
            ok, rvec, tvec, inl = cv2.solvePnPRansac(
                obj,
                img,
                cam,
                None,
                iterationsCount=iterations,
                reprojectionError=reprojection_error,
            )
            inl_rows = np.zeros(0, dtype=int) if inl is None else inl.ravel().astype(int)
        else:
            ok, rvec, tvec = cv2.solvePnP(obj, img, cam, None, flags=cv2.SOLVEPNP_SQPNP)
            inl_rows = np.arange(len(obj))
    except cv2.error as exc:
        return Pose.invalid(f"OpenCV PnP failed: {str(exc).splitlines()[0][:80]}", METHOD, n)
    if not ok:
        return Pose.invalid("OpenCV PnP found no solution", METHOD, n)
    rot, _ = cv2.Rodrigues(rvec)
    centre = -rot.T @ tvec.ravel()
    if not (np.all(np.isfinite(centre)) and np.all(np.isfinite(rot))):
        return Pose.invalid("OpenCV PnP gave a non-finite pose", METHOD, n)
    heading, tilt_x, tilt_y = attitude_of(rot.T)  # R^T = R_world_from_camera
    proj = obj @ rot.T + tvec.ravel()
    err = proj[:, :2] / proj[:, 2:3] - img
    rms = float(np.sqrt(np.mean(np.sum(err[inl_rows] ** 2, axis=1)))) if inl_rows.size else math.nan
    front_rows = np.flatnonzero(front)[inl_rows]
    return Pose(
        x=float(centre[0]),
        y=float(centre[1]),
        z=float(centre[2]),
        heading=float(wrap(heading)),
        inliers=obs.to_caller(front_rows),
        outliers=obs.outliers_of(front_rows),
        residual_rms=rms,
        method=METHOD,
        solution="full-attitude",
        tilt=(tilt_x, tilt_y),
    )
