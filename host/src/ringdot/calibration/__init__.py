"""Calibration from a drive: the camera (``ringdot calibrate camera``: principal point, focal
scale, aspect, mount tilt by bundle adjustment) and the survey (``ringdot survey refine``: beacon
positions), both from identified beacon pixels (:mod:`.observations`)."""

from __future__ import annotations

from typing import Any

from .camera_fit import CalibrationOptions, CameraCalibration, calibrate_camera
from .observations import DriveObservations, from_detections, from_video


def load_drive(
    site: Any, camera: Any, *, video: str | None = None, detections: str | None = None
) -> DriveObservations:
    """The drive's observations from ``--video`` or ``--detections`` (exactly one)."""
    if (video is None) == (detections is None):
        raise ValueError("load_drive needs exactly one of video or detections")
    if detections is not None:
        return from_detections(detections, site)
    return from_video(video, site, camera)


__all__ = [
    "CalibrationOptions",
    "CameraCalibration",
    "DriveObservations",
    "calibrate_camera",
    "from_detections",
    "from_video",
    "load_drive",
]
