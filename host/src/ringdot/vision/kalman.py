"""Constant-velocity Kalman filter for one blob's image position (dissertation §1.4, §4.2).

State ``[u, v, du/dt, dv/dt]`` (px, px/s); measurement ``[u, v]``. Process noise: piecewise-constant
white acceleration with spectral density ``q`` (px²/s³) per axis; measurement noise ``r`` (px²) per
axis. The time step comes from the frame timestamps, so dropped frames and jitter are handled.

The model matrices are block diagonal with the same 2×2 block for u and v, and both axes start with
the same covariance, so the two axes share one 2×2 covariance ``[[a, b], [b, c]]`` (position
variance, position-velocity covariance, velocity variance) for all time. The filter therefore runs
on plain floats:

    predict: u += dt·du;  a += 2·dt·b + dt²·c + q·dt³/3;  b += dt·c + q·dt²/2;  c += q·dt
    update:  S = a + r;  K = (a/S, b/S);  u += K0·(z − u);  du += K1·(z − u);
             a, b, c = (1 − K0)·a, (1 − K0)·b, c − b²/S
"""

from __future__ import annotations

import numpy as np


class ConstantVelocityKalman:
    """Kalman filter with a constant-velocity motion model in the image plane."""

    __slots__ = ("u", "v", "du", "dv", "a", "b", "c", "q", "r")

    def __init__(
        self, u: float, v: float, *, q: float = 5.0e4, r: float = 0.25, v0_sigma: float = 500.0
    ) -> None:
        self.u, self.v = float(u), float(v)
        self.du = self.dv = 0.0
        self.a, self.b, self.c = float(r), 0.0, float(v0_sigma) ** 2
        self.q = float(q)
        self.r = float(r)

    def predict(self, dt: float) -> np.ndarray:
        """Advance the state by ``dt`` seconds; returns the predicted position (u, v)."""
        if dt > 0:
            q, a, b, c = self.q, self.a, self.b, self.c
            dt2 = dt * dt
            self.u += dt * self.du
            self.v += dt * self.dv
            self.a = a + 2.0 * dt * b + dt2 * c + q * dt2 * dt / 3.0
            self.b = b + dt * c + q * dt2 / 2.0
            self.c = c + q * dt
        return np.array([self.u, self.v])

    def update(self, u: float, v: float) -> None:
        """Correct the state with a measured position."""
        s = self.a + self.r
        k0, k1 = self.a / s, self.b / s
        eu, ev = u - self.u, v - self.v
        self.u += k0 * eu
        self.v += k0 * ev
        self.du += k1 * eu
        self.dv += k1 * ev
        b = self.b
        self.a *= 1.0 - k0
        self.b = b * (1.0 - k0)
        self.c -= b * b / s

    @property
    def x(self) -> np.ndarray:
        """Full state [u, v, du/dt, dv/dt]."""
        return np.array([self.u, self.v, self.du, self.dv])

    @property
    def P(self) -> np.ndarray:
        """Full 4×4 covariance (ordering as ``x``)."""
        a, b, c = self.a, self.b, self.c
        return np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]], dtype=float)

    @property
    def position(self) -> np.ndarray:
        return np.array([self.u, self.v])

    @property
    def velocity(self) -> np.ndarray:
        return np.array([self.du, self.dv])
