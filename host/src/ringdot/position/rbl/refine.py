"""RBL step 6: refinement over the supporters (§7.2.4, eq. 7.28-7.33) and its precision check.

The default minimises sum_i eps_i(x, y, phi)^2 (eq. 7.30-7.31) by Levenberg-Marquardt on
(x, y, phi): the minimum over phi is reached exactly where phi is the mean of eq. 7.29, so the
optimum in (x, y) is that of eq. 7.32. :func:`refine_nelder_mead` is the dissertation's downhill
simplex on E(x, y) with phi profiled out (same optimum, about 10^3 times slower). Two kernels of
LM: :func:`refine_lm` for many frames at once, :func:`refine_lm_one` for one frame in plain floats.
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import TWO_PI, wrap
from ..error_model import AngularErrorModel


def refine_lm(
    xy: np.ndarray,
    az: np.ndarray,
    weights: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    phi: np.ndarray,
    max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-Marquardt minimisation of sum_i w_i eps_i(x, y, phi)^2 for every frame at once.

    ``az``, ``weights`` (F, N); ``x, y, phi`` (F,) start values. Minimising over phi jointly is the
    same as profiling it out with eq. 7.29, so the minimum in (x, y) is that of eq. 7.31.
    """
    if x.shape[0] == 1 and az.shape[1] <= 40:
        rows = np.flatnonzero((weights[0] > 0) & np.isfinite(az[0]))
        if rows.size >= 2:
            rx, ry, rp = refine_lm_one(
                xy[rows, 0].tolist(),
                xy[rows, 1].tolist(),
                az[0, rows].tolist(),
                float(x[0]),
                float(y[0]),
                float(phi[0]),
                max_iter,
            )
            return np.array([rx]), np.array([ry]), np.array([wrap(rp)])
    x, y, phi = x.astype(float).copy(), y.astype(float).copy(), phi.astype(float).copy()
    w = np.where(np.isfinite(az), weights, 0.0)
    a = np.where(w > 0, az, 0.0)
    lam = np.full(x.shape, 1e-3)

    def cost_and_jac(x, y, phi):
        dx = xy[:, 0] - x[:, None]
        dy = xy[:, 1] - y[:, None]
        d2 = dx * dx + dy * dy
        r = (a - np.arctan2(dy, dx) + phi[:, None] + np.pi) % TWO_PI - np.pi
        return r, dx, dy, d2

    r, dx, dy, d2 = cost_and_jac(x, y, phi)
    cost = np.sum(w * r * r, axis=1)
    eye = np.eye(3)
    for _ in range(max_iter):
        inv = 1.0 / np.maximum(d2, 1e-300)
        jx = -dy * inv  # d eps / d x
        jy = dx * inv  # d eps / d y
        wjx, wjy = w * jx, w * jy
        h = np.empty(x.shape + (3, 3))
        h[:, 0, 0] = np.sum(wjx * jx, 1)
        h[:, 0, 1] = h[:, 1, 0] = np.sum(wjx * jy, 1)
        h[:, 1, 1] = np.sum(wjy * jy, 1)
        h[:, 0, 2] = h[:, 2, 0] = np.sum(wjx, 1)
        h[:, 1, 2] = h[:, 2, 1] = np.sum(wjy, 1)
        h[:, 2, 2] = np.sum(w, 1)
        g = np.stack([np.sum(wjx * r, 1), np.sum(wjy * r, 1), np.sum(w * r, 1)], axis=1)
        damp = (
            h + (lam[:, None, None] * np.maximum(np.diagonal(h, 0, 1, 2), 1e-12)[:, :, None]) * eye
        )
        try:
            step = -np.linalg.solve(damp, g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = -np.linalg.lstsq(damp[0], g[0], rcond=None)[0][None]
        step = np.where(np.isfinite(step), step, 0.0)
        nx, ny, nphi = x + step[:, 0], y + step[:, 1], phi + step[:, 2]
        nr, ndx, ndy, nd2 = cost_and_jac(nx, ny, nphi)
        ncost = np.sum(w * nr * nr, axis=1)
        better = ncost <= cost
        x = np.where(better, nx, x)
        y = np.where(better, ny, y)
        phi = np.where(better, nphi, phi)
        b2 = better[:, None]
        r = np.where(b2, nr, r)
        dx = np.where(b2, ndx, dx)
        dy = np.where(b2, ndy, dy)
        d2 = np.where(b2, nd2, d2)
        small = np.max(np.abs(step[:, :2]), axis=1) < 1e-10
        cost = np.where(better, ncost, cost)
        lam = np.where(better, lam * 0.3, lam * 10.0)
        if np.all(small | (lam > 1e12)):
            break
    return x, y, wrap(phi)


def refine_lm_one(
    xs: list[float], ys: list[float], az: list[float], x: float, y: float, phi: float, max_iter: int
) -> tuple[float, float, float]:
    """Single-frame Levenberg-Marquardt in plain floats: for a dozen beacons this beats numpy's
    per-call overhead several times over. Same cost and steps as :func:`refine_lm`."""
    atan2, pi, tau = math.atan2, math.pi, TWO_PI
    n = float(len(xs))
    obs = list(zip(xs, ys, az, strict=True))

    def linearise(x: float, y: float, phi: float):
        hxx = hxy = hyy = sx = sy = gx = gy = gp = cost = 0.0
        for bx, by, a in obs:
            dx, dy = bx - x, by - y
            d2 = dx * dx + dy * dy
            r = (a - atan2(dy, dx) + phi + pi) % tau - pi
            # at a beacon (camera on the line of collinear beacons) its direction is undefined:
            # no gradient, as in the numpy kernel
            jx, jy = (-dy / d2, dx / d2) if d2 > 0.0 else (0.0, 0.0)
            hxx += jx * jx
            hxy += jx * jy
            hyy += jy * jy
            sx += jx
            sy += jy
            gx += jx * r
            gy += jy * r
            gp += r
            cost += r * r
        return cost, (hxx, hxy, hyy, sx, sy), (gx, gy, gp)

    cost, h, g = linearise(x, y, phi)
    lam = 1e-3
    for _ in range(max_iter):
        hxx, hxy, hyy, sx, sy = h
        a11, a22, a33 = hxx * (1 + lam), hyy * (1 + lam), n * (1 + lam)
        a12, a13, a23 = hxy, sx, sy
        # solve the damped 3x3 system by cofactors
        c11 = a22 * a33 - a23 * a23
        c12 = a13 * a23 - a12 * a33
        c13 = a12 * a23 - a13 * a22
        det = a11 * c11 + a12 * c12 + a13 * c13
        if not det > 0:
            break
        c22 = a11 * a33 - a13 * a13
        c23 = a12 * a13 - a11 * a23
        c33 = a11 * a22 - a12 * a12
        gx, gy, gp = g
        ux = -(c11 * gx + c12 * gy + c13 * gp) / det
        uy = -(c12 * gx + c22 * gy + c23 * gp) / det
        up = -(c13 * gx + c23 * gy + c33 * gp) / det
        ncost, nh, ng = linearise(x + ux, y + uy, phi + up)
        if ncost <= cost:
            x, y, phi = x + ux, y + uy, phi + up
            # quadratic convergence: after a step this small the remaining error is ~ its square
            done = abs(ux) < 1e-7 and abs(uy) < 1e-7 or cost - ncost <= 1e-15 * cost
            cost, h, g = ncost, nh, ng
            lam *= 0.3
            if done:
                break
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return x, y, phi


def profiled_heading(
    xy: np.ndarray, az: np.ndarray, rows: np.ndarray, x: float, y: float, ref: float
) -> float:
    """Heading of eq. 7.29/7.33 at (x, y): mean of beta_i - alpha_i over ``rows`` (near ``ref``)."""
    beta = np.arctan2(xy[rows, 1] - y, xy[rows, 0] - x)
    return float(wrap(ref + np.mean(wrap(beta - az[rows] - ref))))


def refine_nelder_mead(
    xy: np.ndarray, az: np.ndarray, rows: np.ndarray, x: float, y: float, phi: float
) -> tuple[float, float, float]:
    """The thesis' refinement: downhill simplex on E(x, y) of eq. 7.31, phi profiled (eq. 7.29)."""
    from scipy.optimize import minimize

    def energy(p: np.ndarray) -> float:
        ph = profiled_heading(xy, az, rows, p[0], p[1], phi)
        beta = np.arctan2(xy[rows, 1] - p[1], xy[rows, 0] - p[0])
        e = wrap(az[rows] - beta + ph)
        return float(np.mean(e * e))

    res = minimize(
        energy,
        np.array([x, y]),
        method="Nelder-Mead",
        options={"xatol": 1e-9, "fatol": 1e-18, "maxiter": 600},
    )
    xr, yr = float(res.x[0]), float(res.x[1])
    return xr, yr, profiled_heading(xy, az, rows, xr, yr, phi)


def position_std(xy: np.ndarray, rows: np.ndarray, x: float, y: float, angle_std: float) -> float:
    """Worst-direction position std for i.i.d. angle noise ``angle_std`` at (x, y) (GDOP check).

    From the Gauss-Newton information matrix of (x, y, phi); infinite when the camera is on the
    circle through the beacons (all angle differences stay constant along it).
    """
    sx = sy = a = b = c = 0.0
    for bx, by in xy[np.asarray(rows, dtype=int)].tolist():
        dx, dy = bx - x, by - y
        d2 = dx * dx + dy * dy
        if not d2 > 0:
            return math.inf
        jx, jy = -dy / d2, dx / d2
        sx += jx
        sy += jy
        a += jx * jx
        b += jx * jy
        c += jy * jy
    n = float(len(rows))
    # information matrix of (x, y) with phi profiled out: Schur complement of the (phi, phi) entry
    a -= sx * sx / n
    b -= sx * sy / n
    c -= sy * sy / n
    tr, det = a + c, a * c - b * b
    disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
    lmax = tr / 2.0 + disc
    lmin = det / lmax if lmax > 0 else 0.0  # without the cancellation of tr/2 - disc
    if not (lmax > 0 and lmin > 1e-12 * lmax):
        return math.inf
    return float(angle_std / math.sqrt(lmin))


def geometry_problem(
    xy: np.ndarray, rows: np.ndarray, x: float, y: float, max_std: float = 1.0
) -> str:
    """Reason string when the angles of beacons ``rows`` do not pin down (x, y), else "".

    The information-matrix check of :func:`position_std` for 0.4 deg angle noise: infinite on
    the circle through the beacons or on their common line. Used by HIAL and Lookup.
    """
    rows = np.asarray(rows, dtype=int)
    if rows.size < 3:
        return "fewer than 3 consistent beacons"
    std = position_std(xy, rows, x, y, float(np.deg2rad(0.4)))
    if not std <= max_std:
        return (
            "position not determined by the angles (beacons and camera on one line or circle;"
            f" std {std:.3g} m)"
        )
    return ""


def level_covariance(
    xy: np.ndarray,
    az: np.ndarray,
    rows: np.ndarray,
    x: float,
    y: float,
    phi: float,
    model: AngularErrorModel,
) -> np.ndarray | None:
    """Covariance (3, 3) of (x, y, heading) in metres and radians at the refined pose.

    (J^T W J)^-1 of the eq. 7.23 errors of beacons ``rows``, each weighted by the variance of the
    error model (eq. 7.1-7.3) at its distance, scaled by the a-posteriori variance factor
    (sum of weighted squared residuals over the redundancy) when there is redundancy.
    None when the information matrix is singular.
    """
    # plain floats: this runs once per pose, and numpy's per-call overhead would dominate
    dad2, half_w = model.delta_alpha_d**2, 0.5 * model.beacon_width
    a11 = a12 = a13 = a22 = a23 = a33 = chi2 = 0.0
    rows = np.asarray(rows, dtype=int).tolist()
    for bx, by, a in zip(
        xy[rows, 0].tolist(), xy[rows, 1].tolist(), az[rows].tolist(), strict=True
    ):
        dx, dy = bx - x, by - y
        d2 = dx * dx + dy * dy
        if not d2 > 0:
            return None
        c = math.atan2(half_w, math.sqrt(d2))  # eq. 7.2
        w = 3.0 / (dad2 + c * c)  # 1 / variance of the sum of two uniform errors (eq. 7.3)
        jx, jy = -dy / d2, dx / d2
        eps = (a - math.atan2(dy, dx) + phi + math.pi) % TWO_PI - math.pi
        a11 += w * jx * jx
        a12 += w * jx * jy
        a13 += w * jx
        a22 += w * jy * jy
        a23 += w * jy
        a33 += w
        chi2 += w * eps * eps
    if len(rows) < 3:
        return None
    # symmetric 3x3 inverse by cofactors
    c11, c12, c13 = a22 * a33 - a23 * a23, a13 * a23 - a12 * a33, a12 * a23 - a13 * a22
    det = a11 * c11 + a12 * c12 + a13 * c13
    if not det > 1e-300 * max(a11 * a22 * a33, 1e-300):
        return None
    c22, c23, c33 = a11 * a33 - a13 * a13, a12 * a13 - a11 * a23, a11 * a22 - a12 * a12
    cov = np.array([[c11, c12, c13], [c12, c22, c23], [c13, c23, c33]]) / det
    redundancy = len(rows) - 3
    if redundancy > 0:
        cov = cov * (chi2 / redundancy)
    return cov if np.all(np.isfinite(cov)) else None
