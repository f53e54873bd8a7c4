"""RBL kernels for one frame in plain floats (a dozen beacons: several times faster than numpy).

The search loop stops early, when asked, once the trials reach N_Q of eq. 7.6 for the best
supporter count seen so far (at once when every beacon supports).
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import TWO_PI, wrap
from .inliers import supporters
from .linear import linear_triplet
from .normalise import Normaliser
from .options import RblOptions
from .ransac import Hypotheses
from .refine import refine_lm_one, refine_nelder_mead
from .sampling import trial_count


class ScalarKernels:
    """:class:`~ringdot.position.rbl.ransac.Kernels` for one frame (F = 1) of N beacons."""

    def __init__(self, norm: Normaliser, xy: np.ndarray, azimuth: np.ndarray, opts: RblOptions):
        xy_n = norm.fwd(xy)
        self.xy = xy_n
        self.xs, self.ys = xy_n[:, 0].tolist(), xy_n[:, 1].tolist()
        self.az = np.asarray(azimuth, dtype=float)
        self.a = self.az.tolist()
        self.scale = norm.s
        self.opts = opts
        self.model = opts.error_model

    def _support_of(self, x: float, y: float, phi: float) -> tuple[list[int], float]:
        return supporters(self.xs, self.ys, self.a, x, y, phi, self.scale, self.model)

    def search(self, triplets: np.ndarray, stop_early: bool) -> Hypotheses:
        opts, n = self.opts, len(self.xs)
        best: tuple[int, float, float, float, float, list[int]] | None = None
        any_ok = False
        for t, tri in enumerate(triplets.tolist()):
            est = linear_triplet(self.xs, self.ys, self.a, tri, opts.sin_eps, opts.det_eps)
            if est is None:
                continue
            any_ok = True
            sup, e = self._support_of(*est)
            if not (tri[0] in sup and tri[1] in sup and tri[2] in sup):
                continue  # see vector.FrameKernels.search: an azimuth off by pi
            if best is None or len(sup) > best[0] or (len(sup) == best[0] and e < best[1]):
                best = (len(sup), e, est[0], est[1], est[2], sup)
            if stop_early and (
                best[0] == n or t + 1 >= trial_count(n, best[0], opts.p_hit, opts.p_star)
            ):
                break
        support = np.zeros((1, n), dtype=bool)
        if best is None:
            nan = np.array([math.nan])
            return Hypotheses(nan, nan, nan, support, np.array([False]), np.array([any_ok]))
        count, _, x, y, phi, sup = best
        support[0, sup] = True
        return Hypotheses(
            np.array([x]),
            np.array([y]),
            np.array([phi]),
            support,
            np.array([count >= 3]),
            np.array([any_ok]),
        )

    def supporters(self, x: np.ndarray, y: np.ndarray, phi: np.ndarray) -> np.ndarray:
        out = np.zeros((1, len(self.xs)), dtype=bool)
        if math.isfinite(x[0]):
            out[0, self._support_of(float(x[0]), float(y[0]), float(phi[0]))[0]] = True
        return out

    def refine(self, how, x, y, phi, support, frames):
        if not frames[0]:
            return x, y, phi
        rows = np.flatnonzero(support[0])
        if how == "lm":
            rx, ry, rp = refine_lm_one(
                [self.xs[i] for i in rows],
                [self.ys[i] for i in rows],
                [self.a[i] for i in rows],
                float(x[0]),
                float(y[0]),
                float(phi[0]),
                self.opts.max_iter,
            )
        else:
            rx, ry, rp = refine_nelder_mead(
                self.xy, self.az, rows, float(x[0]), float(y[0]), float(phi[0])
            )
        return np.array([rx]), np.array([ry]), np.array([rp])

    def final_heading(self, x, y, phi, support):
        rows = np.flatnonzero(support[0]).tolist()
        if not rows or not math.isfinite(x[0]):
            return phi, np.array([math.nan])
        xf, yf, p = float(x[0]), float(y[0]), float(phi[0])
        xs, ys, a, atan2, pi = self.xs, self.ys, self.a, math.atan2, math.pi

        def errors(p: float) -> list[float]:
            return [(a[i] - atan2(ys[i] - yf, xs[i] - xf) + p + pi) % TWO_PI - pi for i in rows]

        p = p - sum(errors(p)) / len(rows)  # eq. 7.29 / 7.33
        rms = math.sqrt(sum(e * e for e in errors(p)) / len(rows))
        return np.array([wrap(p)]), np.array([rms])
