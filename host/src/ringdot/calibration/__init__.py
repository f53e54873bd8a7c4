"""Calibration from a drive: the camera (``ringdot calibrate camera``: principal point, focal
scale, aspect, mount tilt by bundle adjustment) and the survey (``ringdot survey refine``: beacon
positions), both from identified beacon pixels (:mod:`.observations`)."""

from __future__ import annotations

from typing import Any

from .camera_fit import CalibrationOptions, CameraCalibration, calibrate_camera
from .observations import DriveObservations, from_detections, from_results, from_video
from .survey import RefinedBeacon, SurveyOptions, SurveyResult, refine_survey


def load_drive(
    site: Any,
    camera: Any,
    *,
    video: str | None = None,
    detections: str | None = None,
    include_unknown: bool = False,
) -> DriveObservations:
    """The drive's observations from ``--video`` or ``--detections`` (exactly one); with
    ``include_unknown`` also IDs the site does not list (for survey refinement)."""
    if (video is None) == (detections is None):
        raise ValueError("load_drive needs exactly one of video or detections")
    if detections is not None:
        return from_detections(detections, None if include_unknown else site)
    return from_video(video, site, camera, include_unknown=include_unknown)


__all__ = [
    "CalibrationOptions",
    "CameraCalibration",
    "DriveObservations",
    "RefinedBeacon",
    "SurveyOptions",
    "SurveyResult",
    "calibrate_camera",
    "from_detections",
    "from_results",
    "from_video",
    "load_drive",
    "refine_survey",
]
