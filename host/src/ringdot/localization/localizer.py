"""Frames -> poses: the one localisation pipeline of ``ringdot run`` and ``ringdot demo``.

Per frame (DESIGN.md host data flow):

1. ``ringdot.vision.pipeline.Pipeline`` (preprocess, blobs, tracker, identifier) gives tracks,
   some with decoded IDs;
2. naming (:mod:`ringdot.localization.naming`): the decoded site IDs, corrected and completed by
   back-projecting every beacon from the pose predicted for this frame (constant velocity and turn
   rate from the last two output poses);
3. every named track becomes a bearing (camera model ``pixel_to_ray``, azimuth/elevation,
   tilt-compensated when a gravity vector is given, Lookup eq. 3-4);
4. RBL (dissertation §7) estimates (x, y, heading) with RANSAC over beacon triplets, so mirror
   images and partly hidden blobs end up as outliers;
5. the constant-velocity pose filter smooths the run and bridges frames without a fix.

::

    loc = Localizer(site, camera)
    for index, t, image in frames:
        res = loc.process(index, t, image)
        res.record()          # poses JSONL object (DESIGN.md)
        res.detections        # FrameDetections (detections JSONL)

:func:`ringdot.localization.run.run_video` drives it over a whole frame source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.localization.naming import backproject_names, identified_observations
from ringdot.position import locate_rbl
from ringdot.position.angles import wrap
from ringdot.position.backproject import predict_pixels
from ringdot.position.bearings import rays_to_bearings, tilt_matrix
from ringdot.position.filter import FilterConfig, PoseFilter
from ringdot.position.pose import Pose
from ringdot.site import Site
from ringdot.vision.detections import FrameDetections
from ringdot.vision.detector import DetectorConfig
from ringdot.vision.identifier import IdentifierConfig
from ringdot.vision.pipeline import Pipeline
from ringdot.vision.tracker import TrackerConfig

METHOD = "rbl"


@dataclass(frozen=True)
class LocalizerConfig:
    """Settings of every stage; the defaults are those of the individual stages."""

    detector: DetectorConfig = field(default_factory=DetectorConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    identifier: IdentifierConfig = field(default_factory=IdentifierConfig)
    angle_error_deg: float = 0.4
    """RBL d_alpha_d (eq. 7.1): bound of the centre-detection angle error."""
    beacon_width: float = 0.03
    """RBL W (eq. 7.2), metres: the centroid uncertainty a beacon's size adds (RBL's default).
    Not the fixture diameter: a larger W widens the inlier tolerance of beacons near the nadir so
    much that a mirror image of a beacon overhead passes as an inlier."""
    backproject_gate_px: float | None = 12.0
    """Back-projection gate (pixels) around each beacon's predicted image position; None: off."""
    min_beacons: int = 3
    """Fewest named beacons for an RBL fix."""
    filter: FilterConfig | None = field(default_factory=FilterConfig)
    """Pose filter settings; None: raw RBL poses are the output."""


@dataclass
class FrameResult:
    """One frame through the whole pipeline."""

    frame: int
    t: float
    detections: FrameDetections
    ids: list[int]
    """Beacon IDs of the observations handed to RBL (order of ``azimuth``)."""
    tracks: list[int]
    """Track number of each observation."""
    azimuth: np.ndarray
    elevation: np.ndarray
    uv: np.ndarray
    backprojected: list[int]
    """IDs whose track was named by back-projection in this frame (not decoded on that track)."""
    raw: Pose
    """RBL result of this frame alone."""
    pose: Pose
    """Output pose (filtered when the filter is on)."""

    def record(self) -> dict[str, Any]:
        """The poses JSONL object of the output pose (DESIGN.md), IDs for inliers/outliers."""
        return self.pose.to_record(self.ids, frame=self.frame, t=self.t)

    def raw_record(self) -> dict[str, Any]:
        """The poses JSONL object of this frame's own RBL result (before the filter)."""
        return self.raw.to_record(self.ids, frame=self.frame, t=self.t)

    def bearings_record(self, gravity: np.ndarray | None = None) -> dict[str, Any]:
        """The bearings JSONL object of this frame (DESIGN.md)."""
        obs = []
        for k, bid in enumerate(self.ids):
            o: dict[str, Any] = {"id": bid, "azimuth": float(self.azimuth[k])}
            if math.isfinite(self.elevation[k]):
                o["elevation"] = float(self.elevation[k])
            o["u"], o["v"] = float(self.uv[k, 0]), float(self.uv[k, 1])
            obs.append(o)
        rec: dict[str, Any] = {"frame": self.frame, "t": self.t, "obs": obs}
        if gravity is not None:
            rec["gravity"] = [float(g) for g in gravity]
        return rec


class Localizer:
    """Detector, tracker, identifier, bearings, RBL and pose filter for one camera."""

    def __init__(self, site: Site, camera: CameraModel, config: LocalizerConfig | None = None):
        self.site = site
        self.camera = camera
        self.config = config or LocalizerConfig()
        c = self.config
        self.pipeline = Pipeline(
            site, camera, detector=c.detector, tracker=c.tracker, identifier=c.identifier
        )
        self.known = set(site.ids)
        self.filter = PoseFilter(c.filter) if c.filter is not None else None
        self._history: list[tuple[float, Pose]] = []  # last two valid output poses
        self.backprojected = 0
        """Observations named by back-projection so far."""

    def bearings(
        self, uv: np.ndarray, gravity: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Azimuths and elevations (radians) of pixels through the camera model."""
        if len(uv) == 0:
            return np.zeros(0), np.zeros(0)
        rays = self.camera.pixel_to_ray(uv)
        return rays_to_bearings(rays, gravity)

    def locate(self, ids: list[int], azimuth: np.ndarray, elevation: np.ndarray) -> Pose:
        """RBL (§7) on one frame's identified bearings."""
        if len(ids) < max(3, self.config.min_beacons):
            n = len(ids)
            return Pose.invalid(
                f"{n} named beacon(s), at least {max(3, self.config.min_beacons)} needed",
                METHOD,
                n,
            )
        xyz = self.site.positions(ids)
        el = elevation if np.any(np.isfinite(elevation)) else None
        return locate_rbl(
            xyz,
            azimuth,
            el,
            ids=ids,
            delta_alpha_d=math.radians(self.config.angle_error_deg),
            beacon_width=self.config.beacon_width,
        )

    def predicted_pose(self, t: float) -> tuple[float, float, float, float] | None:
        """(x, y, z, heading) expected at ``t`` from the last two output poses (constant velocity
        and turn rate), or None without a recent pose with a height."""
        if not self._history:
            return None
        t1, p1 = self._history[-1]
        if t - t1 > 0.5 or p1.z is None or not math.isfinite(p1.z):
            return None
        x, y, h = p1.x, p1.y, p1.heading
        if len(self._history) == 2:
            t0, p0 = self._history[0]
            dt = t1 - t0
            if 0 < dt <= 0.5:
                k = (t - t1) / dt
                x += k * (p1.x - p0.x)
                y += k * (p1.y - p0.y)
                h += k * float(wrap(p1.heading - p0.heading))
        return x, y, float(p1.z), h

    def predicted_pixels(
        self, t: float, gravity: np.ndarray | None = None
    ) -> dict[int, np.ndarray]:
        """Beacon ID -> predicted pixel for the beacons that project onto the sensor."""
        pose = self.predicted_pose(t)
        if pose is None:
            return {}
        tilt = tilt_matrix(gravity) if gravity is not None else None
        uv = predict_pixels(self.camera, self.site.positions(), *pose, tilt=tilt)
        ok = np.all(np.isfinite(uv), axis=1) & self.camera.contains(uv)
        return {b.id: uv[k] for k, b in enumerate(self.site.beacons) if ok[k]}

    def process(
        self,
        index: int,
        t: float,
        image: np.ndarray,
        dropped_before: int = 0,
        gravity: np.ndarray | None = None,
    ) -> FrameResult:
        """Run one frame through every stage."""
        fd = self.pipeline.process(index, t, image, dropped_before)
        named = identified_observations(fd.tracks, self.known)
        renamed: list[int] = []
        gate = self.config.backproject_gate_px
        if gate is not None:
            predicted = self.predicted_pixels(float(t), gravity)
            if predicted:
                named, renamed = backproject_names(named, fd.tracks, predicted, gate)
                self.backprojected += len(renamed)
        ids = sorted(named)
        uv = np.array([[named[i].u, named[i].v] for i in ids], dtype=float).reshape(-1, 2)
        az, el = self.bearings(uv, gravity)
        raw = self.locate(ids, az, el)
        pose = self.filter.update(float(t), raw) if self.filter is not None else raw
        if pose.valid and math.isfinite(pose.x) and math.isfinite(pose.heading):
            if pose.z is None and raw.valid:
                pose.z = raw.z
            self._history = (self._history + [(float(t), pose)])[-2:]
        tracks = [named[i].track for i in ids]
        return FrameResult(index, float(t), fd, ids, tracks, az, el, uv, sorted(renamed), raw, pose)

    def summary(self) -> dict[str, Any]:
        """The vision pipeline's summary (frames, dropped, tracks, identified IDs, events)."""
        return self.pipeline.summary()
