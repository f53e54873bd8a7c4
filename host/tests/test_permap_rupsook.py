"""RUPSOOK PER map (Figure 5.5, eq. 5.22): the ideal error-free region matches eq. 5.14, and noise,
jitter, frequency error and saturation shrink or shift it as §5.3.1 describes."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.rupsook import design
from ringdot.errors import RingdotError
from ringdot.sim.permap import parse_range, per_map

BASE = dict(
    bits=5, fps=30.0, exposure_s=100e-6, low=40.0, high=160.0, packets=100
)  # Table 5.1, simulations
SPB = np.array([3.0, 3.2, 3.4, 3.5, 3.6, 3.8, 3.9, 4.0, 4.2, 4.3, 4.5])
Q = np.array([48.0, 55.0, 100.0, 145.0, 152.0, 200.0, 240.0, 250.0, 260.0, 300.0])


def per(**kw) -> np.ndarray:
    return np.asarray(per_map(spb_values=SPB, thresholds=Q, **{**BASE, **kw})["per"])


def at(p: np.ndarray, spb: float, q: float) -> float:
    return float(p[np.argmin(np.abs(SPB - spb)), np.argmin(np.abs(Q - q))])


@pytest.fixture(scope="module")
def ideal():
    return per()


def test_ideal_region_matches_eq_5_14(ideal):
    checked = 0
    for q in (48.0, 55.0, 100.0, 145.0, 152.0):
        # the threshold error is the only unsafe source here: λ = λ_Q (eq. 3.8), range from eq. 5.14
        d = design(30.0, 5, "long", exposure_s=100e-6, threshold_error=q - 100.0)
        lo, hi = d["spb_min"], d["spb_max"]
        for s in SPB:
            if lo + 0.02 < s < hi - 0.02:
                assert at(ideal, s, q) == 0.0, (s, q, lo, hi)
                checked += 1
            elif s < lo - 0.2 or s > hi + 0.2:
                assert at(ideal, s, q) > 0.3, (s, q, lo, hi)
                checked += 1
    assert checked >= 40
    d0 = design(30.0, 5, "long", exposure_s=100e-6)
    assert (d0["spb_min"], d0["spb_max"]) == pytest.approx((10 / 3, 4.0))
    # thresholds above A_H never work
    assert np.all(ideal[:, Q >= 200] == 1.0)


def test_noise_shrinks_the_threshold_range(ideal):
    noisy = per(noise_sigma=5.0)
    for s in (3.5, 3.6):
        assert at(ideal, s, 48.0) == 0.0 and at(noisy, s, 48.0) > 0.1  # within 3σ of A_L
        assert at(noisy, s, 100.0) == 0.0  # the middle survives


def test_jitter_shrinks_the_spb_range(ideal):
    jit = per(jitter_s=100e-6)
    assert np.all(ideal[SPB == 4.0, :5] == 0.0)
    assert np.all(jit[SPB == 4.0, :5] > 0.0)
    assert at(jit, 3.5, 100.0) == 0.0 and at(jit, 3.6, 100.0) == 0.0


def test_frequency_error_shifts_the_region_right(ideal):
    slow = per(cam_freq_error_hz=-0.1)  # camera at 29.9 Hz (Figure 5.5 d)
    assert at(ideal, 3.4, 100.0) == 0.0 and at(slow, 3.4, 100.0) > 0.3
    assert at(ideal, 4.3, 100.0) == 1.0 and at(slow, 4.3, 100.0) == 0.0


def test_combined_errors_shrink_and_shift(ideal):
    both = per(noise_sigma=5.0, jitter_s=100e-6, cam_freq_error_hz=-0.1)
    ok_ideal = ideal == 0.0
    ok_both = both == 0.0
    assert ok_both.sum() < ok_ideal.sum()
    spb_grid = np.broadcast_to(SPB[:, None], ideal.shape)
    assert spb_grid[ok_both].mean() > spb_grid[ok_ideal].mean() + 0.2


def test_saturation_truncates_the_threshold_range():
    sat = per(high=400.0, saturation=255.0)  # Figure 5.5 f: 40..400 saturated at 255
    unsat = per(high=400.0)
    for s in (3.5, 3.6):
        assert at(sat, s, 240.0) == 0.0 and at(sat, s, 250.0) == 0.0
        assert at(sat, s, 260.0) == 1.0 and at(sat, s, 300.0) == 1.0
        assert at(unsat, s, 260.0) == 0.0 and at(unsat, s, 300.0) == 0.0


def test_parse_range_and_bad_input():
    assert parse_range("2.5:5:0.5", "spb").tolist() == pytest.approx([2.5, 3.0, 3.5, 4.0, 4.5, 5.0])
    assert parse_range("7", "x").tolist() == [7.0]
    for bad in ("a:b:c", "1:0:1", "1:2:0", "1:2"):
        with pytest.raises(RingdotError, match="--spb"):
            parse_range(bad, "spb")
    with pytest.raises(RingdotError, match="rupsook"):
        per_map(coding="upsook", spb_values=SPB, thresholds=Q, **BASE)
