"""Constant-velocity Kalman filter for one blob's image position (dissertation §1.4, §4.2).

State ``x = [u, v, du/dt, dv/dt]`` (px, px/s); measurement ``z = [u, v]``. The process noise is the usual
piecewise-constant white acceleration model with spectral density ``q`` (px²/s³); the measurement noise is
``r`` (px²) per axis. The time step comes from the frame timestamps, so dropped frames and jitter are handled.
"""

from __future__ import annotations

import numpy as np

_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


class ConstantVelocityKalman:
    """Kalman filter with a constant-velocity motion model in the image plane."""

    def __init__(
        self, u: float, v: float, *, q: float = 5.0e4, r: float = 0.25, v0_sigma: float = 500.0
    ) -> None:
        self.x = np.array([u, v, 0.0, 0.0])
        self.P = np.diag([r, r, v0_sigma**2, v0_sigma**2])
        self.q = float(q)
        self.r = float(r)

    def predict(self, dt: float) -> np.ndarray:
        """Advance the state by ``dt`` seconds; returns the predicted position (u, v)."""
        if dt > 0:
            F = np.eye(4)
            F[0, 2] = F[1, 3] = dt
            dt2, dt3 = dt * dt, dt * dt * dt
            qb = self.q * np.array([[dt3 / 3.0, dt2 / 2.0], [dt2 / 2.0, dt]])
            Q = np.zeros((4, 4))
            Q[np.ix_([0, 2], [0, 2])] = qb
            Q[np.ix_([1, 3], [1, 3])] = qb
            self.x = F @ self.x
            self.P = F @ self.P @ F.T + Q
        return self.x[:2].copy()

    def update(self, u: float, v: float) -> None:
        """Correct the state with a measured position."""
        z = np.array([u, v])
        y = z - _H @ self.x
        S = _H @ self.P @ _H.T + self.r * np.eye(2)
        K = self.P @ _H.T @ np.linalg.inv(S)
        self.x = self.x + K @ y
        self.P = (np.eye(4) - K @ _H) @ self.P

    @property
    def position(self) -> np.ndarray:
        return self.x[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[2:].copy()
