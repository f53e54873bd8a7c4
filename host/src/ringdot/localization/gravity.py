"""Gravity in the camera frame at frame times, from IMU samples (``ringdot run --imu``).

An accelerometer on a vehicle measures the specific force f = R^T (a + g e_z): gravity plus the
vehicle's own acceleration, which tilts the apparent "up" by atan(a / g), about 6 degrees per
m/s^2 of braking; a pose needs the tilt to about 0.1 degree. Three things remove it:

* a complementary filter (Mahony type) on the up vector u in the IMU frame: the gyroscope
  propagates it (du/dt = u x w for a world-fixed vector seen from a rotating body), the measured
  force direction m pulls it back with a rate 1 / ``time_constant`` (w + kp (m x u)), and an
  integral term estimates the gyro bias; force readings whose magnitude is far from g (bumps)
  pull less;
* the vehicle's acceleration in the world, from the localiser's own poses (a quadratic fit over
  the last ``accel_window`` seconds), is subtracted from f before the filter sees it
  (:meth:`GravityEstimator.observe`); that estimate belongs to the middle of the window, so the
  accelerometer corrects the state half a window late and the gyroscope alone carries it to the
  frame time;
* without a gyroscope, the force is only low-passed (``accel_only_time_constant``).

The IMU's up vector and the one the beacons give (a full-attitude pose) differ by a constant in
practice: the IMU's mounting, its accelerometer bias and any error of the lens' principal point
(which looks like a tilt to the rays). :meth:`GravityEstimator.calibrate` learns that difference
from confident full-attitude poses (an exponential mean over ``alignment_time_constant``
seconds), so the IMU's gravity agrees with the beacons and adds its high-rate information.

An IMU that reports its tilt (``tilt_x, tilt_y`` columns) is used as it is, interpolated.
``camera_from_imu`` (camera.yaml ``imu_rotation``) turns the IMU's up vector into the camera
frame; ``time_offset`` is added to the IMU times (t_camera = t_imu + offset).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ringdot.formats.imu import ImuSamples
from ringdot.position.rotation import rotation_world_from_camera, tilt_from_up

STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class GravityConfig:
    """Tuning of :class:`GravityEstimator` (seconds, m/s^2)."""

    time_constant: float = 5.0
    """How slowly the accelerometer corrects the gyro-propagated up vector."""
    accel_only_time_constant: float = 0.5
    """Low-pass time constant of the force direction without a gyroscope."""
    bias_time_constant: float = 8.0
    """Time constant of the gyro-bias integral term."""
    magnitude_gate: float = 0.5
    """Force magnitudes this far from g (m/s^2) pull half as much (bumps, vibration)."""
    accel_window: float = 0.4
    """Seconds of poses fitted for the vehicle's acceleration; 0 disables the removal."""
    max_gap: float = 0.1
    """A frame further than this from every IMU sample gets no gravity."""
    start_s: float = 0.2
    """Seconds of samples averaged for the first state."""
    std: float = math.radians(0.3)
    """Smallest angular std the gravity is trusted with (the weight of the gravity prior in the
    full-attitude refinement); the reported :attr:`GravityEstimator.std` is larger while the IMU
    disagrees with the beacons. 0.3 deg is what the filtered gravity of a MEMS part on a braking,
    turning vehicle holds (:mod:`ringdot.sim.imu` defaults): on the field demo with an exact lens
    and survey, 0.15 deg made the IMU run worse than the beacons alone (0.69 cm against 0.34 cm
    mean), 0.3 deg gives 0.37 cm; with the field's lens and survey errors 1.71 cm against
    1.77 cm."""
    initial_std: float = math.radians(1.0)
    """The std reported before any beacon pose has confirmed the IMU."""
    alignment_time_constant: float = 1.0
    """Time constant of the learned IMU-to-beacons alignment; 0 disables it."""
    alignment_max_std: float = math.radians(0.15)
    """Only poses whose tilt std is below this teach the alignment."""


def up_from_tilt(tilt_x: float, tilt_y: float) -> np.ndarray:
    """World up in the frame of a body with tilt (tilt_x, tilt_y) (trajectory convention)."""
    return rotation_world_from_camera(0.0, tilt_x, tilt_y)[2, :].copy()


class GravityEstimator:
    """Feed frame times in increasing order to :meth:`gravity_at`; optionally tell it the vehicle
    poses with :meth:`observe`. Returns gravity (world down, unit) in the camera frame."""

    def __init__(
        self,
        samples: ImuSamples,
        camera_from_imu: np.ndarray | None = None,
        time_offset: float = 0.0,
        config: GravityConfig | None = None,
        vehicle_poses: bool = False,
    ) -> None:
        self.samples = samples
        self.vehicle_poses = vehicle_poses
        """The localiser will report the vehicle's poses (:meth:`observe`): until it has, only
        the gyroscope carries the state (the vehicle may be accelerating), after the first
        sample's force has set it."""
        self.cfg = config or GravityConfig()
        self.rotation = np.eye(3) if camera_from_imu is None else np.asarray(camera_from_imu, float)
        self.t = samples.t + float(time_offset)
        self._k = 0  # next sample to fold in
        self._up: np.ndarray | None = None
        self._bias = np.zeros(3)
        self._poses: deque[tuple[float, float, float]] = deque()
        self._heading = 0.0
        self.alignment = np.zeros(3)
        """Learned correction (camera frame) added to the IMU's up vector."""
        self._aligned_t: float | None = None
        self._disagreement = self.cfg.initial_std**2  # mean square, radians^2
        if samples.accel is not None:
            # reference magnitude: the median force (units-proof; m/s^2 by the file contract)
            self.g = float(np.median(np.linalg.norm(samples.accel, axis=1)))
            self._scale = self.g / STANDARD_GRAVITY

    # ------------------------------------------------------------------------ vehicle motion
    def observe(self, t: float, x: float, y: float, heading: float) -> None:
        """A vehicle pose (world metres, radians) at camera time ``t`` from the localiser."""
        if not all(math.isfinite(v) for v in (t, x, y, heading)):
            return
        self._poses.append((float(t), float(x), float(y)))
        self._heading = float(heading)
        while self._poses and self._poses[0][0] < t - self.cfg.accel_window:
            self._poses.popleft()

    def vehicle_acceleration(self) -> np.ndarray | None:
        """World (ax, ay, 0) from the recent poses; None until there are enough, zeros when the
        removal is off."""
        w = self.cfg.accel_window
        if w <= 0:
            return np.zeros(3)
        if len(self._poses) < 5:
            return None
        p = np.array(self._poses)
        if p[-1, 0] - p[0, 0] < 0.5 * w:
            return None
        tt = p[:, 0] - p[-1, 0]
        ax = 2.0 * np.polyfit(tt, p[:, 1], 2)[0]
        ay = 2.0 * np.polyfit(tt, p[:, 2], 2)[0]
        return np.array([ax, ay, 0.0])

    def calibrate(self, t: float, up_from_beacons: np.ndarray, tilt_std: float) -> None:
        """Learn the IMU-to-beacons alignment from a full-attitude pose at camera time ``t``
        (its world-up vector in the camera frame and the std of its tilt, radians)."""
        tau = self.cfg.alignment_time_constant
        if tau <= 0 or not tilt_std <= self.cfg.alignment_max_std:
            return
        imu = self._raw_up(t)
        if imu is None:
            return
        dt = 1.0 / 30.0 if self._aligned_t is None else max(0.0, t - self._aligned_t)
        self._aligned_t = t
        beta = 1.0 - math.exp(-dt / tau)
        beacons = np.asarray(up_from_beacons, dtype=float)
        aligned = imu + self.alignment
        miss = float(np.linalg.norm(np.cross(aligned / np.linalg.norm(aligned), beacons)))
        self._disagreement += beta * (miss * miss - self._disagreement)
        self.alignment = self.alignment + beta * (beacons - imu - self.alignment)

    @property
    def std(self) -> float:
        """Angular std (radians) to trust the gravity with now: the configured floor, or the
        recent rms disagreement with the beacons when larger."""
        return max(self.cfg.std, math.sqrt(self._disagreement))

    # ---------------------------------------------------------------------------- filtering
    def _force_without_vehicle(self, f: np.ndarray, a_world: np.ndarray | None) -> np.ndarray:
        if self._up is None or a_world is None or not np.any(a_world):
            return f
        up_cam = self.rotation @ self._up
        tx, ty = tilt_from_up(up_cam / np.linalg.norm(up_cam))
        r_wc = rotation_world_from_camera(self._heading, tx, ty)
        a_imu = self.rotation.T @ (r_wc.T @ a_world)
        return f - self._scale * a_imu

    def _lag(self) -> float:
        """How far the accelerometer-corrected state trails the frame time: the vehicle's
        acceleration is known for the middle of the fitted window, so the force is corrected
        there and the gyroscope alone carries the state over the rest (no gyro: no lag)."""
        if self.samples.gyro is None or self.cfg.accel_window <= 0:
            return 0.0
        return 0.5 * self.cfg.accel_window

    def _advance(self, t: float) -> None:
        """Fold the samples up to ``t`` into the (accelerometer-corrected) state."""
        s, c = self.samples, self.cfg
        assert s.accel is not None
        a_world = self.vehicle_acceleration()
        if a_world is None and not self.vehicle_poses:
            a_world = np.zeros(3)  # nobody reports the motion: the plain complementary filter
        kp = 1.0 / c.time_constant if a_world is not None else 0.0
        ki = 1.0 / (c.time_constant * c.bias_time_constant)
        while self._k < len(self.t) and self.t[self._k] <= t:
            k = self._k
            f = self._force_without_vehicle(s.accel[k], a_world)
            norm = float(np.linalg.norm(f))
            m = f / norm if norm > 0 else None
            if self._up is None:
                self._start()
                continue
            dt = float(self.t[k] - self.t[k - 1]) if k > 0 else 0.0
            weight = 1.0 / (1.0 + ((norm - self.g) / c.magnitude_gate) ** 2)
            u = self._up
            if s.gyro is not None:
                e = np.cross(m, u) if m is not None else np.zeros(3)
                w = s.gyro[k] - self._bias + kp * weight * e
                self._bias -= ki * weight * e * dt
                u = u + np.cross(u, w) * dt
            elif m is not None and a_world is not None:
                alpha = dt / (c.accel_only_time_constant + dt)
                u = u + alpha * weight * (m - u)
            self._up = u / np.linalg.norm(u)
            self._k += 1

    def _start(self) -> None:
        """The first state: the mean force direction over the first ``start_s`` seconds (at rest,
        as a vehicle is when it is switched on)."""
        s = self.samples
        assert s.accel is not None
        first = self.t <= self.t[0] + self.cfg.start_s
        f = np.mean(s.accel[first], axis=0)
        self._up = f / np.linalg.norm(f)
        self._k = max(self._k, 1)

    def _propagate(self, t: float) -> np.ndarray | None:
        """The state carried by the gyroscope alone from where :meth:`_advance` stopped to ``t``."""
        if self._up is None:
            self._start()
        u = self._up.copy()
        gyro = self.samples.gyro
        if gyro is None:
            return u
        k = self._k
        while k < len(self.t) and self.t[k] <= t:
            dt = float(self.t[k] - self.t[k - 1]) if k > 0 else 0.0
            u = u + np.cross(u, gyro[k] - self._bias) * dt
            u /= np.linalg.norm(u)
            k += 1
        if 0 < k < len(self.t):  # the rest of the way to t at the last rate (interpolation)
            u = u + np.cross(u, gyro[k - 1] - self._bias) * (t - float(self.t[k - 1]))
            u /= np.linalg.norm(u)
        return u

    def _raw_up(self, t: float) -> np.ndarray | None:
        """The IMU's own up vector in the camera frame (no alignment), None outside the log."""
        ts = self.t
        if t < ts[0] - self.cfg.max_gap or t > ts[-1] + self.cfg.max_gap:
            return None
        if self.samples.tilt is not None:
            tilt = self.samples.tilt
            tx = float(np.interp(t, ts, tilt[:, 0]))
            ty = float(np.interp(t, ts, tilt[:, 1]))
            up = up_from_tilt(tx, ty)
        else:
            self._advance(t - self._lag())
            up = self._propagate(t)
            if up is None:
                return None
        up_cam = self.rotation @ up
        return up_cam / np.linalg.norm(up_cam)

    def up_at(self, t: float) -> np.ndarray | None:
        """World up (unit) in the camera frame at camera time ``t``, or None outside the log."""
        up = self._raw_up(t)
        if up is None:
            return None
        up = up + self.alignment
        return up / np.linalg.norm(up)

    def gravity_at(self, t: float) -> np.ndarray | None:
        """Gravity direction (world down, unit) in the camera frame at camera time ``t``."""
        up = self.up_at(t)
        return None if up is None else -up


__all__ = ["GravityConfig", "GravityEstimator", "up_from_tilt"]
