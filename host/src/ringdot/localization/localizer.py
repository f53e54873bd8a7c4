"""Frames -> poses: the one localisation pipeline of ``ringdot run`` and ``ringdot demo``.

Per frame (the host data flow of the dissertation's §1.4):

1. ``ringdot.vision.pipeline.Pipeline`` (preprocess, blobs, tracker, identifier) gives tracks,
   some with decoded IDs;
2. naming (:mod:`ringdot.localization.naming`): the decoded site IDs, corrected and completed by
   back-projecting every beacon from the pose predicted for this frame (constant velocity and turn
   rate from the last two output poses);
3. every named track becomes a ray (camera model ``pixel_to_ray``) and a bearing (azimuth and
   elevation, tilt-compensated when a gravity vector is given, Lookup eq. 3-4);
4. the positioner (:func:`ringdot.position.locate`): a level method with outlier rejection (RBL,
   dissertation §7, by default; PnP-RANSAC, HIAL or Lookup), so mirror images and partly hidden
   blobs end up as outliers, then the full-attitude refinement of position, heading and camera
   tilt from the inlier rays (gravity, when given, is a prior), falling back to the level pose
   where the tilt is not observable; the pose says which in ``solution``;
5. the constant-velocity pose filter smooths the run and bridges frames without a fix.

::

    loc = Localizer(site, camera)
    for index, t, image in frames:
        res = loc.process(index, t, image)
        res.record()          # poses JSONL object (docs/formats.md)
        res.detections        # FrameDetections (detections JSONL)

:func:`ringdot.localization.run.run_video` drives it over a whole frame source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.localization.gravity import GravityEstimator, up_from_tilt
from ringdot.localization.naming import backproject_names, identified_observations
from ringdot.position import LEVEL_METHODS, REFINEMENTS, AttitudeOptions, locate
from ringdot.position.angles import wrap
from ringdot.position.backproject import predict_pixels
from ringdot.position.bearings import rays_to_bearings, tilt_matrix
from ringdot.position.error_model import AngularErrorModel
from ringdot.position.filter import FilterConfig, PoseFilter
from ringdot.position.pose import Pose
from ringdot.position.rotation import rotation_world_from_camera
from ringdot.site import Site
from ringdot.vision.detections import FrameDetections
from ringdot.vision.detector import DetectorConfig
from ringdot.vision.identifier import IdentifierConfig
from ringdot.vision.pipeline import Pipeline
from ringdot.vision.tracker import TrackerConfig

METHODS = ("rbl", "pnp-ransac", "hial", "lookup")
"""The level methods ``ringdot run --method`` offers (:data:`ringdot.position.LEVEL_METHODS`
also has MEX and plain PnP, references without outlier rejection)."""


RUN_FILTER = FilterConfig(accel_std=2.0, position_std=0.01, heading_std=math.radians(0.3))
"""The pose filter of a run: its measurement noise matches single-frame poses of a fisheye
camera (about a centimetre, not the generic 3 cm) and its acceleration noise covers a vehicle's
braking and turn entries, so at 2 m/s it follows the vehicle instead of lagging behind
(the generic settings double the error there)."""


@dataclass(frozen=True)
class LocalizerConfig:
    """Settings of every stage; the defaults are those of the individual stages."""

    detector: DetectorConfig = field(default_factory=DetectorConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    identifier: IdentifierConfig = field(default_factory=IdentifierConfig)
    method: str = "rbl"
    """Level method with outlier rejection (one of :data:`METHODS`)."""
    refine: str = "auto"
    """``"auto"``: full attitude (position, heading, tilt) where the tilt is observable, else the
    level pose; ``"full-attitude"``; ``"level"`` (the level method's pose as it is)."""
    height_prior: float | None = None
    """Camera height (metres) when it is known (a vehicle-mounted camera), a prior of the joint
    solution; None: estimated from the rays alone."""
    attitude: AttitudeOptions = field(default_factory=AttitudeOptions)
    """Tuning of the full-attitude refinement (robust loss, priors, fallback limits); its
    ``gravity_std`` is replaced by the IMU's own (:attr:`GravityEstimator.std`) with an IMU."""
    angle_error_deg: float = 0.4
    """RBL d_alpha_d (eq. 7.1): bound of the centre-detection angle error."""
    beacon_width: float = 0.03
    """RBL W (eq. 7.2), metres: the centroid uncertainty a beacon's size adds (RBL's default).
    Not the fixture diameter: a larger W widens the inlier tolerance of beacons near the nadir so
    much that a mirror image of a beacon overhead passes as an inlier."""
    backproject_gate_px: float | None = 12.0
    """Back-projection gate (pixels) around each beacon's predicted image position; None: off."""
    min_beacons: int = 3
    """Fewest named beacons for a fix."""
    filter: FilterConfig | None = field(default_factory=lambda: RUN_FILTER)
    """Pose filter settings; None: raw single-frame poses are the output."""

    def __post_init__(self) -> None:
        if self.method not in LEVEL_METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        if self.refine not in REFINEMENTS:
            raise ValueError(f"refine: expected one of {', '.join(REFINEMENTS)}")

    @property
    def error_model(self) -> AngularErrorModel:
        """The angular error model (eq. 7.1-7.3) of these settings."""
        return AngularErrorModel(math.radians(self.angle_error_deg), self.beacon_width)


@dataclass
class FrameResult:
    """One frame through the whole pipeline."""

    frame: int
    t: float
    detections: FrameDetections
    ids: list[int]
    """Beacon IDs of the observations handed to the positioner (order of ``azimuth``)."""
    tracks: list[int]
    """Track number of each observation."""
    azimuth: np.ndarray
    elevation: np.ndarray
    uv: np.ndarray
    backprojected: list[int]
    """IDs whose track was named by back-projection in this frame (not decoded on that track)."""
    raw: Pose
    """The positioner's result of this frame alone."""
    pose: Pose
    """Output pose (filtered when the filter is on)."""
    gravity: np.ndarray | None = None
    """The gravity reading used for this frame (camera frame), when an IMU gave one."""

    def record(self) -> dict[str, Any]:
        """The poses JSONL object of the output pose (docs/formats.md), IDs for inliers/outliers."""
        return self.pose.to_record(self.ids, frame=self.frame, t=self.t)

    def raw_record(self) -> dict[str, Any]:
        """The poses JSONL object of this frame's own pose (before the filter)."""
        return self.raw.to_record(self.ids, frame=self.frame, t=self.t)

    def bearings_record(self, gravity: np.ndarray | None = None) -> dict[str, Any]:
        """The bearings JSONL object of this frame (docs/formats.md); ``gravity`` defaults to the
        frame's own."""
        gravity = self.gravity if gravity is None else gravity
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
    """Detector, tracker, identifier, bearings, positioner and pose filter for one camera."""

    def __init__(
        self,
        site: Site,
        camera: CameraModel,
        config: LocalizerConfig | None = None,
        imu: GravityEstimator | None = None,
    ):
        self.site = site
        self.imu = imu
        """Gravity per frame from IMU samples (``--imu``), when there is an IMU."""
        self.camera = camera.on_vehicle()  # rays and poses in the vehicle frame (mount_tilt)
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

    def locate(self, ids: list[int], rays: np.ndarray, gravity: np.ndarray | None = None) -> Pose:
        """The positioner (:func:`ringdot.position.locate`) on one frame's identified rays."""
        c = self.config
        need = max(3, c.min_beacons)
        if len(ids) < need:
            n = len(ids)
            return Pose.invalid(f"{n} named beacon(s), at least {need} needed", c.method, n)
        attitude = c.attitude
        if gravity is not None and self.imu is not None:
            attitude = replace(attitude, gravity_std=self.imu.std)
        return locate(
            self.site.positions(ids),
            rays,
            ids=ids,
            method=c.method,
            refine=c.refine,
            gravity=gravity,
            height_prior=c.height_prior,
            error_model=c.error_model,
            attitude=attitude,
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
        """Beacon ID -> predicted pixel for the beacons that project onto the sensor.

        The camera's attitude: from ``gravity`` when given, else the last estimated tilt, else
        level."""
        pose = self.predicted_pose(t)
        if pose is None:
            return {}
        x, y, z, heading = pose
        tilt = self._history[-1][1].tilt
        world = self.site.positions()
        if gravity is None and tilt is not None:
            rot = rotation_world_from_camera(heading, *tilt)
            rays = (world - np.array([x, y, z])) @ rot  # rows R^T (P - C)
            uv = np.asarray(self.camera.ray_to_pixel(rays), dtype=float)
        else:
            level = tilt_matrix(gravity) if gravity is not None else None
            uv = predict_pixels(self.camera, world, x, y, z, heading, tilt=level)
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
        """Run one frame through every stage; ``gravity`` (camera frame) overrides the IMU's."""
        fd = self.pipeline.process(index, t, image, dropped_before)
        return self.locate_detections(fd, gravity)

    def locate_detections(
        self, fd: FrameDetections, gravity: np.ndarray | None = None
    ) -> FrameResult:
        """The stages after the vision pipeline (naming, rays, positioner, filter) on one frame's
        tracks: what :meth:`process` does once the image is decoded. Another localiser can so
        re-locate the same decoded frames (the demo's run with an IMU)."""
        t = float(fd.t)
        if gravity is None and self.imu is not None:
            gravity = self.imu.gravity_at(t)
        if gravity is not None:
            gravity = self.camera.to_vehicle(gravity)  # camera axes -> the rays' vehicle frame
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
        rays = self.camera.pixel_to_ray(uv) if len(uv) else np.zeros((0, 3))
        az, el = rays_to_bearings(rays, gravity) if len(uv) else (np.zeros(0), np.zeros(0))
        raw = self.locate(ids, rays, gravity)
        pose = self.filter.update(float(t), raw) if self.filter is not None else raw
        if pose is not raw:
            pose = _with_tilt_covariance(pose, raw)
        if self.imu is not None:
            self._teach_imu(float(t), raw, pose)
        if pose.valid and math.isfinite(pose.x) and math.isfinite(pose.heading):
            if pose.z is None and raw.valid:
                pose.z = raw.z
            if pose.tilt is None and raw.valid:
                pose.tilt = raw.tilt
            self._history = (self._history + [(float(t), pose)])[-2:]
        tracks = [named[i].track for i in ids]
        return FrameResult(
            fd.frame, t, fd, ids, tracks, az, el, uv, sorted(renamed), raw, pose, gravity
        )

    def _teach_imu(self, t: float, raw: Pose, pose: Pose) -> None:
        """The IMU learns its alignment from confident full-attitude poses and the vehicle's
        acceleration from the output poses (:mod:`ringdot.localization.gravity`)."""
        assert self.imu is not None
        if raw.valid and raw.tilt is not None and raw.covariance is not None:
            axes = raw.covariance_axes
            if "tilt_x" in axes:
                k = axes.index("tilt_x")
                block = np.asarray(raw.covariance)[k : k + 2, k : k + 2]
                std = math.sqrt(max(float(np.max(np.linalg.eigvalsh(block))), 0.0))
                # the pose's tilt is the vehicle's (rays in the vehicle frame); the IMU is on
                # the camera and learns in camera axes
                self.imu.calibrate(t, self.camera.from_vehicle(up_from_tilt(*raw.tilt)), std)
        if pose.valid:
            self.imu.observe(t, pose.x, pose.y, pose.heading)

    def summary(self) -> dict[str, Any]:
        """The vision pipeline's summary (frames, dropped, tracks, identified IDs, events)."""
        return self.pipeline.summary()


def _with_tilt_covariance(filtered: Pose, raw: Pose) -> Pose:
    """The filter's (x, y, heading) covariance extended by the frame's own tilt block, so a
    filtered pose that carries the frame's tilt also carries its uncertainty."""
    cov, axes = raw.covariance, raw.covariance_axes
    if not (filtered.valid and raw.valid and cov is not None and "tilt_x" in axes):
        return filtered
    if filtered.covariance is None or len(filtered.covariance) != 3:
        return filtered
    out = np.zeros((5, 5))
    out[:3, :3] = filtered.covariance
    k = axes.index("tilt_x")
    out[3:, 3:] = np.asarray(cov)[k : k + 2, k : k + 2]
    return replace(filtered, tilt=raw.tilt, covariance=out)
