"""RBL step 2: a linear position estimate and a heading per beacon triplet (§7.2.2, eq. 7.7-7.20).

Two kernels of the same computation: :func:`initial_estimates` for every triplet of every frame at
once (numpy), :func:`linear_triplet` for one triplet in plain floats (the single-frame loop, where
numpy's per-call overhead would dominate). Coordinates are normalised (see
:class:`~ringdot.position.rbl.normalise.Normaliser`) so the degeneracy thresholds are scale-free.
"""

from __future__ import annotations

import math

import numpy as np


def initial_estimates(
    xy: np.ndarray,
    az: np.ndarray,
    triplets: np.ndarray,
    sin_eps: float = 1e-6,
    det_eps: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Linear position (eq. 7.13-7.18) and heading (eq. 7.19-7.20) of every triplet in every frame.

    ``xy`` (N, 2) beacon positions (ideally centred and scaled), ``az`` (F, N) azimuths (NaN =
    missing), ``triplets`` (T, 3). Returns ``x0, y0, phi`` (F, T) and ``ok`` (F, T): False where the
    triplet is degenerate (missing angle, all on a line with the camera, or on one circle with it).

    Pair p of a triplet is (p, p+1 mod 3); row m of eq. 7.15/7.16 is eq. 7.13 for
    (i, j, k) = (m, m+1, m+2), which uses pairs m (i, j), m+1 (j, k) and m+2 (k, i).
    """
    X = [xy[triplets[:, m], 0] for m in range(3)]  # (T,) each
    Y = [xy[triplets[:, m], 1] for m in range(3)]
    A = [az[:, triplets[:, m]] for m in range(3)]  # (F, T) each
    # per pair (i, j) = (m, m+1): alpha_ij = alpha_j - alpha_i (eq. 7.8), xi, nu, omega
    nx = (1, 2, 0)
    xi = [X[m] - X[nx[m]] for m in range(3)]
    nu = [Y[m] - Y[nx[m]] for m in range(3)]
    om = [X[m] * Y[nx[m]] - X[nx[m]] * Y[m] for m in range(3)]
    s, cot, bad = [], [], []
    for m in range(3):
        d = A[nx[m]] - A[m]
        sm = np.sin(d)
        b = np.abs(sm) < sin_eps  # pair on one line with the camera (sin alpha_ij = 0)
        s.append(sm)
        bad.append(b)
        cot.append(np.cos(d) / np.where(b, 1.0, sm))

    def row(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, q, r = m, nx[m], nx[nx[m]]  # pairs (i, j), (j, k), (k, i)
        ax = -xi[r] + nu[p] * cot[p] - nu[q] * cot[q]
        ay = -nu[r] - xi[p] * cot[p] + xi[q] * cot[q]
        rb = -X[q] * xi[r] - Y[q] * nu[r] - om[p] * cot[p] + om[q] * cot[q]
        return ax, ay, rb

    # common case, no pair on a line with the camera: any two rows (eq. 7.17)
    a11, a12, b1 = row(0)
    a21, a22, b2 = row(1)
    anybad = bad[0] | bad[1] | bad[2]
    if np.any(anybad):
        # Rows are differences of eq. 7.11 for the three pairs, so they sum to zero identically
        # and the least-squares solution of the usable rows equals the solution of any two. A row
        # is usable when neither of its pairs is on a line with the camera; such a pair gives its
        # line equation eq. 7.18 (x0 nu_ij - y0 xi_ij = -omega_ij) instead. Solved through the
        # 2x2 normal equations, which covers every case at once.
        m11 = m12 = m22 = v1 = v2 = 0.0
        for m in range(3):
            ax, ay, rb = row(m)
            use = ~bad[m] & ~bad[nx[m]]
            ax, ay, rb = np.where(use, ax, 0.0), np.where(use, ay, 0.0), np.where(use, rb, 0.0)
            lin = bad[m].astype(float)
            m11 = m11 + ax * ax + lin * nu[m] * nu[m]
            m12 = m12 + ax * ay - lin * nu[m] * xi[m]
            m22 = m22 + ay * ay + lin * xi[m] * xi[m]
            v1 = v1 + ax * rb - lin * nu[m] * om[m]
            v2 = v2 + ay * rb + lin * xi[m] * om[m]
        nbad = bad[0].astype(int) + bad[1] + bad[2]
        # the normal matrix has the squared determinant: compare like with like
        a11, a12, b1 = (
            np.where(anybad, m11, a11),
            np.where(anybad, m12, a12),
            np.where(anybad, v1, b1),
        )
        a21, a22, b2 = (
            np.where(anybad, m12, a21),
            np.where(anybad, m22, a22),
            np.where(anybad, v2, b2),
        )
        eps_rel = np.where(anybad, det_eps, math.sqrt(det_eps))
        okbad = nbad <= 1
    else:
        eps_rel = math.sqrt(det_eps)
        okbad = True
    det = a11 * a22 - a12 * a21
    # relative determinant: ~0 when the camera is on the circle through the three beacons
    ok = (
        okbad & (np.abs(det) > eps_rel * (np.abs(a11 * a22) + np.abs(a12 * a21))) & np.isfinite(det)
    )
    safe = np.where(ok, det, 1.0)
    x0 = (b1 * a22 - a12 * b2) / safe  # eq. 7.17 (Cramer's rule)
    y0 = (a11 * b2 - a21 * b1) / safe
    # heading from the three beacons (eq. 7.19-7.20, averaged as unit vectors)
    sx = sy = 0.0
    for m in range(3):
        dphi = np.arctan2(Y[m] - y0, X[m] - x0) - A[m]
        sx = sx + np.cos(dphi)
        sy = sy + np.sin(dphi)
    phi = np.arctan2(sy, sx)
    ok = ok & np.isfinite(x0) & np.isfinite(y0)
    return x0, y0, phi, ok


def linear_triplet(
    xs: list[float],
    ys: list[float],
    a: list[float],
    tri: tuple[int, int, int],
    sin_eps: float,
    det_eps: float,
) -> tuple[float, float, float] | None:
    """Scalar :func:`initial_estimates` for one triplet (eq. 7.13-7.20); None if degenerate."""
    X = (xs[tri[0]], xs[tri[1]], xs[tri[2]])
    Y = (ys[tri[0]], ys[tri[1]], ys[tri[2]])
    A = (a[tri[0]], a[tri[1]], a[tri[2]])
    nx = (1, 2, 0)
    xi = [X[m] - X[nx[m]] for m in range(3)]
    nu = [Y[m] - Y[nx[m]] for m in range(3)]
    om = [X[m] * Y[nx[m]] - X[nx[m]] * Y[m] for m in range(3)]
    cot, bad = [0.0, 0.0, 0.0], [False, False, False]
    for m in range(3):
        d = A[nx[m]] - A[m]
        sm = math.sin(d)
        if abs(sm) < sin_eps:
            bad[m] = True
        else:
            cot[m] = math.cos(d) / sm
    nbad = bad[0] + bad[1] + bad[2]
    if nbad > 1:
        return None  # all three on a line with the camera
    rows = []
    for m in range(3):
        p, q, r = m, nx[m], nx[nx[m]]
        if bad[p] or bad[q]:
            continue
        rows.append(
            (
                -xi[r] + nu[p] * cot[p] - nu[q] * cot[q],
                -nu[r] - xi[p] * cot[p] + xi[q] * cot[q],
                -X[q] * xi[r] - Y[q] * nu[r] - om[p] * cot[p] + om[q] * cot[q],
            )
        )
        if len(rows) == 2:
            break
    if nbad == 1:
        b = bad.index(True)
        rows = rows[:1] + [(nu[b], -xi[b], -om[b])]  # eq. 7.18
    (a11, a12, b1), (a21, a22, b2) = rows
    det = a11 * a22 - a12 * a21
    if not abs(det) > math.sqrt(det_eps) * (abs(a11 * a22) + abs(a12 * a21)):
        return None  # camera on the circle through the triplet
    x0 = (b1 * a22 - a12 * b2) / det
    y0 = (a11 * b2 - a21 * b1) / det
    sx = sy = 0.0
    for m in range(3):
        dphi = math.atan2(Y[m] - y0, X[m] - x0) - A[m]
        sx += math.cos(dphi)
        sy += math.sin(dphi)
    return x0, y0, math.atan2(sy, sx)
