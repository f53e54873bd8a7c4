"""RBL step 1: which beacon triplets to try, and how many (dissertation §7.2.1, eq. 7.4-7.6).

While C(N, 3) is small (``exhaustive_up_to``) every triplet is tried, in a fixed shuffled order so
that an early stop (eq. 7.6 for the best supporter count so far) still sees a random sample.
Beyond that N_Q of eq. 7.6 triplets are drawn for an assumed outlier bound (``max_outliers``,
default 40 % of the beacons). Guided sampling (the default for a single frame) takes one beacon
from each of three 120 degree azimuth sectors (rotated at random per trial): the linear estimate
of a triplet seen in widely spread directions is well conditioned, so fewer trials are wasted on
hypotheses that are too poor to collect their inliers (a larger P* in eq. 7.4).
"""

from __future__ import annotations

import math
from functools import lru_cache
from itertools import combinations

import numpy as np

from .options import RblOptions


def trial_count(n_beacons: int, n_good: int, p_hit: float = 0.999, p_star: float = 0.9) -> float:
    """Random triplets N_Q needed for a reliable one with probability ``p_hit`` (eq. 7.6)."""
    if n_good < 3:
        return math.inf
    p = math.comb(n_good, 3) / math.comb(n_beacons, 3) * p_star  # eq. 7.4
    if p >= 1.0:
        return 1.0
    return math.log(1.0 - p_hit) / math.log(1.0 - p)


def outlier_bound(n: int, opts: RblOptions) -> int:
    """N_B - N_GOOD assumed when the budget of eq. 7.6 is computed."""
    if opts.max_outliers is not None:
        return int(opts.max_outliers)
    return max(3, int(math.ceil(0.4 * n)))


def may_stop_early(opts: RblOptions) -> bool:
    """A single frame may stop at N_Q of eq. 7.6 for the best supporter count found so far,
    unless the caller fixed the number of trials."""
    return opts.adaptive and opts.trials is None


def choose_triplets(n: int, opts: RblOptions, azimuth: np.ndarray | None = None) -> np.ndarray:
    """Triplets (T, 3) to try for ``n`` beacons: all (shuffled) or N_Q sampled ones (eq. 7.6).

    ``azimuth`` (n,) of one frame enables guided sampling; without it sampling is uniform.
    """
    total = math.comb(n, 3)
    if opts.trials is not None:
        count = int(opts.trials)
    elif total <= opts.exhaustive_up_to:
        count = total
    else:
        nq = trial_count(n, n - outlier_bound(n, opts), opts.p_hit, opts.p_star)
        count = total if nq >= total else int(math.ceil(nq))
    count = max(count, 1)
    if count >= total:
        return _all_triplets_shuffled(n)
    guided = opts.sampling == "guided" and azimuth is not None
    if opts.seed is None:
        rng = np.random.default_rng()
        return _sector_triplets(azimuth, count, rng) if guided else _uniform_triplets(n, count, rng)
    if guided:
        return _sector_triplets(azimuth, count, np.random.default_rng(int(opts.seed)))
    return _seeded_uniform_triplets(n, count, int(opts.seed))


@lru_cache(maxsize=64)
def all_triplets(n: int) -> np.ndarray:
    """Every triplet of [0, n) in lexicographic order (read-only)."""
    t = np.array(list(combinations(range(n), 3)), dtype=np.intp).reshape(-1, 3)
    t.setflags(write=False)
    return t


@lru_cache(maxsize=64)
def _all_triplets_shuffled(n: int) -> np.ndarray:
    t = all_triplets(n)[np.random.default_rng(12345).permutation(math.comb(n, 3))]
    t.setflags(write=False)
    return t


def _uniform_triplets(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` triplets of distinct indices in [0, n) (drawn without a per-triplet loop)."""
    a = rng.integers(0, n, count)
    b = rng.integers(0, n - 1, count)
    b = b + (b >= a)
    c = rng.integers(0, n - 2, count)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    c = c + (c >= lo)
    c = c + (c >= hi)
    return np.column_stack([a, b, c])


@lru_cache(maxsize=256)
def _seeded_uniform_triplets(n: int, count: int, seed: int) -> np.ndarray:
    t = _uniform_triplets(n, count, np.random.default_rng(seed))
    t.setflags(write=False)
    return t


def _sector_triplets(azimuth: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """One beacon from each of three 120 degree azimuth sectors per trial (guided sampling).

    The sectors start at a random angle per trial; a trial with an empty sector is drawn
    uniformly instead (beacons all to one side of the camera).
    """
    a = np.asarray(azimuth, dtype=float)
    n = a.size
    start = rng.uniform(0.0, 2.0 * math.pi, count)
    sector = np.floor(((a[None, :] - start[:, None]) % (2.0 * math.pi)) / (2.0 * math.pi / 3.0))
    sector = np.minimum(sector, 2)  # (count, n)
    keys = rng.random((count, n))
    picks, found = [], np.ones(count, dtype=bool)
    for k in range(3):
        kk = np.where(sector == k, keys, -1.0)
        j = np.argmax(kk, axis=1)
        found &= kk[np.arange(count), j] >= 0.0
        picks.append(j)
    t = np.column_stack(picks)
    if not found.all():
        t[~found] = _uniform_triplets(n, int((~found).sum()), rng)
    return t
