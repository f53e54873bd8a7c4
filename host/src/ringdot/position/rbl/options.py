"""Tuning of RBL (:class:`RblOptions`); the defaults follow §7.3.1 of the dissertation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..error_model import DEFAULT_BEACON_WIDTH, DEFAULT_DELTA_ALPHA_D, AngularErrorModel


@dataclass(frozen=True)
class RblOptions:
    """Options of :func:`ringdot.position.rbl.locate_rbl` (keyword arguments of the same names)."""

    delta_alpha_d: float = DEFAULT_DELTA_ALPHA_D  # eq. 7.1: centre-detection angle error bound
    beacon_width: float = DEFAULT_BEACON_WIDTH  # W of eq. 7.2 (metres)
    p_hit: float = 0.999  # eq. 7.5 design probability
    p_star: float = 0.9  # P* of eq. 7.4 (good geometry given inliers)
    # N_B - N_GOOD bound of eq. 7.6 for the sampled budget; None: 40 % of the beacons (at least 3)
    max_outliers: int | None = None
    # every triplet (shuffled) while C(N,3) is at most this: N <= 15 by default, so 12 beacons
    # try all 220 triplets as the dissertation's evaluation does
    exhaustive_up_to: int = 455
    trials: int | None = None  # force this many sampled triplets
    sampling: str = "guided"  # beyond exhaustive_up_to: "guided" (azimuth sectors) or "uniform"
    refine: str = "lm"  # "lm", "nelder-mead" or "none"
    reclassify: bool = True  # after refinement, re-test every beacon once and refine again
    sin_eps: float = 1e-6  # |sin alpha_ij| below this: the pair is on one line with the camera
    det_eps: float = 1e-12  # relative Gram determinant below this: camera on the triplet's circle
    max_position_std: float = 1.0  # metres of position std for d_alpha_d noise; worse -> invalid
    seed: int | None = 0  # sampled triplets; fixed by default so results are reproducible
    max_iter: int = 30  # LM iterations
    adaptive: bool = True  # single frame: stop once N_Q of eq. 7.6 for the inliers seen is reached

    @property
    def error_model(self) -> AngularErrorModel:
        return AngularErrorModel(self.delta_alpha_d, self.beacon_width)


def parse_options(options: dict[str, Any]) -> RblOptions:
    """RblOptions from keyword arguments; an unknown name is a TypeError naming locate_rbl."""
    try:
        opts = RblOptions(**options)
    except TypeError as exc:
        raise TypeError(f"locate_rbl: {exc}") from None
    if opts.refine not in ("lm", "nelder-mead", "none"):
        raise ValueError(f"refine must be 'lm', 'nelder-mead' or 'none', got {opts.refine!r}")
    if opts.sampling not in ("guided", "uniform"):
        raise ValueError(f"sampling must be 'guided' or 'uniform', got {opts.sampling!r}")
    if not (math.isfinite(opts.delta_alpha_d) and opts.delta_alpha_d >= 0):
        raise ValueError(f"delta_alpha_d must be >= 0, got {opts.delta_alpha_d!r}")
    return opts
