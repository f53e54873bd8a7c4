"""RBL as the dissertation evaluates it (§7.3.1): shuffled outliers, trial budget, degenerate
geometry as invalid poses with a reason, and the covariance it reports."""

import math

import numpy as np
import pytest
from ringdot.position import locate_rbl, locate_rbl_batch, predict_bearings
from ringdot.position.rbl import RblOptions, choose_triplets, locate_least_squares, trial_count
from ringdot.sim.montecarlo import RblStudyConfig, rbl_beacons, rbl_measurements

CFG = RblStudyConfig()


def shuffled_case(rng, n_outliers, scenes):
    """(beacons, camera, azimuths, inlier mask) of §7.3.1 scenes with K shuffled outliers."""
    b = rbl_beacons()
    for _ in range(scenes):
        cam = rng.uniform(-10.0, 10.0, 2)
        heading = rng.uniform(-math.pi, math.pi)
        az = rbl_measurements(b, cam, heading, n_outliers, CFG, rng)
        true_az, _ = predict_bearings(b, cam[0], cam[1], 0.0, heading)
        # a shuffled beacon that happens to get an angle close to its own is no outlier
        good = np.abs((az - true_az + math.pi) % (2 * math.pi) - math.pi) < math.radians(3.0)
        yield b, cam, az, good


def mean_errors(n_outliers, scenes=300, **options):
    rng = np.random.default_rng(73)
    rbl, oracle, invalid = [], [], 0
    for b, cam, az, good in shuffled_case(rng, n_outliers, scenes):
        pose = locate_rbl(b, az, **options)
        ref = locate_least_squares(b[good], az[good])
        oracle.append(math.hypot(ref.x - cam[0], ref.y - cam[1]))
        if pose.valid:
            rbl.append(math.hypot(pose.x - cam[0], pose.y - cam[1]))
        else:
            invalid += 1
    return float(np.mean(rbl)), float(np.mean(oracle)), invalid


@pytest.mark.parametrize("n_outliers", [3, 5])
def test_shuffled_outliers_within_1_5x_of_the_oracle(n_outliers):
    rbl, oracle, invalid = mean_errors(n_outliers)
    assert invalid == 0
    assert rbl <= 1.5 * oracle, (rbl, oracle)


def test_the_old_budget_fails_five_shuffled_outliers():
    # 17 sampled triplets for an assumed 3 outliers: what issue 15 measured (31-80 cm)
    rbl, oracle, _ = mean_errors(
        5, scenes=150, exhaustive_up_to=0, max_outliers=3, sampling="uniform"
    )
    assert rbl > 3 * oracle


def test_batch_with_all_triplets_matches_the_oracle_bound():
    rng = np.random.default_rng(5)
    cases = list(shuffled_case(rng, 5, 60))
    b = cases[0][0]
    poses = locate_rbl_batch(b, np.array([c[2] for c in cases]))
    err = [math.hypot(p.x - c[1][0], p.y - c[1][1]) for p, c in zip(poses, cases, strict=True)]
    ref = [
        locate_least_squares(b[c[3]], c[2][c[3]]) for c in cases
    ]  # the oracle on the same scenes
    ref_err = [math.hypot(p.x - c[1][0], p.y - c[1][1]) for p, c in zip(ref, cases, strict=True)]
    assert np.mean(err) <= 1.5 * np.mean(ref_err)


def test_trial_budget():
    opts = RblOptions()
    assert len(choose_triplets(12, opts)) == 220  # C(12, 3): every triplet, as the thesis ran
    assert len(choose_triplets(15, opts)) == math.comb(15, 3)
    # beyond: eq. 7.6 for 40 % outliers
    assert len(choose_triplets(20, opts)) == math.ceil(trial_count(20, 12, opts.p_hit, opts.p_star))
    assert len(choose_triplets(20, RblOptions(trials=7))) == 7


def test_guided_sampling_spreads_each_triplet_round_the_camera():
    rng = np.random.default_rng(3)
    az = rng.uniform(-math.pi, math.pi, 40)
    t = choose_triplets(40, RblOptions(), az)
    assert len(t) == math.ceil(trial_count(40, 24))
    assert np.all((t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2]))
    # one beacon per 120 deg sector: the sorted azimuths of a triplet leave no gap > 240 deg
    a = np.sort(az[t], axis=1)
    gaps = np.column_stack([np.diff(a, axis=1), a[:, 0] + 2 * math.pi - a[:, 2]])
    assert np.all(gaps.max(axis=1) < math.radians(240.0))


@pytest.mark.parametrize("n", [20, 50])
def test_thirty_percent_outliers_with_sampling(n):
    rng = np.random.default_rng(n)
    for _ in range(10):
        b = np.column_stack([rng.uniform(-10, 10, (n, 2)), np.full(n, 7.0)])
        cam = rng.uniform(-5, 5, 2)
        az, _ = predict_bearings(b, cam[0], cam[1], 1.5, 0.3)
        az = az + rng.uniform(-1, 1, n) * math.radians(0.2)
        bad = rng.choice(n, int(0.3 * n), replace=False)
        az[bad] = az[np.roll(bad, 1)]
        pose = locate_rbl(b, az)
        assert pose.valid and math.hypot(pose.x - cam[0], pose.y - cam[1]) < 0.1


def test_camera_on_the_line_of_collinear_beacons():
    """Was a ZeroDivisionError (issue 15): the estimate landed on a beacon."""
    b = np.array([[x, 0.0, 7.0] for x in np.arange(0.0, 24.0, 4.0)])
    rng = np.random.default_rng(0)
    for cam in [(8.673989464678261, 4.443488929605161e-06), (4.0, 0.0), (-3.0, 0.0), (9.0, 1e-3)]:
        for noise in (0.0, math.radians(0.05)):
            az, el = predict_bearings(b, cam[0], cam[1], 0.0, 1.1)
            az = az + rng.normal(0.0, noise, len(az)) if noise else az
            pose = locate_rbl(b, az, el)
            assert pose.valid or pose.reason
            if pose.valid:
                assert math.hypot(pose.x - cam[0], pose.y - cam[1]) < 1.0


def test_three_beacons_valid_or_invalid_with_reason():
    rng = np.random.default_rng(8)
    for _ in range(200):
        b = np.column_stack([rng.uniform(-8, 8, (3, 2)), np.full(3, 7.0)])
        cam = rng.uniform(-8, 8, 2)
        az, el = predict_bearings(b, cam[0], cam[1], 1.5, rng.uniform(-3, 3))
        pose = locate_rbl(b, az + rng.uniform(-1, 1, 3) * math.radians(0.4), el)
        assert pose.valid or pose.reason
    # on the circle through the three: invalid, with the reason
    ang = np.array([0.2, 2.0, 4.0])
    b = np.column_stack([5 * np.cos(ang), 5 * np.sin(ang), np.full(3, 7.0)])
    az, _ = predict_bearings(b, 5 * math.cos(5.0), 5 * math.sin(5.0), 1.5, 0.0)
    pose = locate_rbl(b, az)
    assert not pose.valid and pose.reason


def test_level_covariance_matches_the_spread():
    rng = np.random.default_rng(21)
    b = rbl_beacons()
    cam, heading = np.array([1.3, -2.1]), 0.7
    xs, covs = [], []
    for _ in range(300):
        az = rbl_measurements(b, cam, heading, 0, CFG, rng)
        pose = locate_rbl(b, az)
        xs.append([pose.x, pose.y, pose.heading])
        covs.append(pose.covariance)
    assert pose.covariance_axes == ("x", "y", "heading")
    empirical = np.cov(np.array(xs).T)
    reported = np.mean(covs, axis=0)
    ratio = np.diag(reported) / np.diag(empirical)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
