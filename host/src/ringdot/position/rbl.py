"""RBL: RANSAC-based localisation from azimuth-only angle differences (dissertation §7).

The camera looks up (or its tilt was compensated), so each identified beacon i gives one azimuth
alpha_i in the camera frame; the unknowns are the camera's (x, y) and its heading phi, with
beta_i = alpha_i + phi the world direction from the camera to beacon i (eq. 7.19-7.22).

Steps (§7.2):
1. choose beacon triplets: all C(N, 3) when there are few, otherwise N_Q random ones (eq. 7.6);
2. per triplet a linear position estimate (eq. 7.13-7.17; a pair seen along one line, sin alpha = 0,
   contributes eq. 7.18 instead; triplets with all three on a line with the camera, or on one
   circle with it, are skipped) and the heading (eq. 7.19-7.20);
3. supporters: beacons whose angle error (eq. 7.23) is within the location-dependent tolerance
   2(d_alpha_d + atan2(W/2, D_i)) (eq. 7.1, 7.2, 7.24-7.26);
4.-5. winner: most supporters, ties broken by the smaller mean squared error (eq. 7.27);
6. refinement of eq. 7.31 over the supporters: Levenberg-Marquardt on (x, y, phi) (default; the
   minimum over phi of the sum of squared errors is reached exactly where phi is the mean of
   eq. 7.29, so the optimum is the same as eq. 7.32) or the thesis' Nelder-Mead on E(x, y);
   heading eq. 7.33; height from elevations (§6).

Everything is vectorised over triplets, beacons and frames; :func:`locate_rbl_batch` runs many
frames of the same beacon set in one pass (missing observations are NaN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from typing import Any

import numpy as np

from .angles import TWO_PI, wrap
from .observations import height_from_elevations, prepare
from .pose import Pose

METHOD = "rbl"


@dataclass(frozen=True)
class RblOptions:
    """Tuning of :func:`locate_rbl`; defaults follow §7.3.1."""

    delta_alpha_d: float = math.radians(0.4)  # eq. 7.1: centre-detection angle error bound
    beacon_width: float = 0.03  # W of eq. 7.2 (metres)
    p_hit: float = 0.999  # eq. 7.5 design probability
    p_star: float = 0.9  # P* of eq. 7.4 (good geometry given inliers)
    max_outliers: int | None = None  # N_B - N_GOOD bound for eq. 7.6; None: max(3, N // 4)
    exhaustive_up_to: int = 0  # also use all C(N,3) triplets while there are at most this many
    trials: int | None = None  # force this many random triplets
    refine: str = "lm"  # "lm", "nelder-mead" or "none"
    reclassify: bool = True  # after refinement, re-test every beacon once and refine again
    sin_eps: float = 1e-6  # |sin alpha_ij| below this: the pair is on one line with the camera
    det_eps: float = 1e-12  # relative Gram determinant below this: camera on the triplet's circle
    max_position_std: float = 1.0  # metres of position std for d_alpha_d noise; worse -> invalid
    seed: int | None = 0  # random triplets; fixed by default so results are reproducible
    max_iter: int = 30  # LM iterations
    adaptive: bool = (
        True  # single frame: stop once N_Q of eq. 7.6 for the inliers seen so far is reached
    )


def _options(options: dict[str, Any]) -> RblOptions:
    try:
        return RblOptions(**options)
    except TypeError as exc:
        raise TypeError(f"locate_rbl: {exc}") from None


def trial_count(n_beacons: int, n_good: int, p_hit: float = 0.999, p_star: float = 0.9) -> float:
    """Random triplets N_Q needed for a reliable one with probability ``p_hit`` (eq. 7.6)."""
    if n_good < 3:
        return math.inf
    p = math.comb(n_good, 3) / math.comb(n_beacons, 3) * p_star  # eq. 7.4
    if p >= 1.0:
        return 1.0
    return math.log(1.0 - p_hit) / math.log(1.0 - p)


@lru_cache(maxsize=64)
def _all_triplets(n: int) -> np.ndarray:
    return np.array(list(combinations(range(n), 3)), dtype=np.intp).reshape(-1, 3)


def _random_triplets(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` triplets of distinct indices in [0, n) (drawn without a per-triplet loop)."""
    a = rng.integers(0, n, count)
    b = rng.integers(0, n - 1, count)
    b = b + (b >= a)
    c = rng.integers(0, n - 2, count)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    c = c + (c >= lo)
    c = c + (c >= hi)
    return np.column_stack([a, b, c])


def choose_triplets(n: int, opts: RblOptions, with_flag: bool = False):
    """Triplets to try for ``n`` beacons: all (in a shuffled order), or N_Q random ones (eq. 7.6).

    With ``with_flag`` also returns whether the caller forced the set (``trials`` or
    ``exhaustive_up_to``), in which case no early stopping is allowed.
    """
    total = math.comb(n, 3)
    forced = opts.trials is not None
    if forced:
        count = int(opts.trials)
    else:
        bound = max(3, n // 4) if opts.max_outliers is None else int(opts.max_outliers)
        nq = trial_count(n, n - bound, opts.p_hit, opts.p_star)
        if total <= opts.exhaustive_up_to:
            forced = True
            count = total
        else:
            count = total if nq >= total else int(math.ceil(nq))
    if count >= total:
        t = _all_triplets_shuffled(n)
    elif opts.seed is None:
        t = _random_triplets(n, max(count, 1), np.random.default_rng())
    else:
        t = _seeded_triplets(n, max(count, 1), int(opts.seed))
    return (t, forced) if with_flag else t


@lru_cache(maxsize=64)
def _all_triplets_shuffled(n: int) -> np.ndarray:
    t = _all_triplets(n)[np.random.default_rng(12345).permutation(math.comb(n, 3))]
    t.setflags(write=False)
    return t


@lru_cache(maxsize=256)
def _seeded_triplets(n: int, count: int, seed: int) -> np.ndarray:
    t = _random_triplets(n, count, np.random.default_rng(seed))
    t.setflags(write=False)
    return t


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


def inlier_tolerance(distance: np.ndarray, delta_alpha_d: float, beacon_width: float) -> np.ndarray:
    """Inlier tolerance 2(d_alpha_d + d_alpha_c,i), d_alpha_c,i = atan2(W/2, D_i) (eq. 7.25)."""
    return 2.0 * (delta_alpha_d + np.arctan2(0.5 * beacon_width, distance))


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
            rx, ry, rp = _refine_lm_one(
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


def _refine_lm_one(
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
            jx, jy = -dy / d2, dx / d2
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


class _Normaliser:
    """Centre and scale beacon coordinates so thresholds do not depend on the site's size."""

    def __init__(self, xy: np.ndarray) -> None:
        self.c = xy.mean(axis=0)
        s = float(np.sqrt(np.mean(np.sum((xy - self.c) ** 2, axis=1))))
        self.s = s if s > 0 else 1.0

    def fwd(self, xy: np.ndarray) -> np.ndarray:
        return (xy - self.c) / self.s


def _rbl_frames(
    xy_m: np.ndarray, az: np.ndarray, opts: RblOptions, triplets: np.ndarray
) -> dict[str, np.ndarray]:
    """Steps 1-6 for F frames of the same N beacons; az (F, N) with NaN for missing."""
    norm = _Normaliser(xy_m)
    xy = norm.fwd(xy_m)
    f, n = az.shape
    x0, y0, phi, ok = initial_estimates(xy, az, triplets, opts.sin_eps, opts.det_eps)
    # step 3: supporters of every hypothesis (F, T, N)
    eps, dist = angle_errors(xy, az[:, None, :], x0, y0, phi)
    tol = inlier_tolerance(dist * norm.s, opts.delta_alpha_d, opts.beacon_width)
    sup = np.abs(eps) <= tol  # NaN azimuths compare False
    # The triplet's own beacons support it by construction (eq. 7.26 note) -- except that the
    # linear estimate depends on the angle differences only through cot(alpha_ij), which is blind
    # to one azimuth being off by exactly pi (a beacon seen in the opposite direction). So the
    # members are tested like every other beacon, and a triplet whose member fails is discarded.
    t_idx = np.arange(triplets.shape[0])
    ok &= sup[:, t_idx[:, None], triplets].all(axis=-1)
    ns = sup.sum(-1)
    e = np.where(sup, eps * eps, 0.0).sum(-1) / np.maximum(ns, 1)  # eq. 7.27
    # steps 4-5: most supporters, then smallest error
    ns_key = np.where(ok, ns, -1)
    best_ns = ns_key.max(axis=1)
    cand = ns_key == best_ns[:, None]
    best = np.argmin(np.where(cand, e, np.inf), axis=1)
    fr = np.arange(f)
    valid = best_ns >= 3
    bx, by, bphi = x0[fr, best], y0[fr, best], phi[fr, best]
    w = sup[fr, best].astype(float)
    bx = np.where(valid, bx, 0.0)
    by = np.where(valid, by, 0.0)
    bphi = np.where(valid, bphi, 0.0)
    # step 6: refinement
    rx, ry, rphi = bx, by, bphi
    if opts.refine == "lm":
        rx, ry, rphi = refine_lm(xy, az, w, bx, by, bphi, opts.max_iter)
        if opts.reclassify:
            eps2, dist2 = angle_errors(xy, az, rx, ry, rphi)
            w2 = (
                np.abs(eps2)
                <= inlier_tolerance(dist2 * norm.s, opts.delta_alpha_d, opts.beacon_width)
            ).astype(float)
            changed = (w2.sum(1) >= 3) & np.any(w2 != w, axis=1)
            if np.any(changed):
                sx, sy, sphi = refine_lm(
                    xy,
                    az[changed],
                    w2[changed],
                    rx[changed],
                    ry[changed],
                    rphi[changed],
                    opts.max_iter,
                )
                rx, ry, rphi = rx.copy(), ry.copy(), rphi.copy()
                rx[changed], ry[changed], rphi[changed] = sx, sy, sphi
                w[changed] = w2[changed]
    elif opts.refine == "nelder-mead":
        rx, ry, rphi = rx.copy(), ry.copy(), rphi.copy()
        for k in np.flatnonzero(valid):
            rows = np.flatnonzero(w[k] > 0)
            rx[k], ry[k], rphi[k] = refine_nelder_mead(xy, az[k], rows, bx[k], by[k], bphi[k])
            if opts.reclassify:
                eps2, dist2 = angle_errors(
                    xy, az[k][None], rx[k : k + 1], ry[k : k + 1], rphi[k : k + 1]
                )
                tol2 = inlier_tolerance(dist2 * norm.s, opts.delta_alpha_d, opts.beacon_width)
                rows2 = np.flatnonzero(np.abs(eps2[0]) <= tol2[0])
                if rows2.size >= 3 and not np.array_equal(rows2, rows):
                    rx[k], ry[k], rphi[k] = refine_nelder_mead(
                        xy, az[k], rows2, rx[k], ry[k], rphi[k]
                    )
                    w[k] = 0.0
                    w[k, rows2] = 1.0
    elif opts.refine != "none":
        raise ValueError(f"refine must be 'lm', 'nelder-mead' or 'none', got {opts.refine!r}")
    # eq. 7.33: final heading as the mean of eq. 7.29 at the refined position
    eps3, _ = angle_errors(xy, az, rx, ry, rphi)
    wsum = np.maximum(w.sum(1), 1)
    rphi = wrap(rphi - np.where(w > 0, eps3, 0.0).sum(1) / wsum)
    eps3, _ = angle_errors(xy, az, rx, ry, rphi)
    rms = np.sqrt(np.where(w > 0, eps3 * eps3, 0.0).sum(1) / wsum)
    return {
        "x": rx * norm.s + norm.c[0],
        "y": ry * norm.s + norm.c[1],
        "heading": rphi,
        "inliers": w > 0,
        "residual_rms": rms,
        "valid": valid,
        "any_triplet": ok.any(axis=1),
    }


def _finish(
    res: dict[str, np.ndarray], k: int, obs, opts: RblOptions, method: str = METHOD
) -> Pose:
    """Turn frame ``k`` of :func:`_rbl_frames` output into a Pose, with the final sanity checks."""
    n = obs.n_total
    if not res["any_triplet"][k]:
        return Pose.invalid(
            "every beacon triplet is degenerate"
            " (beacons on one line with the camera, or camera on their circle)",
            method,
            n,
        )
    if not res["valid"][k]:
        return Pose.invalid("no consistent triplet of beacons", method, n)
    rows = np.flatnonzero(res["inliers"][k])
    x, y, h = float(res["x"][k]), float(res["y"][k]), float(res["heading"][k])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
        return Pose.invalid("refinement diverged", method, n)
    std = position_std(obs.xyz[:, :2], rows, x, y, max(opts.delta_alpha_d, 1e-6))
    if not std <= opts.max_position_std:
        return Pose.invalid(
            "position not determined by the angles"
            f" (camera near the circle through the beacons; std {std:.3g} m)",
            method,
            n,
        )
    z = height_from_elevations(obs.xyz, obs.elevation, x, y, rows)
    return Pose(
        x=x,
        y=y,
        z=z,
        heading=h,
        inliers=obs.to_caller(rows),
        outliers=obs.outliers_of(rows),
        residual_rms=float(res["residual_rms"][k]),
        valid=True,
        method=method,
    )


def _linear_triplet(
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


def _supporters(
    xs: list[float],
    ys: list[float],
    a: list[float],
    x0: float,
    y0: float,
    phi: float,
    scale: float,
    opts: RblOptions,
) -> tuple[list[int], float]:
    """Beacons passing eq. 7.26 at (x0, y0, phi) and their mean squared error (eq. 7.27)."""
    atan2, hypot, pi = math.atan2, math.hypot, math.pi
    dad, half_w = opts.delta_alpha_d, 0.5 * opts.beacon_width
    sup, e = [], 0.0
    for m in range(len(xs)):
        dx, dy = xs[m] - x0, ys[m] - y0
        eps = (a[m] - atan2(dy, dx) + phi + pi) % TWO_PI - pi
        if abs(eps) <= 2.0 * (dad + atan2(half_w, hypot(dx, dy) * scale)):
            sup.append(m)
            e += eps * eps
    return sup, (e / len(sup) if sup else math.inf)


def _rbl_one(
    xy_m: np.ndarray, az: np.ndarray, opts: RblOptions, triplets: np.ndarray, adaptive: bool
) -> dict[str, np.ndarray]:
    """Steps 1-6 for one frame in plain floats (no per-call numpy overhead); same output as
    :func:`_rbl_frames` with F = 1. With ``adaptive`` the loop stops once the number of trials
    reaches
    N_Q of eq. 7.6 for the best supporter count seen so far (all beacons supporting: at once)."""
    # centre and scale as _Normaliser does, in plain floats
    px, py = xy_m[:, 0].tolist(), xy_m[:, 1].tolist()
    n = len(px)
    cx, cy = sum(px) / n, sum(py) / n
    sc = (
        math.sqrt(sum((u - cx) ** 2 + (v - cy) ** 2 for u, v in zip(px, py, strict=True)) / n)
        or 1.0
    )
    xs = [(u - cx) / sc for u in px]
    ys = [(v - cy) / sc for v in py]
    a = az.tolist()
    norm = _Normaliser.__new__(_Normaliser)
    norm.c, norm.s = np.array([cx, cy]), sc
    best: tuple[int, float, float, float, float, list[int]] | None = None
    any_ok = False
    for t, tri in enumerate(triplets.tolist()):
        est = _linear_triplet(xs, ys, a, tri, opts.sin_eps, opts.det_eps)
        if est is None:
            continue
        any_ok = True
        sup, e = _supporters(xs, ys, a, est[0], est[1], est[2], norm.s, opts)
        if not (tri[0] in sup and tri[1] in sup and tri[2] in sup):
            continue  # see _rbl_frames: an azimuth off by pi is invisible to the linear estimate
        if best is None or len(sup) > best[0] or (len(sup) == best[0] and e < best[1]):
            best = (len(sup), e, est[0], est[1], est[2], sup)
        if adaptive:
            if best[0] == n or t + 1 >= trial_count(n, best[0], opts.p_hit, opts.p_star):
                break
    out = {
        "any_triplet": np.array([any_ok]),
        "valid": np.array([best is not None and best[0] >= 3]),
    }
    if best is None:
        out.update(
            x=np.array([math.nan]),
            y=np.array([math.nan]),
            heading=np.array([math.nan]),
            inliers=np.zeros((1, n), dtype=bool),
            residual_rms=np.array([math.nan]),
        )
        return out
    _, _, x, y, phi, sup = best
    if opts.refine == "lm":
        x, y, phi = _refine_lm_one(
            [xs[i] for i in sup],
            [ys[i] for i in sup],
            [a[i] for i in sup],
            x,
            y,
            phi,
            opts.max_iter,
        )
        if opts.reclassify:
            sup2, _ = _supporters(xs, ys, a, x, y, phi, norm.s, opts)
            if len(sup2) >= 3 and sup2 != sup:
                sup = sup2
                x, y, phi = _refine_lm_one(
                    [xs[i] for i in sup],
                    [ys[i] for i in sup],
                    [a[i] for i in sup],
                    x,
                    y,
                    phi,
                    opts.max_iter,
                )
    elif opts.refine == "nelder-mead":
        xy = np.column_stack([xs, ys])
        rows = np.array(sup)
        x, y, phi = refine_nelder_mead(xy, az, rows, x, y, phi)
        if opts.reclassify:
            sup2, _ = _supporters(xs, ys, a, x, y, phi, norm.s, opts)
            if len(sup2) >= 3 and sup2 != sup:
                sup = sup2
                x, y, phi = refine_nelder_mead(xy, az, np.array(sup), x, y, phi)
    elif opts.refine != "none":
        raise ValueError(f"refine must be 'lm', 'nelder-mead' or 'none', got {opts.refine!r}")
    # eq. 7.29/7.33: heading as the mean over the supporters at the refined position
    res = [
        (a[i] - math.atan2(ys[i] - y, xs[i] - x) + phi + math.pi) % TWO_PI - math.pi for i in sup
    ]
    phi = phi - sum(res) / len(res)
    res = [
        (a[i] - math.atan2(ys[i] - y, xs[i] - x) + phi + math.pi) % TWO_PI - math.pi for i in sup
    ]
    inl = np.zeros((1, n), dtype=bool)
    inl[0, sup] = True
    out.update(
        x=np.array([x * norm.s + norm.c[0]]),
        y=np.array([y * norm.s + norm.c[1]]),
        heading=np.array([wrap(phi)]),
        inliers=inl,
        residual_rms=np.array([math.sqrt(sum(r * r for r in res) / len(res))]),
    )
    return out


def locate_rbl(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, ids: Any = None, **options: Any
) -> Pose:
    """Camera pose from the azimuths of at least 3 identified beacons with RBL (§7).

    ``beacons_xyz`` (N, 3) world positions, ``azimuths`` (N,) camera-frame azimuths (radians, see
    :mod:`ringdot.position.bearings`), optional ``elevations`` (N,) for the height, optional
    ``ids`` to refuse duplicates. ``options``: fields of :class:`RblOptions`.
    """
    opts = _options(options)
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        n = len(np.asarray(azimuths).reshape(-1))
        return Pose.invalid(reason, METHOD, n)
    m = len(obs.azimuth)
    triplets, forced = choose_triplets(m, opts, with_flag=True)
    if m <= 64:
        res = _rbl_one(obs.xyz[:, :2], obs.azimuth, opts, triplets, opts.adaptive and not forced)
    else:
        res = _rbl_frames(obs.xyz[:, :2], obs.azimuth[None, :], opts, triplets)
    return _finish(res, 0, obs, opts)


def locate_rbl_batch(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, **options: Any
) -> list[Pose]:
    """RBL for F frames of the same N beacons at once: ``azimuths`` (F, N), NaN where not seen.

    Same results as calling :func:`locate_rbl` per frame when all triplets are used; with random
    triplets every frame uses the same sample.
    """
    opts = _options(options)
    xyz = np.asarray(beacons_xyz, dtype=float)
    az = np.atleast_2d(np.asarray(azimuths, dtype=float))
    el = None if elevations is None else np.atleast_2d(np.asarray(elevations, dtype=float))
    f, n = az.shape
    if xyz.shape[0] != n:
        raise ValueError(f"beacons_xyz has {xyz.shape[0]} rows but azimuths has {n} columns")
    poses: list[Pose | None] = [None] * f
    if n < 3:
        return [Pose.invalid(f"{n} beacon(s), at least 3 needed", METHOD, n) for _ in range(f)]
    res = _rbl_frames(xyz[:, :2], az, opts, choose_triplets(n, opts))
    for k in range(f):
        obs, reason = prepare(xyz, az[k], None if el is None else el[k], None, min_count=3)
        if obs is None:
            poses[k] = Pose.invalid(reason, METHOD, n)
            continue
        # results are indexed by the full beacon set; map to this frame's clean rows
        full_inl = res["inliers"][k]
        sub = {
            key: (val[k : k + 1] if key != "inliers" else full_inl[obs.keep][None])
            for key, val in res.items()
        }
        poses[k] = _finish(sub, 0, obs, opts)
    return poses  # type: ignore[return-value]


def locate_least_squares(
    beacons_xyz: Any, azimuths: Any, elevations: Any = None, ids: Any = None, max_iter: int = 50
) -> Pose:
    """Plain least squares (no outlier rejection): eq. 7.31 minimised over *all* beacons.

    Start: the median of all triplets' linear estimates. A reference showing why RANSAC is needed.
    """
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        return Pose.invalid(reason, "lsq", len(np.asarray(azimuths).reshape(-1)))
    norm = _Normaliser(obs.xyz[:, :2])
    xy = norm.fwd(obs.xyz[:, :2])
    az = obs.azimuth[None, :]
    x0, y0, phi, ok = initial_estimates(xy, az, _all_triplets(len(xy)))
    if not ok.any():
        return Pose.invalid("every beacon triplet is degenerate", "lsq", obs.n_total)
    sx, sy = np.median(x0[ok]), np.median(y0[ok])
    eps, _ = angle_errors(xy, az, np.array([sx]), np.array([sy]), np.zeros(1))
    sphi = -float(np.arctan2(np.sin(eps).sum(), np.cos(eps).sum()))
    w = np.ones_like(az)
    rx, ry, rphi = refine_lm(xy, az, w, np.array([sx]), np.array([sy]), np.array([sphi]), max_iter)
    e, _ = angle_errors(xy, az, rx, ry, rphi)
    rows = np.arange(len(xy))
    x, y = float(rx[0] * norm.s + norm.c[0]), float(ry[0] * norm.s + norm.c[1])
    return Pose(
        x=x,
        y=y,
        z=height_from_elevations(obs.xyz, obs.elevation, x, y, rows),
        heading=float(rphi[0]),
        inliers=obs.to_caller(rows),
        outliers=obs.outliers_of(rows),
        residual_rms=float(np.sqrt(np.mean(e * e))),
        method="lsq",
    )
