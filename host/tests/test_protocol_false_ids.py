"""No false IDs: 10^5 frames of noise or random samples decode to nothing, for every coding (issue
2)."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import decode_samples

N = 100_000


def noise_frames(seed: int) -> np.ndarray:
    """10^5 frames: uniform, Gaussian around a level, random two-level, three-level and biased
    two-level."""
    rng = np.random.default_rng(seed)
    k = N // 5
    parts = [
        rng.uniform(0, 255, k),
        100 + rng.normal(0, 5, k),
        40 + 120.0 * rng.integers(0, 2, k),
        40 + 60.0 * rng.integers(0, 3, k),
        40 + 120.0 * (rng.random(k) < 0.75),
    ]
    x = np.concatenate(parts)
    assert x.size == N
    return x + 1.0  # positive (blob areas for TUPSOOK)


@pytest.mark.parametrize("coding", ["rupsook", "tupsook", "upsook", "ufsook", "lookup"])
def test_noise_decodes_to_nothing_b5(coding):
    assert decode_samples(coding, 5, noise_frames(11)) == []


@pytest.mark.parametrize("coding", ["rupsook", "tupsook"])
@pytest.mark.parametrize("bits", [1, 9, 16])
def test_noise_decodes_to_nothing_other_widths(coding, bits):
    assert decode_samples(coding, bits, noise_frames(bits)) == []


def test_rupsook_short_header_noise():
    assert decode_samples("rupsook", 9, noise_frames(3), header="short") == []


@pytest.mark.parametrize("coding", ["rupsook", "tupsook", "upsook", "ufsook", "lookup"])
def test_noise_decodes_to_nothing_with_a_fixed_threshold(coding):
    assert decode_samples(coding, 9, noise_frames(21), threshold=100.0) == []
