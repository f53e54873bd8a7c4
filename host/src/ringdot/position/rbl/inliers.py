"""RBL step 3: the location-dependent inlier test (§7.2.3, eq. 7.21-7.27).

An observation supports a hypothesis (x0, y0, phi) when its angle error eps_i = alpha_i - beta_i +
phi (eq. 7.23) is within the tolerance of eq. 7.25 at the beacon's distance D_i (eq. 7.24); the
hypotheses are ranked by supporter count, then by the mean squared error of eq. 7.27.

Deviation: a beacon closer to the hypothesis than its own width (horizontally) never supports it.
Its azimuth is undefined there and eq. 7.25's tolerance grows to 180 degrees, so it would always
pass; and every inscribed-angle circle of a pair passes through both beacons, so triplets with an
outlier often put the linear estimate exactly on a beacon, which then "supported" it and made the
refinement singular.
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import TWO_PI
from ..error_model import AngularErrorModel


def angle_errors(
    xy: np.ndarray, az: np.ndarray, x: np.ndarray, y: np.ndarray, phi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Errors eps_i = alpha_i - beta_i + phi (eq. 7.23) and horizontal distances D_i (eq. 7.24).

    ``x, y, phi`` broadcast against ``az[..., None, :]``-style shapes; returns arrays (..., N).
    """
    dx = xy[:, 0] - x[..., None]
    dy = xy[:, 1] - y[..., None]
    beta = np.arctan2(dy, dx)
    eps = (az - beta + phi[..., None] + np.pi) % TWO_PI - np.pi
    return eps, np.hypot(dx, dy)


def inlier_tolerance(distance: np.ndarray, model: AngularErrorModel) -> np.ndarray:
    """Inlier tolerance 2(d_alpha_d + d_alpha_c,i), d_alpha_c,i = atan2(W/2, D_i) (eq. 7.25)."""
    return model.tolerance(distance)


def min_support_distance(model: AngularErrorModel) -> float:
    """Metres: beacons nearer than this (horizontally) do not support a hypothesis."""
    return max(model.beacon_width, 0.01)


def supporting(eps: np.ndarray, distance: np.ndarray, model: AngularErrorModel) -> np.ndarray:
    """Eq. 7.26 for errors ``eps`` at horizontal distances ``distance`` (metres); NaN is False."""
    return (np.abs(eps) <= inlier_tolerance(distance, model)) & (
        distance >= min_support_distance(model)
    )


def supporters(
    xs: list[float],
    ys: list[float],
    a: list[float],
    x0: float,
    y0: float,
    phi: float,
    scale: float,
    model: AngularErrorModel,
) -> tuple[list[int], float]:
    """Beacons passing eq. 7.26 at (x0, y0, phi) and their mean squared error (eq. 7.27).

    Plain-float kernel of :func:`angle_errors` + :func:`inlier_tolerance` for one hypothesis;
    ``xs, ys`` are normalised coordinates, ``scale`` turns their distances back into metres.
    """
    atan2, hypot, pi = math.atan2, math.hypot, math.pi
    dad, half_w = model.delta_alpha_d, 0.5 * model.beacon_width
    near = min_support_distance(model)
    sup, e = [], 0.0
    for m in range(len(xs)):
        dx, dy = xs[m] - x0, ys[m] - y0
        eps = (a[m] - atan2(dy, dx) + phi + pi) % TWO_PI - pi
        d = hypot(dx, dy) * scale
        if d >= near and abs(eps) <= 2.0 * (dad + atan2(half_w, d)):
            sup.append(m)
            e += eps * eps
    return sup, (e / len(sup) if sup else math.inf)
