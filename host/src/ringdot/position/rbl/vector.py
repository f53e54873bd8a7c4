"""RBL kernels for F frames of one beacon set at once (numpy; NaN azimuth = beacon not seen).

Every frame tries the same triplets, all of them: there is no early stop.
"""

from __future__ import annotations

import numpy as np

from ..angles import wrap
from .inliers import angle_errors, supporting
from .linear import initial_estimates
from .normalise import Normaliser
from .options import RblOptions
from .ransac import Hypotheses
from .refine import refine_lm, refine_nelder_mead


class FrameKernels:
    """:class:`~ringdot.position.rbl.ransac.Kernels` for azimuths (F, N) of N beacons."""

    def __init__(self, norm: Normaliser, xy: np.ndarray, azimuth: np.ndarray, opts: RblOptions):
        self.xy = norm.fwd(xy)
        self.az = np.atleast_2d(np.asarray(azimuth, dtype=float))
        self.scale = norm.s
        self.opts = opts
        self.model = opts.error_model

    def supporters(self, x, y, phi):
        eps, dist = angle_errors(self.xy, self.az, x, y, phi)
        return supporting(eps, dist * self.scale, self.model)

    def search(self, triplets: np.ndarray, stop_early: bool) -> Hypotheses:
        opts, az = self.opts, self.az
        f = az.shape[0]
        x0, y0, phi, ok = initial_estimates(self.xy, az, triplets, opts.sin_eps, opts.det_eps)
        # step 3: supporters of every hypothesis (F, T, N)
        eps, dist = angle_errors(self.xy, az[:, None, :], x0, y0, phi)
        sup = supporting(eps, dist * self.scale, self.model)
        # The triplet's own beacons support it by construction (eq. 7.26 note) -- except that
        # the linear estimate depends on the angle differences only through cot(alpha_ij), which
        # is blind to one azimuth being off by exactly pi (a beacon seen in the opposite
        # direction). So the members are tested like every other beacon, and a triplet whose
        # member fails is discarded.
        t_idx = np.arange(triplets.shape[0])
        any_triplet = ok.any(axis=1)
        ok = ok & sup[:, t_idx[:, None], triplets].all(axis=-1)
        ns = sup.sum(-1)
        e = np.where(sup, eps * eps, 0.0).sum(-1) / np.maximum(ns, 1)  # eq. 7.27
        # steps 4-5: most supporters, then smallest error
        ns_key = np.where(ok, ns, -1)
        best_ns = ns_key.max(axis=1)
        best = np.argmin(np.where(ns_key == best_ns[:, None], e, np.inf), axis=1)
        fr = np.arange(f)
        valid = best_ns >= 3
        return Hypotheses(
            np.where(valid, x0[fr, best], 0.0),
            np.where(valid, y0[fr, best], 0.0),
            np.where(valid, phi[fr, best], 0.0),
            sup[fr, best] & valid[:, None],
            valid,
            any_triplet,
        )

    def refine(self, how, x, y, phi, support, frames):
        x, y, phi = x.copy(), y.copy(), phi.copy()
        idx = np.flatnonzero(frames)
        if idx.size == 0:
            return x, y, phi
        if how == "lm":
            rx, ry, rp = refine_lm(
                self.xy,
                self.az[idx],
                support[idx].astype(float),
                x[idx],
                y[idx],
                phi[idx],
                self.opts.max_iter,
            )
            x[idx], y[idx], phi[idx] = rx, ry, rp
        else:
            for k in idx:
                rows = np.flatnonzero(support[k])
                x[k], y[k], phi[k] = refine_nelder_mead(
                    self.xy, self.az[k], rows, x[k], y[k], phi[k]
                )
        return x, y, phi

    def final_heading(self, x, y, phi, support):
        w = support.astype(float)
        wsum = np.maximum(w.sum(1), 1)
        eps, _ = angle_errors(self.xy, self.az, x, y, phi)
        phi = wrap(phi - np.where(support, eps, 0.0).sum(1) / wsum)  # eq. 7.29 / 7.33
        eps, _ = angle_errors(self.xy, self.az, x, y, phi)
        rms = np.sqrt(np.where(support, eps * eps, 0.0).sum(1) / wsum)
        return phi, rms
