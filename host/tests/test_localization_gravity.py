"""Gravity from IMU samples (localization/gravity.py) on the simulated IMU (sim/imu.py) of the
field scenario's drive: accelerations up to 1 m/s^2, 2 m/s, turns, pitch and roll up to 1.5 deg."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.demo.scenario import field_path
from ringdot.formats.imu import ImuSamples
from ringdot.localization.gravity import GravityConfig, GravityEstimator, up_from_tilt
from ringdot.position.rotation import rotation_world_from_camera
from ringdot.sim.imu import ImuNoise, simulate_imu

PATH = field_path()
FRAMES = np.arange(0.0, PATH.t[-1], 1 / 30)


def _errors_deg(est: GravityEstimator, observe: bool = True) -> np.ndarray:
    out = []
    for t in FRAMES:
        pose = PATH.pose_at(t)
        if observe:
            est.observe(t, pose.position[0], pose.position[1], pose.heading)
        g = est.gravity_at(t)
        out.append(math.degrees(math.acos(min(1.0, float(g @ pose.gravity_in_camera)))))
    return np.array(out)


@pytest.fixture(scope="module")
def samples() -> ImuSamples:
    return simulate_imu(PATH, ImuNoise(seed=3))


def test_simulated_imu_measures_the_drive(samples):
    """At rest the force is g along the camera's up; the gyro integrates to the heading change."""
    assert samples.accel is not None and samples.gyro is not None
    still = samples.t < 1.5
    up = np.array([up_from_tilt(0.0, 0.0)])
    f = samples.accel[still]
    assert np.allclose(np.linalg.norm(f, axis=1), 9.80665, atol=0.1)
    assert np.allclose(f / np.linalg.norm(f, axis=1)[:, None], up, atol=0.01)
    turned = np.sum(samples.gyro[:, 2]) / 200.0
    assert turned == pytest.approx(PATH.heading[-1] - PATH.heading[0], abs=0.05)
    # braking and turning really tilt the raw force direction by degrees
    raw = np.degrees(np.arccos(np.clip(f[:, 2] / np.linalg.norm(f, axis=1), -1, 1)))
    all_f = samples.accel
    tilt = np.degrees(np.arccos(np.clip(all_f[:, 2] / np.linalg.norm(all_f, axis=1), -1, 1)))
    assert raw.max() < 0.5 and tilt.max() > 3.0


def test_vehicle_acceleration_removed_leaves_a_fraction_of_a_degree(samples):
    plain = _errors_deg(GravityEstimator(samples, config=GravityConfig(accel_window=0.0)), False)
    removed = _errors_deg(GravityEstimator(samples, vehicle_poses=True))
    assert plain.mean() > 0.8  # the accelerometer alone follows the braking and the turns
    assert removed.mean() < 0.3 and removed.max() < 0.5
    assert removed.mean() < plain.mean() / 5


def test_alignment_learned_from_the_beacons_removes_the_constant_error(samples):
    """A mounting error of 0.5 deg (and the accelerometer bias) disappears once full-attitude
    poses (here: the true tilt with a small noise) have taught the alignment."""
    mount = rotation_world_from_camera(0.0, math.radians(0.5), 0.0)
    est = GravityEstimator(samples, camera_from_imu=mount, vehicle_poses=True)
    rng = np.random.default_rng(1)
    errs = []
    for t in FRAMES:
        pose = PATH.pose_at(t)
        est.observe(t, pose.position[0], pose.position[1], pose.heading)
        g = est.gravity_at(t)
        errs.append(math.degrees(math.acos(min(1.0, float(g @ pose.gravity_in_camera)))))
        tx, ty = pose.tilt
        est.calibrate(t, up_from_tilt(tx + rng.normal(0, 5e-4), ty), math.radians(0.05))
    errs = np.array(errs)
    assert errs[:10].mean() > 0.4  # before: the mount error
    assert errs[len(errs) // 2 :].mean() < 0.15
    # the disagreement with the beacons fell below the configured floor (from 1 deg at the start)
    assert est.std == est.cfg.std


def test_imu_rotation_and_time_offset_are_applied():
    """An IMU mounted turned by 90 deg about the optical axis, with time stamps 40 ms late:
    given the rotation and the offset it gives the same gravity as one on the camera axes."""
    turn = rotation_world_from_camera(math.pi / 2)
    noise = ImuNoise(accel_noise=0, gyro_noise=0, accel_bias=0, gyro_bias=0, lag_s=0)
    ref = GravityEstimator(simulate_imu(PATH, noise), vehicle_poses=True)
    late = simulate_imu(PATH, ImuNoise(**{**noise.__dict__, "delay_s": 0.04}), camera_from_imu=turn)
    est = GravityEstimator(late, camera_from_imu=turn, time_offset=-0.04, vehicle_poses=True)
    wrong = GravityEstimator(late, vehicle_poses=True)
    a, b, c = _errors_deg(ref), _errors_deg(est), _errors_deg(wrong)
    assert abs(a.mean() - b.mean()) < 0.02
    assert c.mean() > 1.0  # the IMU's x/y tilts swapped without the rotation


def test_tilt_columns_are_interpolated():
    t = np.array([0.0, 1.0])
    est = GravityEstimator(ImuSamples(t=t, tilt=np.array([[0.0, 0.0], [0.02, -0.04]])))
    up = est.up_at(0.5)
    np.testing.assert_allclose(up, up_from_tilt(0.01, -0.02), atol=1e-12)
    assert est.gravity_at(5.0) is None  # far outside the log: no gravity


def test_the_localiser_teaches_the_imu_in_camera_axes_with_a_mount_tilt():
    """The camera sits 0.5 deg tilted on a level vehicle (camera.yaml mount_tilt) and carries the
    IMU. The localiser's poses are the vehicle's (level); the IMU must learn its alignment in its
    own (camera) axes, so the gravity the localiser then uses is the vehicle's down. Learning the
    vehicle-frame tilt against the camera-frame IMU applied the mount twice (0.5 deg off)."""
    from dataclasses import replace

    from ringdot.camera import equidistant
    from ringdot.formats.site import site_from_dict
    from ringdot.localization.localizer import Localizer
    from ringdot.position.pose import Pose

    camera = replace(equidistant(640, 512, 185.0), mount_tilt=(math.radians(0.5), 0.0))
    up_camera = camera.mount_rotation.T @ np.array([0.0, 0.0, 1.0])  # the level vehicle's up
    t = np.arange(0.0, 6.0, 0.005)
    samples = ImuSamples(t=t, accel=np.tile(9.80665 * up_camera, (len(t), 1)),
                         gyro=np.zeros((len(t), 3)))  # fmt: skip
    est = GravityEstimator(samples, vehicle_poses=True)
    site = site_from_dict({"beacons": [{"id": 1, "position": [0.0, 0.0, 5.0]}]})
    loc = Localizer(site, camera, imu=est)
    cov = np.diag([1e-4, 1e-4, 1e-6, math.radians(0.02) ** 2, math.radians(0.02) ** 2])
    for k in range(150):
        tk = 0.5 + k / 30.0
        est.gravity_at(tk)
        level = Pose(x=0.0, y=0.0, z=0.4, heading=0.0, tilt=(0.0, 0.0), covariance=cov)
        loc._teach_imu(tk, level, level)
    down = loc.camera.to_vehicle(est.gravity_at(5.6))
    miss = math.degrees(math.acos(min(1.0, float(-down[2] / np.linalg.norm(down)))))
    assert miss < 0.05, miss
