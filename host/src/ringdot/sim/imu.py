"""A simulated IMU on the camera: accelerometer and gyroscope samples from a trajectory.

The IMU's axes are the camera's turned by ``camera_from_imu`` (camera.yaml ``imu_rotation``,
identity by default). From the trajectory's position, heading and tilt (R_world_from_camera =
Rz(heading) Rx(tilt_x) Ry(tilt_y), :mod:`ringdot.sim.trajectory`), sampled at ``rate``:

* specific force f = R_imu^T (a + g e_z), a the second derivative of the position (central
  differences, then a short Gaussian smoothing: the trajectory is piecewise linear);
* angular rate w = vee(R_k^T R_k+1) / dt in the IMU frame;
* then each gets a constant bias (random direction, the given magnitude), white noise, a
  first-order low-pass of time constant ``lag_s`` (the sensor's bandwidth) and finally the time
  stamps are late by ``delay_s`` (what ``--imu-offset`` corrects).

Written with :func:`ringdot.formats.imu.write_imu` (``t,ax,ay,az,gx,gy,gz``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ringdot.formats.imu import ImuSamples
from ringdot.sim.trajectory import Trajectory, rotation_world_from_camera

STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class ImuNoise:
    """Error model of the simulated IMU (SI units); the defaults are a good MEMS part after its
    start-up gyro calibration."""

    rate: float = 200.0  # Hz
    accel_noise: float = 0.02  # m/s^2 rms per sample
    gyro_noise: float = 0.002  # rad/s rms per sample
    accel_bias: float = 0.02  # m/s^2
    gyro_bias: float = 0.001  # rad/s
    lag_s: float = 0.005  # first-order low-pass time constant
    delay_s: float = 0.0  # time stamps late by this much
    seed: int = 0


def _smooth(x: np.ndarray, sigma_samples: float) -> np.ndarray:
    if sigma_samples <= 0:
        return x
    half = int(math.ceil(3 * sigma_samples))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma_samples) ** 2)
    k /= k.sum()
    pad = np.pad(x, ((half, half), (0, 0)), mode="edge")
    return np.stack([np.convolve(pad[:, j], k, mode="valid") for j in range(x.shape[1])], axis=1)


def _lowpass(x: np.ndarray, dt: float, tau: float) -> np.ndarray:
    if tau <= 0:
        return x
    alpha = dt / (tau + dt)
    out = np.empty_like(x)
    acc = x[0].copy()
    for k in range(len(x)):
        acc += alpha * (x[k] - acc)
        out[k] = acc
    return out


def _vee_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a 3x3 rotation (small or not)."""
    c = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    angle = math.acos(c)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-9:
        return 0.5 * w
    return angle / (2.0 * math.sin(angle)) * w


def _random_direction(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def simulate_imu(
    trajectory: Trajectory,
    noise: ImuNoise | None = None,
    camera_from_imu: np.ndarray | None = None,
    t_start: float | None = None,
    t_end: float | None = None,
) -> ImuSamples:
    """IMU samples (accelerometer + gyroscope) along ``trajectory`` (see the module doc)."""
    nz = noise or ImuNoise()
    if not nz.rate > 0:
        raise ValueError("IMU rate: expected a positive number of samples per second")
    rng = np.random.default_rng(nz.seed)
    t0 = float(trajectory.t[0]) if t_start is None else float(t_start)
    t1 = float(trajectory.t[-1]) if t_end is None else float(t_end)
    dt = 1.0 / nz.rate
    t = t0 + dt * np.arange(int(math.floor((t1 - t0) / dt)) + 1)
    xyz, heading, tilt = trajectory.sample(t)
    tilt = np.zeros((len(t), 2)) if tilt is None else tilt
    r_ci = np.eye(3) if camera_from_imu is None else np.asarray(camera_from_imu, dtype=float)
    rots = np.array(
        [
            rotation_world_from_camera(h, tx, ty) @ r_ci
            for h, (tx, ty) in zip(heading, tilt, strict=True)
        ]
    )
    acc = np.gradient(np.gradient(xyz, dt, axis=0), dt, axis=0)
    acc = _smooth(acc, 0.02 / dt)
    force = acc + np.array([0.0, 0.0, STANDARD_GRAVITY])
    f_imu = np.einsum("nji,nj->ni", rots, force)  # R^T f
    w = np.zeros((len(t), 3))
    for k in range(len(t) - 1):
        w[k] = _vee_log(rots[k].T @ rots[k + 1]) / dt
    if len(t) > 1:
        w[-1] = w[-2]
    f_imu += nz.accel_bias * _random_direction(rng)
    w += nz.gyro_bias * _random_direction(rng)
    f_imu += nz.accel_noise * rng.standard_normal(f_imu.shape)
    w += nz.gyro_noise * rng.standard_normal(w.shape)
    f_imu = _lowpass(f_imu, dt, nz.lag_s)
    w = _lowpass(w, dt, nz.lag_s)
    return ImuSamples(t=t + nz.delay_s, accel=f_imu, gyro=w)


__all__ = ["ImuNoise", "simulate_imu"]
