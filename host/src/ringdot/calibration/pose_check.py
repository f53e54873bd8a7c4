"""Per-frame poses of a drive with a given camera file, and their error against a ground truth:
the before/after pose report of calibration and survey refinement."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.position import locate
from ringdot.site import Site

from .observations import DriveObservations


def drive_poses(obs: DriveObservations, site: Site, camera: CameraModel) -> dict[int, Any]:
    """Frame number -> the positioner's pose (:func:`ringdot.position.locate`, default options:
    RBL then full attitude where observable, as ``ringdot run``) through ``camera``'s mount."""
    vehicle = camera.on_vehicle()
    out = {}
    known = set(site.ids)
    for f, number in enumerate(obs.frames):
        rows = obs.rows_of(f)
        rows = rows[np.isin(obs.ids[rows], list(known))]
        if len(rows) < 3:
            continue
        ids = obs.ids[rows].tolist()
        out[int(number)] = locate(site.positions(ids), vehicle.pixel_to_ray(obs.uv[rows]), ids=ids)
    return out


def truth_by_frame(records: Iterable[Mapping[str, Any]]) -> dict[int, tuple[float, float]]:
    return {int(r["frame"]): (float(r["x"]), float(r["y"])) for r in records}


def pose_error_stats(
    poses: Mapping[int, Any], truth: Mapping[int, tuple[float, float]]
) -> dict[str, Any]:
    """2D error statistics (metres) over the frames that have both a valid pose and a truth."""
    err = [
        math.hypot(p.x - truth[k][0], p.y - truth[k][1])
        for k, p in poses.items()
        if p.valid and k in truth
    ]
    if not err:
        return {"frames": 0, "mean_m": None, "p90_m": None, "max_m": None}
    e = np.array(err)
    return {
        "frames": int(e.size),
        "mean_m": float(e.mean()),
        "p90_m": float(np.percentile(e, 90)),
        "max_m": float(e.max()),
    }


def compare_poses(
    obs: DriveObservations,
    site: Site,
    truth_records: Iterable[Mapping[str, Any]],
    before: CameraModel,
    after: CameraModel,
) -> dict[str, Any]:
    """Pose error statistics of the drive with the camera ``before`` and ``after`` calibration."""
    truth = truth_by_frame(truth_records)
    return {
        "before": pose_error_stats(drive_poses(obs, site, before), truth),
        "after": pose_error_stats(drive_poses(obs, site, after), truth),
    }
