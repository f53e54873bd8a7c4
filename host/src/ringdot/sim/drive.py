"""A drive at the detections level: every beacon in view projected through the camera model (mount
included) from the vehicle's trajectory, with Gaussian centroid noise, already identified.

This is the renderer's geometry without its photometry, decoding and tracking: what the
calibration and survey tools see when the vision pipeline works, in milliseconds per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.site import Site
from ringdot.vision.detections import FrameDetections, TrackRecord

from .trajectory import Trajectory


@dataclass(frozen=True)
class SimulatedDrive:
    detections: list[FrameDetections]
    truth: list[dict]  # ground-truth records {frame, t, x, y, z, heading, tilt}


def rocking_tilt(times: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) smooth random vehicle tilt (radians) with standard deviation ``std`` per axis: a
    sum of slow sinusoids (0.1-1 Hz), as a vehicle rocking on an uneven floor."""
    out = np.zeros((len(times), 2))
    for axis in range(2):
        for _ in range(4):
            f, ph = rng.uniform(0.1, 1.0), rng.uniform(0, 2 * np.pi)
            out[:, axis] += np.sin(2 * np.pi * f * times + ph)
    return out * std / np.sqrt(2.0)  # four unit sinusoids: variance 2


def project_drive(
    site: Site,
    camera: CameraModel,
    trajectory: Trajectory,
    fps: float,
    pixel_std: float,
    rng: np.random.Generator,
    duration: float | None = None,
) -> SimulatedDrive:
    """Frames at ``fps`` over ``duration`` (default the trajectory's): the site's beacons that
    project onto the sensor, each an identified track at its noisy pixel."""
    vehicle = camera.on_vehicle()
    positions = site.positions()
    ids = np.array(site.ids)
    span = trajectory.duration if duration is None else float(duration)
    times = trajectory.t[0] + np.arange(int(np.floor(span * fps + 1e-9)) + 1) / fps
    detections, truth = [], []
    for k, t in enumerate(times):
        pose = trajectory.pose_at(float(t))
        rays = (positions - pose.position) @ pose.rotation
        uv = vehicle.ray_to_pixel(rays)
        seen = np.all(np.isfinite(uv), axis=1) & camera.contains(uv)
        uv = uv[seen] + rng.normal(0.0, pixel_std, (int(seen.sum()), 2))
        tracks = [
            TrackRecord(int(i), float(u), float(v), 12.0, 1000.0, id=int(i), confirmed=True)
            for i, (u, v) in zip(ids[seen], uv, strict=True)
        ]
        detections.append(FrameDetections(k, float(t), tracks))
        tilt = list(pose.tilt) if pose.tilt is not None else [0.0, 0.0]
        x, y, z = (float(v) for v in pose.position)
        truth.append(
            {
                "frame": k,
                "t": float(t),
                "x": x,
                "y": y,
                "z": z,
                "heading": pose.heading,
                "tilt": tilt,
            }
        )
    return SimulatedDrive(detections, truth)
