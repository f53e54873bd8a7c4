"""Full-attitude refinement and the positioner stage (``ringdot.position.locate``).

Synthetic warehouse scenes: a 4 m beacon grid under a 6-8 m ceiling, the dissertation's angular
error model (eq. 7.1-7.3: uniform +-0.4 deg plus the coverage error of a 3 cm beacon) on every
ray, camera 1.5 m above the floor.
"""

import math

import numpy as np
import pytest
from ringdot.position import AngularErrorModel, AttitudeOptions, locate, refine_full_attitude
from ringdot.position.attitude import _Problem
from ringdot.position.rotation import (
    attitude_of,
    rotation_world_from_camera,
    tilt_from_up,
    up_in_camera,
)
from ringdot.sim.montecarlo import hall_scene, perturb_rays

MODEL = AngularErrorModel()


def xy_error(pose, scene):
    return math.hypot(pose.x - scene.camera[0], pose.y - scene.camera[1])


def tilt_error(pose, scene):
    return math.hypot(pose.tilt[0] - scene.tilt[0], pose.tilt[1] - scene.tilt[1])


def test_rotation_round_trip_and_gravity():
    for h, tx, ty in [(0.3, 0.02, -0.01), (-2.9, -0.3, 0.4), (3.1, 0.0, 0.0)]:
        r = rotation_world_from_camera(h, tx, ty)
        assert np.allclose(attitude_of(r), (h, tx, ty))
        gravity = r.T @ [0.0, 0.0, -9.81]  # what an accelerometer's gravity looks like
        assert np.allclose(tilt_from_up(up_in_camera(gravity)), (tx, ty))
        assert np.allclose(up_in_camera(-gravity), up_in_camera(gravity))  # either sign


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(4)
    s = hall_scene(rng, tilt=math.radians(3))
    up = up_in_camera(rotation_world_from_camera(s.heading, *s.tilt).T @ [0, 0, -1])
    prob = _Problem(s.beacons, s.rays, AttitudeOptions(), up, 1.4, 0.05)
    p = np.array([*(s.camera + [0.2, -0.1, 0.3]), s.heading + 0.05, 0.01, -0.02])
    num = np.empty((len(prob.residuals(p)), 6))
    for k in range(6):
        dp = np.zeros(6)
        dp[k] = 1e-6
        num[:, k] = (prob.residuals(p + dp) - prob.residuals(p - dp)) / 2e-6
    assert np.allclose(prob.jacobian(p), num, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("method", ["rbl", "pnp-ransac", "hial", "lookup"])
def test_exact_rays_give_exact_full_attitude(method):
    rng = np.random.default_rng(7)
    for _ in range(3):
        s = hall_scene(rng, tilt=math.radians(2.0), n_beacons=10)  # HIAL is O(N^4)
        pose = locate(s.beacons, s.rays, method=method, height_prior=1.5)
        assert pose.valid, pose.reason
        assert pose.solution == "full-attitude"
        assert xy_error(pose, s) < 1e-6 and abs(pose.z - s.camera[2]) < 1e-6
        assert tilt_error(pose, s) < 1e-8
        assert abs((pose.heading - s.heading + math.pi) % (2 * math.pi) - math.pi) < 1e-8
        assert pose.covariance.shape == (5, 5) and pose.covariance_axes[-1] == "tilt_y"
        assert np.all(np.linalg.eigvalsh(pose.covariance) >= 0)


def test_rays_beyond_90_degrees_off_axis():
    # camera tilted 100 deg about x: some beacons are behind the image plane (ray z < 0)
    rng = np.random.default_rng(2)
    s = hall_scene(rng, reach=25.0)
    rot = rotation_world_from_camera(s.heading, math.radians(80.0), 0.0)
    w = s.beacons - s.camera
    rays = (w / np.linalg.norm(w, axis=1)[:, None]) @ rot
    assert np.any(rays[:, 2] < 0)
    opts = AttitudeOptions(max_tilt=math.radians(89.0))
    level = locate(s.beacons, rays, refine="level", gravity=rot.T @ [0, 0, -1])
    pose = refine_full_attitude(s.beacons, rays, level, gravity=rot.T @ [0, 0, -1], options=opts)
    assert pose.solution == "full-attitude"
    assert xy_error(pose, s) < 1e-6 and abs(pose.tilt[0] - math.radians(80.0)) < 1e-8


def test_tilt_sweep_stays_within_1_5x_of_the_level_camera():
    """Issue 15: full attitude at 0-2 deg tilt vs a level camera solved as level, at 0 deg."""
    rng = np.random.default_rng(15)
    scenes = 50

    def mean_error(tilt_deg, refine):
        errs = []
        for _ in range(scenes):
            s = hall_scene(rng, tilt=math.radians(tilt_deg))
            rays = perturb_rays(s.rays, s.distance, MODEL, rng)
            pose = locate(s.beacons, rays, refine=refine)
            assert pose.valid, pose.reason
            if refine == "auto":
                assert pose.solution == "full-attitude", pose.solution
            errs.append(xy_error(pose, s))
        return float(np.mean(errs))

    level_at_0 = mean_error(0.0, "level")
    for tilt in (0.0, 0.5, 1.0, 1.5, 2.0):
        full = mean_error(tilt, "auto")
        assert full <= 1.5 * level_at_0, (tilt, full, level_at_0)
    # the level solution itself degrades with tilt (about 12 cm per degree here)
    assert mean_error(2.0, "level") > 3 * level_at_0


def test_demo_geometry_tilt_within_0_1_degrees():
    """The demo's 12 beacons on its AGV path, pitch/roll up to 1.5 deg, 0.05 deg ray noise (about
    a third of a pixel on the demo's fisheye): the tilt from the beacons is within 0.1 deg."""
    from ringdot.demo.scenario import agv_path, warehouse_site

    beacons = warehouse_site().positions()
    times = np.linspace(0.0, agv_path().duration, 80)
    xyz, heading, _ = agv_path().sample(times)
    model = AngularErrorModel(delta_alpha_d=math.radians(0.05), beacon_width=0.0)
    rng = np.random.default_rng(3)
    worst = 0.0
    for k, t in enumerate(times):
        tilt = (math.radians(1.5) * math.sin(0.7 * t), math.radians(1.0) * math.cos(0.4 * t))
        w = beacons - xyz[k]
        d = np.linalg.norm(w, axis=1)
        rays = (w / d[:, None]) @ rotation_world_from_camera(heading[k], *tilt)
        pose = locate(beacons, perturb_rays(rays, d, model, rng), error_model=model)
        assert pose.solution == "full-attitude"
        worst = max(worst, math.hypot(pose.tilt[0] - tilt[0], pose.tilt[1] - tilt[1]))
        assert math.hypot(pose.x - xyz[k, 0], pose.y - xyz[k, 1]) < 0.02
    assert math.degrees(worst) <= 0.1


def test_gravity_prior_allows_three_beacons_and_without_it_falls_back():
    rng = np.random.default_rng(9)
    s = hall_scene(rng, tilt=math.radians(1.0), n_beacons=3)
    gravity = rotation_world_from_camera(s.heading, *s.tilt).T @ [0.0, 0.0, -1.0]
    pose = locate(s.beacons, s.rays, gravity=gravity)
    assert pose.valid and pose.solution == "full-attitude"
    assert xy_error(pose, s) < 1e-6 and tilt_error(pose, s) < 1e-6
    pose = locate(s.beacons, s.rays)
    assert pose.valid and pose.solution.startswith("level-fallback: 3 inlier rays")
    assert pose.tilt is None and pose.covariance.shape == (3, 3)


def test_collinear_row_falls_back_to_level_with_reason():
    rng = np.random.default_rng(5)
    b = np.column_stack([np.arange(-12.0, 13.0, 4.0), np.full(7, 3.0), np.full(7, 7.0)])
    cam = np.array([1.0, -2.0, 1.5])
    w = b - cam
    d = np.linalg.norm(w, axis=1)
    rays = (w / d[:, None]) @ rotation_world_from_camera(0.4, 0.0, 0.0)
    rays = perturb_rays(rays, d, MODEL, rng)
    pose = locate(b, rays)
    assert pose.valid
    assert pose.solution.startswith("level-fallback: tilt not observable"), pose.solution
    assert math.hypot(pose.x - cam[0], pose.y - cam[1]) < 0.3
    # asked for explicitly, full attitude is kept unless the tilt is not determined at all
    forced = locate(b, rays, refine="full-attitude")
    assert forced.solution.startswith("level-fallback: tilt not observable"), forced.solution


@pytest.mark.parametrize("offset", [0.0, 1e-6, 1e-3])
def test_camera_on_the_line_of_collinear_beacons_never_raises(offset):
    b = np.column_stack([np.arange(0.0, 24.0, 4.0), np.zeros(6), np.full(6, 7.0)])
    rng = np.random.default_rng(1)
    for x in (-3.0, 2.0, 8.0, 8.0 + 1e-9, 30.0):
        cam = np.array([x, offset, 1.5])
        w = b - cam
        rays = (w / np.linalg.norm(w, axis=1)[:, None]) @ rotation_world_from_camera(0.3)
        for noisy in (False, True):
            r = perturb_rays(rays, np.linalg.norm(w, axis=1), MODEL, rng) if noisy else rays
            for refine in ("level", "auto", "full-attitude"):
                pose = locate(b, r, refine=refine)
                assert pose.valid or pose.reason, (x, offset, refine)


def test_three_beacons_valid_or_invalid_with_reason():
    rng = np.random.default_rng(11)
    for _ in range(20):
        s = hall_scene(rng, n_beacons=3, tilt=math.radians(rng.uniform(0, 2)))
        rays = perturb_rays(s.rays, s.distance, MODEL, rng)
        for method in ("rbl", "hial", "lookup", "pnp-ransac"):
            pose = locate(s.beacons, rays, method=method)
            assert pose.valid or pose.reason
            if pose.valid:
                assert pose.solution == "level" or pose.solution.startswith("level-fallback")


def test_height_prior_and_record_fields():
    rng = np.random.default_rng(13)
    s = hall_scene(rng, tilt=math.radians(1.0))
    rays = perturb_rays(s.rays, s.distance, MODEL, rng)
    free = locate(s.beacons, rays)
    held = locate(s.beacons, rays, height_prior=1.5, attitude=AttitudeOptions(height_std=1e-4))
    assert abs(held.z - 1.5) < 1e-3 and abs(held.z - 1.5) <= abs(free.z - 1.5)
    ids = [100 + i for i in range(len(s.beacons))]
    rec = held.to_record(ids, frame=3, t=0.1)
    assert rec["solution"] == "full-attitude" and len(rec["tilt"]) == 2
    assert rec["covariance"]["axes"] == ["x", "y", "heading", "tilt_x", "tilt_y"]
    assert np.allclose(rec["covariance"]["matrix"], held.covariance)
    assert sorted(rec["inliers"] + rec["outliers"]) == ids
    level = locate(s.beacons, rays, refine="level").to_record(ids)
    assert level["solution"] == "level" and level["tilt"] is None
    assert level["covariance"]["axes"] == ["x", "y", "heading"]


def test_outliers_are_kept_out_of_the_full_attitude_fit():
    from ringdot.sim.montecarlo import shuffle_outliers

    rng = np.random.default_rng(17)
    errs = []
    for _ in range(20):
        s = hall_scene(rng, tilt=math.radians(1.5), n_beacons=20)
        rays, bad = shuffle_outliers(perturb_rays(s.rays, s.distance, MODEL, rng), 6, rng)
        pose = locate(s.beacons, rays)
        assert pose.valid and pose.solution == "full-attitude"
        assert set(bad.tolist()) <= set(pose.outliers.tolist())
        errs.append(xy_error(pose, s))
    assert np.mean(errs) < 0.06


def test_azimuths_only_is_level_fallback_and_bad_arguments_raise():
    rng = np.random.default_rng(19)
    s = hall_scene(rng)
    az = np.arctan2(s.rays[:, 1], s.rays[:, 0])
    pose = locate(s.beacons, azimuths=az)
    assert pose.valid and pose.solution == "level-fallback: no rays given (azimuths only)"
    with pytest.raises(ValueError):
        locate(s.beacons, s.rays, method="nope")
    with pytest.raises(ValueError):
        locate(s.beacons, s.rays, refine="tilted")
    with pytest.raises(ValueError):
        locate(s.beacons)


def test_poses_file_round_trip_with_the_new_fields(tmp_path):
    import json

    from ringdot.errors import FormatError
    from ringdot.formats.poses import read_poses, write_poses

    rng = np.random.default_rng(23)
    s = hall_scene(rng, tilt=math.radians(1.0))
    ids = list(range(len(s.beacons)))
    records = [
        locate(s.beacons, s.rays).to_record(ids, frame=0, t=0.0),
        locate(s.beacons, s.rays, refine="level").to_record(ids, frame=1, t=0.1),
        locate(s.beacons[:2], s.rays[:2]).to_record(ids[:2], frame=2, t=0.2),
    ]
    path = tmp_path / "poses.jsonl"
    write_poses(path, records)
    back = read_poses(path)
    assert [r["solution"] for r in back] == ["full-attitude", "level", ""]
    assert back[0]["covariance"]["matrix"] == records[0]["covariance"]["matrix"]
    assert back[2]["covariance"] is None and back[2]["reason"]
    for field, bad in (("tilt", [1.0]), ("covariance", {"axes": ["x"], "matrix": [[1, 2]]})):
        rec = dict(records[0], **{field: bad})
        path.write_text(json.dumps(rec) + "\n")
        with pytest.raises(FormatError, match=field):
            read_poses(path)


def test_full_attitude_covariance_matches_the_spread():
    rng = np.random.default_rng(29)
    s = hall_scene(rng, tilt=math.radians(1.0), n_beacons=16)
    est, covs = [], []
    for _ in range(150):
        pose = locate(s.beacons, perturb_rays(s.rays, s.distance, MODEL, rng))
        assert pose.solution == "full-attitude"
        est.append([pose.x, pose.y, pose.heading, *pose.tilt])
        covs.append(pose.covariance)
    ratio = np.diag(np.mean(covs, axis=0)) / np.diag(np.cov(np.array(est).T))
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio


def test_site_input_and_filtered_covariance():
    from ringdot.position import filter_poses
    from ringdot.site import Beacon, Site

    rng = np.random.default_rng(31)
    s = hall_scene(rng, tilt=math.radians(0.5))
    ids = [10 + i for i in range(len(s.beacons))]
    site = Site(beacons=[Beacon(id=i, position=p) for i, p in zip(ids, s.beacons, strict=True)])
    order = rng.permutation(len(ids))  # observations in any order, named by id
    pose = locate(site, s.rays[order], ids=[ids[k] for k in order])
    assert pose.solution == "full-attitude" and xy_error(pose, s) < 1e-6
    with pytest.raises(ValueError):
        locate(site, s.rays)  # a site needs the ids
    filtered = filter_poses([0.0, 0.1], [pose, pose])
    assert filtered[1].covariance.shape == (3, 3)
    assert filtered[1].covariance[0, 0] < 0.03**2 + 1e-12  # the filter's own state


def test_degenerate_inputs_never_raise():
    """Coincident beacons, camera at a beacon, NaN or zero rays, 0-8 beacons on a coarse grid."""
    rng = np.random.default_rng(37)
    for _ in range(150):
        n = int(rng.integers(0, 9))
        kind = int(rng.integers(0, 5))
        b = np.column_stack([rng.integers(-3, 4, (n, 2)).astype(float), np.full(n, 7.0)])
        if kind == 1 and n:
            b[:] = b[0]
        cam = np.array([*rng.integers(-3, 4, 2).astype(float), 1.5])
        if kind == 2 and n:
            cam[:2] = b[0, :2]
        w = b - cam
        d = np.linalg.norm(w, axis=1, keepdims=True)
        rays = np.divide(w, d, out=np.zeros_like(w), where=d > 0)
        if kind == 3 and n:
            rays[rng.integers(n)] = np.nan
        if kind == 4 and n:
            rays[rng.integers(n)] = 0.0
        for method in ("rbl", "pnp-ransac", "lookup"):
            for refine in ("auto", "full-attitude"):
                pose = locate(b, rays, method=method, refine=refine)
                assert pose.valid or pose.reason
                if pose.valid:
                    assert all(math.isfinite(v) for v in (pose.x, pose.y, pose.heading))
