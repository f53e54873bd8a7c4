"""HIAL: heuristic inscribed-angle localisation (dissertation §6).

Every pair of beacons (i, j) seen under the directed angle alpha_ij = alpha_j - alpha_i defines an
arc of a circle through P'_i and P'_j (inscribed angle theorem; centre and radius as in Lookup
eq. 18-20): the camera's horizontal position C' is on it. Every pair of arcs gives up to two
intersections. An intersection scores +1 for each arc (not one of its own two) closer than eps1,
and +1 for each other intersection closer than eps2 (Figure 6.4; ``scoring="sum"``; the default
``"arcs-first"`` ranks by the arc count and breaks ties by the intersection count). The
estimate is the mean of the top-scoring intersections (here their weighted median, see below);
heading is beta_j - alpha_j and height z_j - D_j tan(e_j) over the
beacons of the arcs that made them.

Arc convention: the arc [alpha, P_i, P_j] holds the points X with directed angle from (P_i - X) to
(P_j - X) equal to alpha (counter-clockwise positive). With d = |P_j - P_i| and n the unit normal
to the left of P_i -> P_j, its centre is M + n (d/2) cot(alpha), radius d / (2 |sin alpha|), and it
lies on the left of P_i -> P_j when alpha > 0, on the right when alpha < 0.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Any

import numpy as np

from .angles import circular_mean, wrap
from .observations import height_from_elevations, prepare
from .pose import Pose
from .rbl.refine import geometry_problem

METHOD = "hial"


def arcs(xy: np.ndarray, az: np.ndarray, sin_eps: float = 1e-9) -> dict[str, np.ndarray]:
    """All pair arcs: centre (M, 2), radius (M,), side (M,), endpoints i, j (M,)."""
    pairs = np.array(list(combinations(range(len(xy)), 2)), dtype=int).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    a = wrap(az[j] - az[i])
    s = np.sin(a)
    keep = np.abs(s) > sin_eps  # alpha = 0 or pi: camera on the line through the pair, no circle
    i, j, a, s = i[keep], j[keep], a[keep], s[keep]
    pi, pj = xy[i], xy[j]
    delta = pj - pi
    d = np.hypot(delta[:, 0], delta[:, 1])
    normal = np.column_stack([-delta[:, 1], delta[:, 0]]) / d[:, None]
    centre = 0.5 * (pi + pj) + normal * (0.5 * d * np.cos(a) / s)[:, None]
    radius = 0.5 * d / np.abs(s)
    return {"centre": centre, "radius": radius, "side": np.sign(s), "i": i, "j": j}


def _on_arc_side(
    arc: dict[str, np.ndarray], k: np.ndarray, pts: np.ndarray, xy: np.ndarray, tol: float
) -> np.ndarray:
    """True where points (K, 2) lie on the arc's side of its chord (arc index k per point)."""
    pi, pj = xy[arc["i"][k]], xy[arc["j"][k]]
    cross = (pj[:, 0] - pi[:, 0]) * (pts[:, 1] - pi[:, 1]) - (pj[:, 1] - pi[:, 1]) * (
        pts[:, 0] - pi[:, 0]
    )
    return cross * arc["side"][k] > tol


def intersections(
    arc: dict[str, np.ndarray], xy: np.ndarray, scale: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intersections (K, 2) of every pair of arcs, the arc indices (K, 2) that made them and the
    sine of the circles' crossing angle (K,).

    Points at the arcs' shared beacon (every two arcs with a common beacon meet there) and points on
    the wrong side of either chord are dropped.
    """
    m = len(arc["radius"])
    if m < 2:
        return np.zeros((0, 2)), np.zeros((0, 2), dtype=int), np.zeros(0)
    ab = np.array(list(combinations(range(m), 2)), dtype=int)
    a, b = ab[:, 0], ab[:, 1]
    c1, c2 = arc["centre"][a], arc["centre"][b]
    r1, r2 = arc["radius"][a], arc["radius"][b]
    dv = c2 - c1
    dist = np.hypot(dv[:, 0], dv[:, 1])
    ok = dist > 1e-12 * scale
    safe = np.where(ok, dist, 1.0)
    along = (dist * dist + r1 * r1 - r2 * r2) / (2 * safe)
    h2 = r1 * r1 - along * along
    ok &= h2 >= -1e-12 * (r1 * r1)
    h = np.sqrt(np.maximum(h2, 0.0))
    u = dv / safe[:, None]
    base = c1 + u * along[:, None]
    perp = np.column_stack([-u[:, 1], u[:, 0]])
    pts = np.concatenate([base + perp * h[:, None], base - perp * h[:, None]])
    src = np.concatenate([ab, ab])
    # sine of the crossing angle of the two circles: near-tangent arcs give imprecise points
    crossing = np.concatenate([h * dist, h * dist]) / np.maximum(
        np.concatenate([r1 * r2, r1 * r2]), 1e-300
    )
    good = np.concatenate([ok, ok & (h > 1e-12 * scale)])  # a tangent point only once
    tol = 1e-9 * scale * scale
    good &= _on_arc_side(arc, src[:, 0], pts, xy, tol) & _on_arc_side(arc, src[:, 1], pts, xy, tol)
    # drop the common endpoints
    ends = np.stack(
        [arc["i"][src[:, 0]], arc["j"][src[:, 0]], arc["i"][src[:, 1]], arc["j"][src[:, 1]]], 1
    )
    for col in range(4):
        e = xy[ends[:, col]]
        good &= np.hypot(pts[:, 0] - e[:, 0], pts[:, 1] - e[:, 1]) > 1e-7 * scale
    good &= np.all(np.isfinite(pts), axis=1)
    return pts[good], src[good], crossing[good]


def distance_to_arcs(arc: dict[str, np.ndarray], xy: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance (K, M) from points to arcs: to the circle where the point is on the arc's side,
    otherwise to the nearer endpoint."""
    c, r = arc["centre"], arc["radius"]
    to_circle = np.abs(
        np.hypot(pts[:, None, 0] - c[None, :, 0], pts[:, None, 1] - c[None, :, 1]) - r[None, :]
    )
    pi, pj = xy[arc["i"]], xy[arc["j"]]
    cross = (pj[None, :, 0] - pi[None, :, 0]) * (pts[:, None, 1] - pi[None, :, 1]) - (
        pj[None, :, 1] - pi[None, :, 1]
    ) * (pts[:, None, 0] - pi[None, :, 0])
    on_side = cross * arc["side"][None, :] >= 0
    to_end = np.minimum(
        np.hypot(pts[:, None, 0] - pi[None, :, 0], pts[:, None, 1] - pi[None, :, 1]),
        np.hypot(pts[:, None, 0] - pj[None, :, 0], pts[:, None, 1] - pj[None, :, 1]),
    )
    return np.where(on_side, to_circle, to_end)


def _weighted_median(v: np.ndarray, w: np.ndarray) -> float:
    order = np.argsort(v)
    c = np.cumsum(w[order])
    k = int(np.searchsorted(c, 0.5 * c[-1]))
    return float(v[order][min(k, len(v) - 1)])


def locate_hial(
    beacons_xyz: Any,
    azimuths: Any,
    elevations: Any = None,
    ids: Any = None,
    eps1: float = 0.02,
    eps2: float = 0.06,
    scoring: str = "arcs-first",
    endpoint_exclusion: float = 0.15,
) -> Pose:
    """Camera pose from >= 3 beacon azimuths with HIAL (§6); eps1/eps2 in metres (§6.2 values).

    ``endpoint_exclusion`` (metres): within this distance of a beacon, the arcs through that beacon
    do not score (an addition; 0 disables it).
    """
    obs, reason = prepare(beacons_xyz, azimuths, elevations, ids, min_count=3)
    if obs is None:
        return Pose.invalid(reason, METHOD, len(np.asarray(azimuths).reshape(-1)))
    xy, az = obs.xyz[:, :2], obs.azimuth
    scale = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1e-9)
    arc = arcs(xy, az)
    pts, src, crossing = intersections(arc, xy, scale)
    if len(pts) == 0:
        return Pose.invalid(
            "arcs do not intersect ("
            "beacons on one line with the camera, or camera on their circle)",
            METHOD,
            obs.n_total,
        )
    # score 1: closeness to arcs that did not make the intersection (eps1)
    near_arc = distance_to_arcs(arc, xy, pts) < eps1
    if endpoint_exclusion > 0:
        # every arc through beacon j passes through P'_j, so closeness to arcs means nothing next
        # to a beacon: there such arcs do not score (otherwise noise makes points near a beacon win)
        d_end = np.hypot(pts[:, None, 0] - xy[None, :, 0], pts[:, None, 1] - xy[None, :, 1])
        close = d_end < endpoint_exclusion  # (K, N)
        near_arc &= ~(close[:, arc["i"]] | close[:, arc["j"]])
    k = np.arange(len(pts))
    near_arc[k, src[:, 0]] = False
    near_arc[k, src[:, 1]] = False
    arc_score = near_arc.sum(1)
    # score 2: closeness to other intersections (eps2)
    from scipy.spatial import cKDTree

    counts = np.asarray(cKDTree(pts).query_ball_point(pts, eps2, return_length=True)) - 1
    if scoring == "sum":  # the thesis: one score, both kinds of closeness count 1
        score = arc_score + counts
    elif scoring == "arcs-first":
        # closeness to arcs ranks first, intersection neighbours break ties: an outlier's
        # intersections a few cm from the true point are near many true intersections (eps2)
        # but near few arcs (eps1), so they no longer outscore the true cluster
        score = arc_score * (len(pts) + 1) + counts
    else:
        raise ValueError(f"scoring must be 'arcs-first' or 'sum', got {scoring!r}")
    top = score == score.max()
    if score.max() < 1:
        return Pose.invalid(
            "no two measurements agree (all intersection scores are zero)", METHOD, obs.n_total
        )
    # The thesis averages the top-scoring intersections. An outlier's arc that passes within eps1
    # of the true point makes intersections there that score as high, so we take the weighted
    # coordinate-wise median of the top group instead (equal to the mean for a tight group),
    # weighting by the sine of the arcs' crossing angle (near-tangent arcs give imprecise points).
    w = np.maximum(crossing[top], 1e-6)
    cx, cy = _weighted_median(pts[top, 0], w), _weighted_median(pts[top, 1], w)
    used = np.unique(np.concatenate([arc["i"][src[top].ravel()], arc["j"][src[top].ravel()]]))
    beta = np.arctan2(xy[used, 1] - cy, xy[used, 0] - cx)
    d = wrap(beta - az[used])
    ref = float(circular_mean(d))
    ref = float(wrap(ref + np.median(wrap(d - ref))))
    # keep the beacons whose direction agrees with the robust heading within the angle eps1
    # subtends at their distance (plus one eps2-sized slack for noisy groups)
    dist = np.hypot(xy[used, 0] - cx, xy[used, 1] - cy)
    agree = np.abs(wrap(d - ref)) <= np.arctan2(eps1 + eps2, np.maximum(dist, 1e-9))
    if agree.sum() >= 2:
        used = used[agree]
        beta = beta[agree]
    heading = float(circular_mean(beta - az[used]))
    eps = wrap(az[used] - beta + heading)
    problem = geometry_problem(xy, used, float(cx), float(cy))
    if problem:
        return Pose.invalid(problem, METHOD, obs.n_total)
    return Pose(
        x=float(cx),
        y=float(cy),
        z=height_from_elevations(obs.xyz, obs.elevation, float(cx), float(cy), used),
        heading=heading,
        inliers=obs.to_caller(used),
        outliers=obs.outliers_of(used),
        residual_rms=float(math.sqrt(np.mean(eps * eps))),
        method=METHOD,
    )
