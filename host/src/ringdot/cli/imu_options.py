"""``--imu`` and ``--imu-offset``, shared by ``ringdot run``, ``decode`` and ``locate``."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ringdot.errors import RingdotError


def add_imu_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--imu",
        metavar="imu.csv",
        help="IMU samples in the camera's time base (t,ax,ay,az[,gx,gy,gz] or t,tilt_x,tilt_y): "
        "gravity per frame (camera.yaml imu_rotation: camera-to-IMU rotation)",
    )
    p.add_argument(
        "--imu-offset",
        type=float,
        default=0.0,
        metavar="S",
        help="seconds added to the IMU times to bring them to the camera's (default 0)",
    )


def open_imu(args: argparse.Namespace, camera_path: str | None, vehicle_poses: bool) -> Any:
    """The :class:`~ringdot.localization.gravity.GravityEstimator` of ``--imu``, or None.

    ``vehicle_poses``: the caller reports the vehicle's poses to it (``run``), so the vehicle's
    acceleration is removed from the accelerometer."""
    if args.imu is None:
        if args.imu_offset != 0.0:
            raise RingdotError("--imu-offset: only with --imu")
        return None
    if not math.isfinite(args.imu_offset):
        raise RingdotError("--imu-offset: expected a finite number of seconds")
    from ringdot.formats.imu import read_imu, read_imu_rotation
    from ringdot.localization.gravity import GravityEstimator

    rotation = read_imu_rotation(camera_path) if camera_path else None
    return GravityEstimator(
        read_imu(args.imu),
        camera_from_imu=rotation,
        time_offset=args.imu_offset,
        vehicle_poses=vehicle_poses,
    )
