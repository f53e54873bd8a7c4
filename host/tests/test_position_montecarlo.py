"""Reduced Monte Carlo studies: RBL matches MEX, resists outliers; HIAL ignores an outlier."""

import numpy as np
import pytest
from ringdot.sim.montecarlo import (
    HialStudyConfig,
    RblStudyConfig,
    hial_study,
    hial_tables,
    rbl_study,
    rbl_table,
    summarize,
)


@pytest.fixture(scope="module")
def rbl_results():
    cfg = RblStudyConfig(grid_half=5, realisations=3, mex_step=0.005, seed=4)
    return rbl_study(cfg)


def mean(res, k, m):
    return summarize(res["errors"][k][m])["mean"]


def test_rbl_equals_mex_without_outliers(rbl_results):
    rbl, mex = mean(rbl_results, 0, "rbl"), mean(rbl_results, 0, "mex")
    assert abs(rbl - mex) <= 0.03 * mex, (rbl, mex)
    assert rbl < 0.05  # centimetre level, as in §7.3.1
    assert summarize(rbl_results["errors"][0]["rbl"])["invalid"] == 0


def test_rbl_resists_outliers_mex_and_least_squares_do_not(rbl_results):
    base = mean(rbl_results, 0, "rbl")
    assert mean(rbl_results, 1, "rbl") <= 1.3 * base
    for k in (1, 3, 5):
        # RBL against the best possible: least squares on the correct beacons that are left.
        # (That bound itself grows with k -- fewer beacons, worse geometry -- so for 3 and 5
        # outliers "1.3x the outlier-free error" is out of reach for any method; see README.)
        assert mean(rbl_results, k, "rbl") <= 1.3 * mean(rbl_results, k, "oracle"), k
        assert mean(rbl_results, k, "rbl") < 0.1 * mean(rbl_results, k, "mex"), k
        assert mean(rbl_results, k, "mex") > 10 * mean(rbl_results, 0, "mex"), k
        assert mean(rbl_results, k, "lsq") > 10 * mean(rbl_results, 0, "lsq"), k
    text = rbl_table(rbl_results)
    assert "RBL" in text and "MEX" in text


def test_hial_with_exact_inputs_and_one_outlier_is_exact():
    res = hial_study(HialStudyConfig(realisations=3, studies=("outlier",)))["outlier"][1]
    for name in ("HIAL-4", "HIAL-5", "HIAL-6"):
        e = np.asarray(res[name]["2d"])
        assert np.isfinite(e).all()
        assert np.median(e) < 1e-6  # Table A.4: practically zero
        assert np.mean(e < 1e-6) >= 0.9
    assert summarize(res["PnP"]["2d"])["mean"] > 0.1  # the non-robust reference is pulled away


def test_hial_tilt_error_is_about_5_cm_per_degree():
    res = hial_study(HialStudyConfig(tilts_deg=(1.0, 2.0), tilt_directions=4, studies=("tilt",)))[
        "tilt"
    ]
    for t, r in res.items():
        m = summarize(r["HIAL-4"]["2d"])["mean"]
        assert 0.03 * t < m < 0.08 * t
    assert "Table A.1" in hial_tables({"tilt": res})
