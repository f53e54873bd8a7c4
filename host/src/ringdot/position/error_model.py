"""The angular error model of a beacon observation (dissertation §7.1, eq. 7.1-7.3).

A measured direction is off by two independent, uniformly distributed errors: the centre-detection
error, bounded by a constant ``delta_alpha_d`` (eq. 7.1), and the error of a partly hidden beacon,
bounded by atan2(W/2, D_i) for a beacon of width W at distance D_i (eq. 7.2). RBL's inlier test
uses twice the sum of the bounds (eq. 7.25); the least-squares refinements weight each
observation by the standard deviation of the sum, sqrt((bound_d^2 + bound_c^2) / 3), the standard
deviation of two independent uniform errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_DELTA_ALPHA_D = math.radians(0.4)  # §7.3.1
DEFAULT_BEACON_WIDTH = 0.03  # W of eq. 7.2, metres (§7.3.1)


@dataclass(frozen=True)
class AngularErrorModel:
    """Bounds of eq. 7.1 (``delta_alpha_d``, radians) and eq. 7.2 (``beacon_width`` W, metres)."""

    delta_alpha_d: float = DEFAULT_DELTA_ALPHA_D
    beacon_width: float = DEFAULT_BEACON_WIDTH

    def occlusion_bound(self, distance: np.ndarray | float) -> np.ndarray:
        """Delta alpha_c,i = atan2(W/2, D_i) (eq. 7.2)."""
        return np.arctan2(0.5 * self.beacon_width, distance)

    def tolerance(self, distance: np.ndarray | float) -> np.ndarray:
        """Inlier tolerance 2(Delta alpha_d + Delta alpha_c,i) (eq. 7.25)."""
        return 2.0 * (self.delta_alpha_d + self.occlusion_bound(distance))

    def std(self, distance: np.ndarray | float) -> np.ndarray:
        """Standard deviation (radians) of the error of eq. 7.3 at distance D_i."""
        c = self.occlusion_bound(distance)
        return np.sqrt((self.delta_alpha_d**2 + c * c) / 3.0)
