"""Angle helpers shared by the positioning methods: wrapping and circular means.

All angles are radians. ``wrap`` maps to the half-open interval [-pi, pi).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angle(s) to [-pi, pi)."""
    if np.ndim(angle):
        w = (np.asarray(angle, dtype=float) + np.pi) % TWO_PI - np.pi
        return np.where(w >= np.pi, w - TWO_PI, w)
    w = (float(angle) + np.pi) % TWO_PI - np.pi
    return w - TWO_PI if w >= np.pi else w


def circular_mean(angles: np.ndarray, axis: int | None = None, weights: np.ndarray | None = None):
    """Mean direction of ``angles`` (atan2 of the summed unit vectors)."""
    a = np.asarray(angles, dtype=float)
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float)
    return np.arctan2(np.sum(w * np.sin(a), axis=axis), np.sum(w * np.cos(a), axis=axis))
