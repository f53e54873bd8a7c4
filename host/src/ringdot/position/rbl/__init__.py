"""RBL: RANSAC-based localisation from azimuth-only angle differences (dissertation §7).

The camera looks up (or its tilt was compensated), so each identified beacon i gives one azimuth
alpha_i in the camera frame; the unknowns are the camera's (x, y) and its heading phi, with
beta_i = alpha_i + phi the world direction from the camera to beacon i (eq. 7.19-7.22).

One module per step of §7.2, each with a numpy kernel (many frames) and, where it pays, a
plain-float kernel (one frame):

- :mod:`.sampling` -- step 1, triplets and their number N_Q (eq. 7.4-7.6), guided sampling;
- :mod:`.linear` -- step 2, linear estimate per triplet (eq. 7.7-7.20);
- :mod:`.inliers` -- step 3, location-dependent inlier test and ranking (eq. 7.21-7.27);
- :mod:`.refine` -- step 6, refinement (eq. 7.28-7.33), precision check, covariance;
- :mod:`.ransac` -- the one driver over the steps; :mod:`.scalar` / :mod:`.vector` its kernels;
- :mod:`.locate` -- :func:`locate_rbl`, :func:`locate_rbl_batch`; :mod:`.least_squares` a reference.
"""

from .least_squares import locate_least_squares
from .locate import locate_rbl, locate_rbl_batch
from .options import RblOptions
from .refine import position_std, refine_lm
from .sampling import choose_triplets, trial_count

__all__ = [
    "RblOptions",
    "choose_triplets",
    "locate_least_squares",
    "locate_rbl",
    "locate_rbl_batch",
    "position_std",
    "refine_lm",
    "trial_count",
]
