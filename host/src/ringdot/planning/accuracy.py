"""Expected error of RBL's level pose at a floor point, from the angular error model.

RBL's refinement (eq. 7.31) is an unweighted least-squares fit of (x, y, phi) to the azimuth
errors eps_i of eq. 7.23, each with the standard deviation of the eq. 7.3 error: the sum of a
uniform +-delta_alpha_d (eq. 7.1) and a uniform +-atan2(W/2, D_i) (eq. 7.2), D_i the horizontal
distance. Linearised at the true pose with Jacobian rows j_i = d eps_i / d(x, y, phi) =
(-dy_i/D_i^2, dx_i/D_i^2, 1), its covariance is the sandwich

    C = A^-1 B A^-1,   A = sum_i j_i j_i^T,   B = sum_i sigma_i^2 j_i j_i^T,

so both A and B are sums over the beacons in view: adding a beacon adds its terms, which is what
makes the planner's greedy search cheap. The expected 2D error is the RMS sqrt(C_xx + C_yy) and
the heading error sqrt(C_phiphi). The geometric dilution (GDOP) is the same 2D RMS for unit
angle noise, divided by the height of the beacons above the camera (unitless).

Collinearity of the beacons in view is the minor-axis standard deviation of their horizontal
positions (from the running sums of x, y and their products).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringdot.position.error_model import AngularErrorModel
from ringdot.position.rbl.inliers import min_support_distance

SINGULAR = 1e-10  # smallest / largest eigenvalue of A below which the pose is not determined


@dataclass
class GeometrySums:
    """Per floor cell: beacons used, A, B (both (G, 3, 3)) and the xy moments of the beacons."""

    count: np.ndarray  # (G,)
    a: np.ndarray  # (G, 3, 3)
    b: np.ndarray  # (G, 3, 3)
    m1: np.ndarray  # (G, 2): sum x, sum y
    m2: np.ndarray  # (G, 3): sum xx, xy, yy

    def __add__(self, other: GeometrySums) -> GeometrySums:
        return GeometrySums(
            self.count + other.count,
            self.a + other.a,
            self.b + other.b,
            self.m1 + other.m1,
            self.m2 + other.m2,
        )

    def take(self, rows: np.ndarray) -> GeometrySums:
        return GeometrySums(
            self.count[rows], self.a[rows], self.b[rows], self.m1[rows], self.m2[rows]
        )


def geometry_sums(
    points: np.ndarray, beacons: np.ndarray, used: np.ndarray, model: AngularErrorModel
) -> GeometrySums:
    """The sums over beacons ``used[g, n]`` seen from floor points (G, >=2)."""
    p = np.asarray(points, dtype=float)
    b = np.asarray(beacons, dtype=float).reshape(-1, 3)
    dx = b[None, :, 0] - p[:, None, 0]
    dy = b[None, :, 1] - p[:, None, 1]
    d2 = dx * dx + dy * dy
    # RBL never lets a beacon within its own width support a hypothesis (rbl/inliers.py)
    w = (np.asarray(used, dtype=bool) & (d2 >= min_support_distance(model) ** 2)).astype(float)
    safe = np.where(w > 0, d2, 1.0)
    j = np.stack([-dy / safe, dx / safe, np.ones_like(dx)], axis=-1)  # (G, N, 3)
    var = model.std(np.sqrt(d2)) ** 2
    jj = j[..., :, None] * j[..., None, :]
    bx = np.broadcast_to(b[None, :, 0], w.shape)
    by = np.broadcast_to(b[None, :, 1], w.shape)
    return GeometrySums(
        count=w.sum(axis=1),
        a=np.einsum("gn,gnij->gij", w, jj),
        b=np.einsum("gn,gnij->gij", w * var, jj),
        m1=np.stack([(w * bx).sum(1), (w * by).sum(1)], axis=1),
        m2=np.stack([(w * bx * bx).sum(1), (w * bx * by).sum(1), (w * by * by).sum(1)], axis=1),
    )


@dataclass
class Accuracy:
    """Per cell: expected 2D RMS error (m), heading RMS error (rad), GDOP, beacons' minor-axis
    spread (m); infinite where the pose is not determined."""

    error_2d: np.ndarray
    heading_error: np.ndarray
    gdop: np.ndarray
    spread: np.ndarray


def accuracy(sums: GeometrySums, height_above: np.ndarray | float) -> Accuracy:
    """Evaluate the sums (see the module doc); ``height_above``: beacons above the camera (m)."""
    g = len(sums.count)
    err = np.full(g, np.inf)
    head = np.full(g, np.inf)
    gdop = np.full(g, np.inf)
    n = np.maximum(sums.count, 1.0)
    mean = sums.m1 / n[:, None]
    cxx = sums.m2[:, 0] / n - mean[:, 0] ** 2
    cxy = sums.m2[:, 1] / n - mean[:, 0] * mean[:, 1]
    cyy = sums.m2[:, 2] / n - mean[:, 1] ** 2
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    minor = np.maximum(tr / 2 - np.sqrt(np.maximum(tr * tr / 4 - det, 0.0)), 0.0)
    spread = np.where(sums.count >= 2, np.sqrt(minor), 0.0)
    ok = sums.count >= 3
    if ok.any():
        a = sums.a[ok]
        eig = np.linalg.eigvalsh(a)
        good = eig[:, 0] > SINGULAR * np.maximum(eig[:, -1], 1e-300)
        rows = np.flatnonzero(ok)[good]
        if rows.size:
            inv = np.linalg.inv(sums.a[rows])
            cov = inv @ sums.b[rows] @ inv
            err[rows] = np.sqrt(np.maximum(cov[:, 0, 0] + cov[:, 1, 1], 0.0))
            head[rows] = np.sqrt(np.maximum(cov[:, 2, 2], 0.0))
            h = np.broadcast_to(np.asarray(height_above, dtype=float), (g,))[rows]
            gdop[rows] = np.sqrt(np.maximum(inv[:, 0, 0] + inv[:, 1, 1], 0.0)) / h
    return Accuracy(err, head, gdop, spread)
