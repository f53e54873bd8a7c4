"""Exact inputs give exact poses; degenerate input gives invalid poses, never exceptions."""

import math

import numpy as np
import pytest
from ringdot.position import (
    locate_hial,
    locate_lookup,
    locate_mex,
    locate_pnp,
    locate_rbl,
    locate_rbl_batch,
    predict_bearings,
)
from ringdot.position.angles import wrap


def scene(rng, n, z_cam=0.4):
    b = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(2.6, 3.6, n)])
    lo, hi = b[:, :2].min(0) + 0.5, b[:, :2].max(0) - 0.5
    cam = np.array([*rng.uniform(lo, hi), z_cam])
    heading = rng.uniform(-math.pi, math.pi)
    az, el = predict_bearings(b, *cam, heading)
    return b, cam, heading, az, el


def heading_error(a, b):
    return abs(wrap(a - b))


@pytest.mark.parametrize(
    "method,tol,kw",
    [
        (locate_rbl, 1e-9, {}),
        (locate_rbl, 1e-7, {"refine": "nelder-mead"}),
        (locate_hial, 1e-6, {}),
        (locate_lookup, 1e-8, {"camera_z": 0.4}),
        (locate_pnp, 1e-6, {}),
        (locate_mex, 0.03, {}),
    ],
)
def test_exact_inputs_give_exact_pose(method, tol, kw):
    rng = np.random.default_rng(11)
    for _ in range(8):
        b, cam, heading, az, el = scene(rng, int(rng.integers(5, 9)))
        pose = method(b, az, el, **kw)
        assert pose.valid, pose.reason
        assert math.hypot(pose.x - cam[0], pose.y - cam[1]) < tol
        assert heading_error(pose.heading, heading) < max(tol, 1e-9) * 10
        assert pose.z is not None and abs(pose.z - cam[2]) < max(tol, 1e-6) * 10
        assert len(pose.outliers) == 0


def test_rbl_three_beacons_minimal_case():
    b = np.array([[0.0, 0.0, 3.0], [4.0, 0.5, 3.0], [1.0, 4.0, 3.0]])
    az, el = predict_bearings(b, 1.5, 1.2, 0.0, 2.0)
    pose = locate_rbl(b, az, el)
    assert pose.valid and math.hypot(pose.x - 1.5, pose.y - 1.2) < 1e-9
    assert abs(pose.z) < 1e-9


def test_rbl_sin_zero_pair_uses_line_equation():
    # camera exactly between beacons 0 and 1: alpha_01 = pi (eq. 7.18 case)
    b = np.array([[-2.0, 0.0, 3.0], [2.0, 0.0, 3.0], [0.5, 3.0, 3.0], [-1.0, -3.0, 3.0]])
    az, _ = predict_bearings(b, 0.0, 0.0, 0.0, 0.7)
    for sub in ([0, 1, 2], [0, 1, 2, 3]):
        pose = locate_rbl(b[sub], az[sub])
        assert pose.valid, pose.reason
        assert math.hypot(pose.x, pose.y) < 1e-9 and heading_error(pose.heading, 0.7) < 1e-9


@pytest.mark.parametrize("heading", [math.pi - 1e-9, -math.pi + 1e-9, math.pi, 3.0, -3.1])
def test_heading_wraps(heading):
    rng = np.random.default_rng(3)
    b, cam, _, _, _ = scene(rng, 6)
    az, el = predict_bearings(b, *cam, heading)
    for method in (locate_rbl, locate_hial):
        pose = method(b, az + 4 * math.pi, el)  # azimuths given unwrapped still work
        assert pose.valid
        assert -math.pi <= pose.heading < math.pi
        assert heading_error(pose.heading, heading) < 1e-8


def test_beacons_on_the_horizon():
    # beacons at the camera's height: elevation 0, rays at 90 deg off axis
    rng = np.random.default_rng(5)
    b = np.column_stack([rng.uniform(-6, 6, (6, 2)), np.full(6, 1.0)])
    az, el = predict_bearings(b, 0.3, -0.2, 1.0, 1.1)
    assert np.allclose(el, 0.0)
    for method in (locate_rbl, locate_hial):
        pose = method(b, az, el)
        assert pose.valid and math.hypot(pose.x - 0.3, pose.y + 0.2) < 1e-6
        assert abs(pose.z - 1.0) < 1e-6
    assert not locate_pnp(b, az, el).valid  # PnP cannot use rays at 90 deg


def test_batch_matches_single_calls_and_handles_missing():
    rng = np.random.default_rng(8)
    b, cam, heading, az, el = scene(rng, 8)
    frames = np.tile(az, (4, 1)) + rng.uniform(-0.003, 0.003, (4, 8))
    frames[1, 2] = np.nan
    frames[2, :6] = np.nan  # only 2 left: invalid
    batch = locate_rbl_batch(b, frames, exhaustive_up_to=1000)
    for k in (0, 1, 3):
        single = locate_rbl(b, frames[k], exhaustive_up_to=1000)
        assert batch[k].valid and single.valid
        assert abs(batch[k].x - single.x) < 1e-7 and abs(batch[k].y - single.y) < 1e-7
    assert 2 in batch[1].outliers
    assert not batch[2].valid


def test_degenerate_inputs_are_invalid_not_exceptions():
    b = np.array([[0.0, 0.0, 3.0], [2.0, 0.0, 3.0], [4.0, 0.0, 3.0], [6.0, 0.0, 3.0]])
    # fewer than 3 beacons
    az, el = predict_bearings(b[:2], 1.0, 2.0, 0.0, 0.0)
    for method in (locate_rbl, locate_hial, locate_mex):
        p = method(b[:2], az, el)
        assert not p.valid and "at least 3" in p.reason
    # all collinear with the camera on the beacons' line
    az, el = predict_bearings(b, -3.0, 0.0, 0.0, 0.4)
    for method in (locate_rbl, locate_hial, locate_mex, locate_lookup):
        p = method(b, az, el)
        assert not p.valid or method is locate_mex, p
    # camera on the circle through all beacons
    ang = np.array([0.3, 1.7, 2.9, 4.4])
    bc = np.column_stack([5 * np.cos(ang), 5 * np.sin(ang), np.full(4, 3.0)])
    az, el = predict_bearings(bc, 5 * math.cos(5.5), 5 * math.sin(5.5), 0.0, 0.2)
    for method in (locate_rbl, locate_hial):
        p = method(bc, az, el)
        assert not p.valid, (method, p)
        assert p.reason
    # NaN angles
    b2, cam, h, az, el = scene(np.random.default_rng(2), 5)
    az_nan = az.copy()
    az_nan[:3] = np.nan
    for method in (locate_rbl, locate_hial, locate_mex, locate_pnp):
        assert not method(b2, az_nan, el).valid
    # one NaN is dropped and reported as an outlier; the pose is still exact
    az_nan = az.copy()
    az_nan[1] = np.nan
    p = locate_rbl(b2, az_nan, el)
    assert p.valid and 1 in p.outliers and math.hypot(p.x - cam[0], p.y - cam[1]) < 1e-9
    # duplicate IDs
    p = locate_rbl(b2, az, el, ids=[1, 2, 3, 3, 4])
    assert not p.valid and "duplicate" in p.reason
    rec = p.to_record([1, 2, 3, 3, 4], frame=0, t=0.0)
    assert rec["x"] is None and rec["heading"] is None and rec["residual_rms"] is None


def test_collinear_beacons_seen_from_off_the_line_are_fine():
    b = np.array([[0.0, 0.0, 3.0], [2.0, 0.0, 3.0], [4.0, 0.0, 3.0], [6.0, 0.0, 3.0]])
    az, el = predict_bearings(b, 2.5, 3.0, 0.0, -0.4)
    p = locate_rbl(b, az, el)
    assert p.valid and math.hypot(p.x - 2.5, p.y - 3.0) < 1e-9


def test_lookup_one_and_two_beacons():
    b = np.array([[1.0, 2.0, 3.0], [4.0, -1.0, 3.0]])
    az, el = predict_bearings(b, 0.5, 0.5, 0.2, 2.2)
    p = locate_lookup(b[:1], az[:1], el[:1], compass_heading=2.2, camera_z=0.2)
    assert p.valid and math.hypot(p.x - 0.5, p.y - 0.5) < 1e-9
    assert not locate_lookup(b[:1], az[:1], el[:1]).valid  # no compass
    p = locate_lookup(b, az, el, camera_z=0.0)  # wrong height: same-height beacons absorb it
    assert p.valid and math.hypot(p.x - 0.5, p.y - 0.5) < 1e-9
    assert heading_error(p.heading, 2.2) < 1e-9 and abs(p.z - 0.2) < 1e-9


def test_rbl_rejects_outliers_and_reports_them():
    rng = np.random.default_rng(21)
    b, cam, heading, az, el = scene(rng, 10)
    az = az + rng.uniform(-0.002, 0.002, 10)
    az[[2, 7]] += [0.6, -1.4]
    p = locate_rbl(b, az, el)
    assert p.valid and set(p.outliers.tolist()) == {2, 7}
    assert math.hypot(p.x - cam[0], p.y - cam[1]) < 0.05


def test_lm_and_nelder_mead_reach_the_same_optimum():
    rng = np.random.default_rng(31)
    for _ in range(5):
        b, cam, heading, az, el = scene(rng, 9)
        noisy = az + rng.uniform(-1, 1, 9) * math.radians(0.4)
        lm = locate_rbl(b, noisy, el, refine="lm")
        nm = locate_rbl(b, noisy, el, refine="nelder-mead")
        assert lm.valid and nm.valid
        assert math.hypot(lm.x - nm.x, lm.y - nm.y) < 1e-5
        assert heading_error(lm.heading, nm.heading) < 1e-5
        assert lm.residual_rms <= nm.residual_rms + 1e-12


def test_trial_count_eq_7_6_and_random_triplets():
    from ringdot.position.rbl import RblOptions, choose_triplets, trial_count

    # eq. 7.6 by hand: C(9,3)/C(12,3) = 84/220, times P* = 0.9
    p = 84 / 220 * 0.9
    assert trial_count(12, 9, 0.999, 0.9) == pytest.approx(math.log(0.001) / math.log(1 - p))
    assert trial_count(12, 2) == math.inf
    t = choose_triplets(50, RblOptions())
    assert 0 < len(t) < math.comb(50, 3)
    assert np.all((t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2]))
    assert len(choose_triplets(5, RblOptions())) == 10  # N_Q >= C(5,3): all triplets
    # 50 beacons, 8 of them outliers, sampled triplets still find the pose
    rng = np.random.default_rng(12)
    b, cam, heading, az, el = scene(rng, 50)
    az = az + rng.uniform(-1, 1, 50) * math.radians(0.2)
    bad = rng.choice(50, 8, replace=False)
    az[bad] += rng.uniform(0.3, 2.5, 8)
    pose = locate_rbl(b, az, el)
    assert pose.valid and set(bad.tolist()) <= set(pose.outliers.tolist())
    assert math.hypot(pose.x - cam[0], pose.y - cam[1]) < 0.05
