"""MEX: the method of exhaustion, a brute-force grid reference (eq. 7.34, after [17] in the thesis).

For every grid point (x, y) the heading is the circular mean of beta_i - alpha_i and the cost is
E_ref = mean_i eps_i^2 over *all* beacons (no outlier rejection). The grid minimum is the estimate.

A full 2 cm grid over a 22 m x 22 m site is 1.2 million points per estimate; by default the search
is hierarchical: an exhaustive coarse grid (``coarse_step``) picks the best few cells, and each is
searched exhaustively again on 5x finer grids within one cell around it, down to ``step``.
``coarse_step=None``
searches the whole area at ``step``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .angles import TWO_PI
from .observations import height_from_elevations, prepare
from .pose import Pose

METHOD = "mex"


def _cost(
    xy: np.ndarray, az: np.ndarray, gx: np.ndarray, gy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """E_ref (eq. 7.34) and the heading at grid points ``gx, gy`` (G,)."""
    beta = np.arctan2(xy[None, :, 1] - gy[:, None], xy[None, :, 0] - gx[:, None])  # (G, N)
    d = beta - az[None, :]
    phi = np.arctan2(np.sin(d).sum(1), np.cos(d).sum(1))
    eps = (phi[:, None] - d + np.pi) % TWO_PI - np.pi
    return np.mean(eps * eps, axis=1), phi


class _GridCache:
    """Directions beta_i from every point of a fixed grid to every beacon (independent of the
    measurements, so repeated estimates with the same beacons and area reuse them)."""

    def __init__(self) -> None:
        self.key: tuple | None = None

    def get(self, xy: np.ndarray, box: tuple, step: float):
        key = (xy.tobytes(), box, step)
        if key != self.key:
            gx, gy = _grid(*box, step)
            beta = np.arctan2(xy[None, :, 1] - gy[:, None], xy[None, :, 0] - gx[:, None])
            self.key, self.val = key, (gx, gy, beta, np.cos(beta), np.sin(beta))
        return self.val


_COARSE = _GridCache()


def _cost_cached(cache, az: np.ndarray):
    """E_ref and heading on a cached grid: the circular mean needs only two matrix products."""
    gx, gy, beta, cb, sb = cache
    ca, sa = np.cos(az), np.sin(az)
    phi = np.arctan2(sb @ ca - cb @ sa, cb @ ca + sb @ sa)  # sum of sin/cos(beta - alpha)
    eps = (phi[:, None] - beta + az[None, :] + np.pi) % TWO_PI - np.pi
    return np.mean(eps * eps, axis=1), phi


def _grid(x0: float, x1: float, y0: float, y1: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    xs = np.arange(x0, x1 + 0.5 * step, step)
    ys = np.arange(y0, y1 + 0.5 * step, step)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    return gx.ravel(), gy.ravel()


def default_bounds(
    xyz: np.ndarray, margin: float | None = None
) -> tuple[float, float, float, float]:
    """Search area: beacon bounding box grown by ``margin`` m (default half its size, >= 2 m)."""
    if margin is None:
        margin = max(2.0, 0.5 * float(max(np.ptp(xyz[:, 0]), np.ptp(xyz[:, 1]))))
    return (
        float(xyz[:, 0].min() - margin),
        float(xyz[:, 0].max() + margin),
        float(xyz[:, 1].min() - margin),
        float(xyz[:, 1].max() + margin),
    )


def locate_mex(
    beacons_xyz: Any,
    azimuths: Any,
    elevations: Any = None,
    ids: Any = None,
    bounds: tuple[float, float, float, float] | None = None,
    step: float = 0.02,
    coarse_step: float | None = 0.25,
    candidates: int = 8,
    chunk: int = 200_000,
) -> Pose:
    """Grid-search pose (eq. 7.34) over ``bounds`` = (xmin, xmax, ymin, ymax), metres."""
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        return Pose.invalid(reason, METHOD, len(np.asarray(azimuths).reshape(-1)))
    xy, az = obs.xyz[:, :2], obs.azimuth
    b = default_bounds(obs.xyz) if bounds is None else tuple(float(v) for v in bounds)
    best = (math.inf, 0.0, 0.0, 0.0)
    if coarse_step is None or coarse_step <= step:
        gx, gy = _grid(*b, step)
        for s in range(0, gx.size, chunk):
            e, phi = _cost(xy, az, gx[s : s + chunk], gy[s : s + chunk])
            k = int(np.argmin(e))
            if e[k] < best[0]:
                best = (float(e[k]), float(gx[s + k]), float(gy[s + k]), float(phi[k]))
    else:
        # exhaustive coarse grid, then exhaustive finer grids (5x finer per level) within one
        # cell of the best candidates, down to ``step``
        levels = [float(coarse_step)]
        while levels[-1] / 5.0 > step * 1.0001:
            levels.append(levels[-1] / 5.0)
        levels.append(float(step))
        cache = _COARSE.get(xy, b, levels[0])
        gx, gy = cache[0], cache[1]
        e, phi = _cost_cached(cache, az)
        keep = np.argsort(e)[: max(1, candidates)]
        cand = [(float(e[k]), float(gx[k]), float(gy[k]), float(phi[k])) for k in keep]
        for prev, cur in zip(levels[:-1], levels[1:], strict=True):
            nxt = []
            for _, cx, cy, _ in cand:
                fx, fy = _grid(cx - prev, cx + prev, cy - prev, cy + prev, cur)
                fe, fphi = _cost(xy, az, fx, fy)
                k = int(np.argmin(fe))
                nxt.append((float(fe[k]), float(fx[k]), float(fy[k]), float(fphi[k])))
            cand = sorted(nxt)
        best = min(cand)
    cost, x, y, h = best
    if not math.isfinite(cost):
        return Pose.invalid("empty search grid", METHOD, obs.n_total)
    rows = np.arange(len(az))
    return Pose(
        x=x,
        y=y,
        z=height_from_elevations(obs.xyz, obs.elevation, x, y, rows),
        heading=h,
        inliers=obs.to_caller(rows),
        outliers=obs.outliers_of(rows),
        residual_rms=math.sqrt(cost),
        method=METHOD,
    )
