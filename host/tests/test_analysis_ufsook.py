"""UFSOOK BER (eq. 2.9, 2.12–2.13, 2.25, 2.28, 2.39–2.41) for the parameters of Figures 2.4–2.6."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.ufsook import ber_table, ber_with_noise, closed_form
from ringdot.errors import RingdotError

P = dict(
    slip_frac=0.025, exposure_frac=0.05, low=5.0, high=25.0
)  # δ/T = 0.025, S/T = 0.05, FS = 20


def test_closed_form_levels():
    q = np.array([0.0, 5.0, 9.0, 15.0, 21.0, 24.9, 25.0, 30.0])
    r = closed_form(q, **P)
    assert r["q0a"] == pytest.approx(15 - 5) and r["q0b"] == pytest.approx(
        15 + 5
    )  # Q0 ∓ FS/4 (§2.2.2)
    assert r["space"].tolist() == pytest.approx([0, 0.05, 0.05, 0.05, 0.05, 0.05, 0, 0])  # eq. 2.9
    assert r["mark"][3] == pytest.approx(0.05)  # minimum 2δ/T (eq. 2.25)
    assert r["mark"][1] == pytest.approx(0.1)  # 2S/T at A_L (eq. 2.29)
    assert r["mark"][2] == pytest.approx(2 * 0.05 * abs(30 - 18) / 20)
    assert r["mark"][0] == 1.0 and r["mark"][-1] == 1.0
    big = closed_form(q, slip_frac=0.08, exposure_frac=0.05, low=5, high=25)  # δ ≥ S: eq. 2.28
    assert big["mark"][2:6].tolist() == pytest.approx([0.16] * 4)


def test_noise_free_numeric_matches_closed_form():
    q = np.linspace(5.5, 24.5, 39)
    num = ber_with_noise(q, noise_sigma=0.0, points=20000, **P)
    cf = closed_form(q, **P)
    assert np.max(np.abs(num["space"] - cf["space"])) < 2e-3
    assert np.max(np.abs(num["mark"] - cf["mark"])) < 2e-3


def test_noise_pulse_at_extremes_eq_2_40():
    r = ber_with_noise(np.array([5.0, 25.0, 15.0]), noise_sigma=0.02, **P)
    expect = 0.25 + (0.025 - 0.05) / 2  # eq. 2.40–2.41: 0.2375
    assert r["space"][0] == pytest.approx(expect, abs=0.003)
    assert r["space"][1] == pytest.approx(expect, abs=0.003)
    assert r["space"][2] == pytest.approx(0.05, abs=0.002)  # barely affected at Q0


def test_more_noise_more_errors_near_extremes():
    q = np.array([7.0])
    lo = ber_with_noise(q, noise_sigma=0.2, **P)["mark"][0]
    hi = ber_with_noise(q, noise_sigma=2.0, **P)["mark"][0]
    assert hi > lo


def test_table_and_bad_input():
    t = ber_table(np.array([10.0, 15.0]), n=4, fps=30, **P)
    assert t["f_space_hz"] == pytest.approx(120) and t["f_mark_hz"] == pytest.approx(
        105
    )  # §2 example
    with pytest.raises(RingdotError):
        closed_form(np.array([1.0]), slip_frac=0.025, exposure_frac=0.7, low=5, high=25)
    with pytest.raises(RingdotError):
        ber_table(np.array([1.0]), n=0, fps=30, **P)
