"""Constant-velocity pose filter for runs: x, y (and z) with velocity, heading with turn rate.

Two linear Kalman filters share the time base: position state (x, y, vx, vy) and heading state
(phi, omega); heading innovations are wrapped to [-pi, pi) so a turn through +-180 deg is smooth.
Invalid poses (or frames rejected by the innovation gate) only predict; after ``max_gap`` seconds
without an accepted measurement the filter resets and reports invalid poses until a measurement
arrives. z, when present, is smoothed exponentially.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .angles import wrap
from .pose import Pose


@dataclass
class FilterConfig:
    """Noise model (SI units)."""

    accel_std: float = 1.0  # m/s^2 white acceleration
    turn_accel_std: float = 2.0  # rad/s^2
    position_std: float = 0.03  # m, measurement
    heading_std: float = math.radians(1.0)  # rad, measurement
    gate_sigma: float = 6.0  # innovations beyond this many sigma are rejected
    max_gap: float = 1.0  # s without accepted measurements before a reset
    max_rejects: int = 5  # consecutive gated measurements before re-initialising on the new ones
    z_alpha: float = 0.3  # exponential smoothing of z


class PoseFilter:
    """Feed ``update(t, pose)`` per frame; returns the filtered pose (method gets ``+filter``)."""

    def __init__(self, config: FilterConfig | None = None) -> None:
        self.cfg = config or FilterConfig()
        self.t: float | None = None
        self.last_fix: float | None = None
        self.rejects = 0

    def _init(self, t: float, pose: Pose) -> None:
        c = self.cfg
        self.xp = np.array([pose.x, pose.y, 0.0, 0.0])
        self.pp = np.diag([c.position_std**2, c.position_std**2, 4.0, 4.0])
        self.xh = np.array([pose.heading, 0.0])
        self.ph = np.diag([c.heading_std**2, 4.0])
        self.z = pose.z
        self.t = t
        self.last_fix = t
        self.rejects = 0

    def _predict(self, dt: float) -> None:
        c = self.cfg
        f = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
        g = np.array([[0.5 * dt * dt, 0], [0, 0.5 * dt * dt], [dt, 0], [0, dt]])
        self.xp = f @ self.xp
        self.pp = f @ self.pp @ f.T + (c.accel_std**2) * (g @ g.T)
        fh = np.array([[1, dt], [0, 1]], dtype=float)
        gh = np.array([[0.5 * dt * dt], [dt]])
        self.xh = fh @ self.xh
        self.xh[0] = wrap(self.xh[0])
        self.ph = fh @ self.ph @ fh.T + (c.turn_accel_std**2) * (gh @ gh.T)

    def _output(self, template: Pose, valid: bool, reason: str = "") -> Pose:
        if not valid:
            out = Pose.invalid(reason, template.method + "+filter")
            out.outliers = template.outliers
            return out
        return replace(
            template,
            x=float(self.xp[0]),
            y=float(self.xp[1]),
            z=self.z,
            heading=float(wrap(self.xh[0])),
            valid=True,
            reason=reason,
            method=template.method + "+filter",
            covariance=self.covariance(),  # the filter's own, not the measurement's
        )

    def covariance(self) -> np.ndarray:
        """Covariance (3, 3) of the filtered (x, y, heading); position and heading are two
        independent filters."""
        cov = np.zeros((3, 3))
        cov[:2, :2] = self.pp[:2, :2]
        cov[2, 2] = self.ph[0, 0]
        return cov

    def update(self, t: float, pose: Pose) -> Pose:
        """Fold in the pose measured at time ``t`` (seconds) and return the filtered pose."""
        c = self.cfg
        have = (
            pose.valid
            and math.isfinite(pose.x)
            and math.isfinite(pose.y)
            and math.isfinite(pose.heading)
        )
        if self.t is None:
            if not have:
                return self._output(pose, False, pose.reason or "no pose yet")
            self._init(t, pose)
            return self._output(pose, True)
        dt = t - self.t
        if not math.isfinite(dt) or dt < 0:
            dt = 0.0
        self._predict(dt)
        self.t = t
        if have:
            hp = np.eye(2, 4)
            innov = np.array([pose.x, pose.y]) - hp @ self.xp
            s = hp @ self.pp @ hp.T + np.eye(2) * c.position_std**2
            d2 = float(innov @ np.linalg.solve(s, innov))
            ih = float(wrap(pose.heading - self.xh[0]))
            sh = self.ph[0, 0] + c.heading_std**2
            if d2 <= c.gate_sigma**2 and ih * ih <= (c.gate_sigma**2) * sh:
                k = self.pp @ hp.T @ np.linalg.inv(s)
                self.xp = self.xp + k @ innov
                self.pp = (np.eye(4) - k @ hp) @ self.pp
                kh = self.ph[:, 0] / sh
                self.xh = self.xh + kh * ih
                self.xh[0] = wrap(self.xh[0])
                self.ph = self.ph - np.outer(kh, self.ph[0, :])
                if pose.z is not None and math.isfinite(pose.z):
                    self.z = (
                        pose.z if self.z is None else (1 - c.z_alpha) * self.z + c.z_alpha * pose.z
                    )
                self.last_fix = t
                self.rejects = 0
                return self._output(pose, True)
            self.rejects += 1
            if self.rejects >= c.max_rejects:
                self._init(t, pose)
                return self._output(pose, True, "filter re-initialised")
        if self.last_fix is not None and t - self.last_fix > c.max_gap:
            self.t = None
            return self._output(pose, False, pose.reason or "no measurement for too long")
        return self._output(pose, True, "predicted")


def filter_poses(
    times: list[float], poses: list[Pose], config: FilterConfig | None = None
) -> list[Pose]:
    """Run :class:`PoseFilter` over a sequence."""
    f = PoseFilter(config)
    return [f.update(t, p) for t, p in zip(times, poses, strict=True)]
