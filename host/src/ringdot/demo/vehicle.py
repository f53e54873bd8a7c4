"""A vehicle driving a path: speed profile with acceleration limits, and the pitch and roll its
suspension gives the camera (the ``field`` scenario's trajectory).

:func:`drive` takes a path's geometry (a :class:`~ringdot.sim.trajectory.Trajectory` whose time
is arc length, as :class:`~ringdot.sim.trajectory.PathBuilder` at 1 m/s gives it), a list of
speed limits per stretch, and stops; it returns a trajectory in real time with

* a trapezoidal speed profile: forward pass limited by ``accel``, backward pass by ``decel``;
* pitch from the longitudinal acceleration (nose down when braking) and roll from the lateral
  (centripetal) one, ``tilt_per_accel`` radians per m/s^2, through a first-order suspension lag;
* a short damped pitch oscillation at every floor joint (every ``joint_spacing`` metres);
* tilt clipped to ``max_tilt``.

The camera's x axis points forward (heading = direction of travel), so pitch is ``tilt_y``
(positive: camera up axis leaning forward) and roll ``tilt_x`` (positive: leaning right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ringdot.sim.trajectory import Trajectory


@dataclass(frozen=True)
class Suspension:
    """How the body tilts (radians, seconds, metres)."""

    tilt_per_accel: float = math.radians(1.2)  # per m/s^2
    lag_s: float = 0.15
    joint_spacing: float = 6.0
    joint_pitch: float = math.radians(0.35)
    joint_decay_s: float = 0.25
    joint_freq_hz: float = 2.5
    max_tilt: float = math.radians(1.5)


def _profile(s: np.ndarray, vmax: np.ndarray, accel: float, decel: float) -> np.ndarray:
    """Speeds at arc lengths ``s`` under the limits (starts and ends at rest)."""
    v = np.minimum(vmax, np.inf)
    v[0] = v[-1] = 0.0
    ds = np.diff(s)
    for k in range(1, len(s)):
        v[k] = min(v[k], math.sqrt(v[k - 1] ** 2 + 2 * accel * ds[k - 1]))
    for k in range(len(s) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2 * decel * ds[k]))
    return v


def drive(
    geometry: Trajectory,
    legs: list[tuple[float, float]],
    stops: dict[int, float] | None = None,
    accel: float = 0.8,
    decel: float = 1.0,
    suspension: Suspension | None = None,
    dt: float = 0.01,
    start_pause: float = 0.0,
) -> Trajectory:
    """Real-time trajectory along ``geometry`` (its ``t`` is arc length in metres).

    ``legs``: (length m, speed limit m/s) in order; the vehicle stops at the end of leg ``k`` for
    ``stops[k]`` seconds (and always at the start and the end); it waits ``start_pause``
    seconds before it sets off.
    """
    sus = suspension or Suspension()
    stops = stops or {}
    total = float(geometry.t[-1])
    ends = np.cumsum([length for length, _ in legs])
    if abs(ends[-1] - total) > 0.05:
        raise ValueError(f"legs add up to {ends[-1]:.2f} m, the path is {total:.2f} m")
    # drive each stretch between stops separately (each starts and ends at rest)
    cuts = [0.0] + [float(ends[k]) for k in sorted(stops) if k < len(legs) - 1] + [total]
    times: list[np.ndarray] = [np.array([0.0])]
    arcs: list[np.ndarray] = [np.array([0.0])]
    t_now = float(start_pause)
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        s = np.linspace(a, b, max(3, int(math.ceil((b - a) / 0.005)) + 1))
        leg_of = np.searchsorted(ends, s - 1e-9).clip(0, len(legs) - 1)
        vmax = np.array([legs[k][1] for k in leg_of])
        v = _profile(s, vmax, accel, decel)
        vm = 0.5 * (v[1:] + v[:-1])
        seg_t = np.concatenate([[0.0], np.cumsum(np.diff(s) / np.maximum(vm, 1e-6))])
        times.append(t_now + seg_t)
        arcs.append(s)
        t_now += seg_t[-1]
        k = int(np.searchsorted(ends, b - 1e-6))
        if b < total and k in stops:
            times.append(np.array([t_now + stops[k]]))
            arcs.append(np.array([b]))
            t_now += stops[k]
    t_all = np.concatenate(times)
    s_all = np.concatenate(arcs)
    keep = np.concatenate([[True], np.diff(t_all) > 1e-9])
    t_all, s_all = t_all[keep], s_all[keep]
    t = np.arange(0.0, t_all[-1] + 1e-9, dt)
    s = np.interp(t, t_all, s_all)
    xyz, heading, _ = geometry.sample(s)
    v = np.gradient(s, dt)
    a_long = np.gradient(v, dt)
    a_lat = v * np.gradient(heading, dt)
    pitch = sus.tilt_per_accel * -a_long  # braking (a < 0) leans the camera forward: tilt_y > 0
    roll = sus.tilt_per_accel * a_lat  # a left turn rolls the body to the right: tilt_x > 0
    alpha = dt / (sus.lag_s + dt)
    for arr in (pitch, roll):
        for k in range(1, len(arr)):
            arr[k] = arr[k - 1] + alpha * (arr[k] - arr[k - 1])
    if sus.joint_spacing > 0:
        for joint in np.arange(sus.joint_spacing, s[-1], sus.joint_spacing):
            k = int(np.searchsorted(s, joint))
            if k >= len(t):
                continue
            tau = t[k:] - t[k]
            pitch[k:] += (
                sus.joint_pitch
                * np.exp(-tau / sus.joint_decay_s)
                * np.sin(2 * math.pi * sus.joint_freq_hz * tau)
            )
    tilt = np.clip(np.column_stack([roll, pitch]), -sus.max_tilt, sus.max_tilt)
    return Trajectory(t=t, xyz=xyz, heading=heading, tilt=tilt)


__all__ = ["Suspension", "drive"]
