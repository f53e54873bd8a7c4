"""``ringdot calibrate camera`` on simulated drives with known truth: the principal point, focal
scale, aspect and mount tilt of a camera whose file is off, recovered by bundle adjustment; and
poses through the refined file as accurate as through the true one."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import yaml
from ringdot.calibration import CalibrationOptions, calibrate_camera, from_detections
from ringdot.calibration.pose_check import (
    compare_poses,
    drive_poses,
    pose_error_stats,
    truth_by_frame,
)
from ringdot.camera import equidistant, load
from ringdot.cli.main import main
from ringdot.formats.camera import write_camera
from ringdot.formats.detections import write_detections
from ringdot.formats.jsonl import write_jsonl
from ringdot.formats.site import site_from_dict, write_site
from ringdot.sim.drive import project_drive, rocking_tilt
from ringdot.sim.trajectory import PathBuilder

NOMINAL = equidistant(640, 512, 185.0)
TRUE = dataclasses.replace(
    NOMINAL,
    cx=NOMINAL.cx + 2.6,
    cy=NOMINAL.cy - 1.7,
    fx=NOMINAL.fx * 1.008,
    fy=NOMINAL.fy * 1.008 * 0.997,
    mount_tilt=(math.radians(0.7), math.radians(-0.45)),
)
ROCKING = math.radians(0.15)


def _site(rng):
    grid = [(x, y) for x in np.arange(0.0, 16.1, 4.0) for y in np.arange(0.0, 12.1, 4.0)]
    beacons = [
        {"id": k + 1, "position": [x, y, 4.5 + float(rng.uniform(-0.05, 0.05))]}
        for k, (x, y) in enumerate(grid)
    ]
    return site_from_dict({"beacons": beacons})


def _drive(site, camera, rng, fps=8.0):
    b = PathBuilder(2.0, 2.0, z=0.9, dt=0.05)
    for _ in range(2):
        b.straight(10.0, speed=1.2).turn(math.pi / 2, radius=1.0)
        b.straight(6.0, speed=1.2).turn(math.pi / 2, radius=1.0)
    traj = b.build()
    traj = dataclasses.replace(traj, tilt=rocking_tilt(traj.t, ROCKING, rng))
    return project_drive(site, camera, traj, fps, 0.25, rng, duration=min(traj.duration, 10.0))


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    d = tmp_path_factory.mktemp("calib")
    rng = np.random.default_rng(7)
    site = _site(rng)
    sim = _drive(site, TRUE, rng)
    write_site(site, d / "site.yaml")
    write_camera(NOMINAL, d / "nominal.yaml")
    write_camera(TRUE, d / "true.yaml")
    write_detections(d / "det.jsonl", sim.detections)
    write_jsonl(d / "truth.jsonl", sim.truth)
    return d, site, sim


def test_bundle_adjustment_recovers_principal_point_scale_and_mount(drive):
    d, site, sim = drive
    obs = from_detections(d / "det.jsonl", site)
    cal = calibrate_camera(obs, site, NOMINAL)
    cam = cal.camera
    assert len(cal.frames) >= 70
    assert abs(cam.cx - TRUE.cx) <= 0.3 and abs(cam.cy - TRUE.cy) <= 0.3
    for got, want in zip(cam.mount_tilt, TRUE.mount_tilt, strict=True):
        assert abs(math.degrees(got - want)) <= 0.05
    assert cam.fx / TRUE.fx == pytest.approx(1.0, abs=1e-3)
    assert cam.fy / TRUE.fy == pytest.approx(1.0, abs=1e-3)
    assert cal.height == pytest.approx(0.9, abs=0.01)
    # the residuals are down to the simulated centroid noise (0.25 px per axis)
    assert cal.rms_after == pytest.approx(0.25 * math.sqrt(2), rel=0.15)
    assert cal.rms_before > 1.5 * cal.rms_after
    # the reported uncertainties cover the actual errors (3 sigma)
    assert abs(cam.cx - TRUE.cx) <= 3 * cal.std["du"] + 0.02
    assert abs(cal.camera.mount_tilt[0] - TRUE.mount_tilt[0]) <= 3 * cal.std["mount_tilt_x"] + 1e-4


def test_poses_through_the_refined_file_are_as_accurate_as_through_the_true_model(drive):
    d, site, sim = drive
    obs = from_detections(d / "det.jsonl", site)
    cal = calibrate_camera(obs, site, NOMINAL)
    truth = truth_by_frame(sim.truth)
    stats = {
        name: pose_error_stats(drive_poses(obs, site, cam), truth)
        for name, cam in (("true", TRUE), ("refined", cal.camera), ("nominal", NOMINAL))
    }
    assert stats["refined"]["frames"] == stats["true"]["frames"] == len(obs.frames)
    assert stats["refined"]["mean_m"] <= 1.1 * stats["true"]["mean_m"] + 0.001
    assert stats["nominal"]["mean_m"] >= 3 * stats["refined"]["mean_m"]
    report = compare_poses(obs, site, sim.truth, NOMINAL, cal.camera)
    assert report["after"]["mean_m"] == pytest.approx(stats["refined"]["mean_m"])


def test_fixed_parameters_stay_as_in_the_input(drive):
    d, site, _ = drive
    obs = from_detections(d / "det.jsonl", site)
    fit = ("du", "dv", "mount_tilt_x", "mount_tilt_y", "height")
    cal = calibrate_camera(obs, site, NOMINAL, CalibrationOptions(fit=fit))
    assert cal.camera.fx == NOMINAL.fx and cal.camera.fy == NOMINAL.fy
    assert "ln_scale" not in cal.std


def test_cli_writes_a_camera_file_that_run_and_locate_apply(drive, capsys, tmp_path):
    d, site, sim = drive
    out = tmp_path / "refined.yaml"
    argv = [
        "calibrate", "camera", "--detections", str(d / "det.jsonl"), "--site", str(d / "site.yaml"),
        "--camera-model", str(d / "nominal.yaml"), "--out", str(out), "--plot",
        str(tmp_path / "cal.png"), "--truth", str(d / "truth.jsonl"), "--json",
    ]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    doc = yaml.safe_load(out.read_text())
    assert doc["model"] == "kannala_brandt" and len(doc["mount_tilt"]) == 2
    refined = load(out)
    assert abs(refined.cx - TRUE.cx) <= 0.3
    assert report["pose_error"]["after"]["mean_m"] < report["pose_error"]["before"]["mean_m"]
    assert report["reprojection_rms_px"]["after"] < report["reprojection_rms_px"]["before"]
    assert (tmp_path / "cal.png").read_bytes()[:4] == b"\x89PNG"
    # ringdot locate applies the mount of the file: poses as good as with the true model
    errs = {}
    for name, cam in (("refined", out), ("true", d / "true.yaml")):
        poses = tmp_path / f"{name}.jsonl"
        assert main(["locate", "--detections", str(d / "det.jsonl"), "--camera-model", str(cam),
                     "--site", str(d / "site.yaml"), "--out", str(poses)]) == 0  # fmt: skip
        truth = truth_by_frame(sim.truth)
        recs = [json.loads(x) for x in poses.read_text().splitlines()]
        errs[name] = np.mean(
            [math.hypot(r["x"] - truth[r["frame"]][0], r["y"] - truth[r["frame"]][1]) for r in recs]
        )
    capsys.readouterr()
    assert errs["refined"] <= 1.1 * errs["true"] + 0.001


def test_mount_tilt_in_camera_yaml(tmp_path):
    write_camera(TRUE, tmp_path / "c.yaml")
    cam = load(tmp_path / "c.yaml")
    assert cam.mount_tilt == pytest.approx(TRUE.mount_tilt)
    ray = np.array([[0.1, -0.2, 0.97]])
    vehicle = cam.on_vehicle()
    np.testing.assert_allclose(
        vehicle.ray_to_pixel(ray @ cam.mount_rotation.T), cam.ray_to_pixel(ray)
    )
    np.testing.assert_allclose(
        vehicle.pixel_to_ray(vehicle.ray_to_pixel(ray)), ray / np.linalg.norm(ray)
    )
    assert NOMINAL.on_vehicle() is NOMINAL and "mount_tilt" not in NOMINAL.to_dict()


@pytest.mark.parametrize(
    "change, needle",
    [
        (["--fix", "focus"], "--fix: expected some of"),
        (["--pixel-std", "0"], "must be positive"),
        (["--detections", "EMPTY"], "no frame with 3 or more identified beacons"),
        (["--camera-model", "BADCAM"], "mount_tilt: expected a list of 2 finite numbers"),
        (["--site", "MISSING"], "No such file"),
    ],
)
def test_bad_input_exits_2_with_one_line(drive, capsys, tmp_path, change, needle):
    d, *_ = drive
    (tmp_path / "empty.jsonl").write_text('{"frame": 0, "t": 0, "tracks": []}\n')
    cam = yaml.safe_load((d / "nominal.yaml").read_text())
    cam["mount_tilt"] = [0.1]
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(cam))
    names = {"EMPTY": tmp_path / "empty.jsonl", "BADCAM": tmp_path / "bad.yaml",
             "MISSING": tmp_path / "nope.yaml"}  # fmt: skip
    args = {
        "--detections": str(d / "det.jsonl"),
        "--site": str(d / "site.yaml"),  # fmt: skip
        "--camera-model": str(d / "nominal.yaml"),
        "--out": str(tmp_path / "r.yaml"),
    }
    args[change[0]] = str(names.get(change[1], change[1]))
    rc = main(["calibrate", "camera", *[v for kv in args.items() for v in kv]])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "r.yaml").exists()


def test_ocamcalib_model_is_refined_too(tmp_path):
    from pathlib import Path

    from ringdot.calibration.intrinsics import adjusted, principal_point
    from ringdot.camera import read_calib_results

    real = read_calib_results(Path(__file__).parent / "data" / "ocam_calib_results_360sl.txt")
    # the adjustment's focal scale is an exact scaling of the image about the centre
    rays = np.array([[0.3, -0.2, 0.9], [0.5, 0.4, 0.3]])
    centre = np.array(principal_point(real))
    scaled = adjusted(real, np.array([0.0, 0.0, math.log(1.01), 0.0]))
    np.testing.assert_allclose(
        scaled.ray_to_pixel(rays) - centre, 1.01 * (real.ray_to_pixel(rays) - centre), rtol=1e-9
    )
    true = dataclasses.replace(
        adjusted(real, np.array([1.4, -0.9, math.log(1.004), 0.0])),
        mount_tilt=(math.radians(0.5), math.radians(0.3)),
    )
    rng = np.random.default_rng(2)
    site = _site(rng)
    sim = _drive(site, true, rng)
    write_detections(tmp_path / "det.jsonl", sim.detections)
    cal = calibrate_camera(from_detections(tmp_path / "det.jsonl", site), site, real)
    err = np.subtract(principal_point(cal.camera), principal_point(true))
    assert np.all(np.abs(err) <= 0.3)
    assert np.all(np.abs(np.degrees(np.subtract(cal.camera.mount_tilt, true.mount_tilt))) <= 0.05)
    assert cal.camera.to_dict()["model"] == "ocam"


def test_localizer_takes_rays_and_gravity_into_the_vehicle_frame():
    from ringdot.localization import Localizer, LocalizerConfig
    from ringdot.position.rotation import rotation_world_from_camera
    from ringdot.vision.detections import FrameDetections, TrackRecord

    rng = np.random.default_rng(4)
    site = _site(rng)
    # a level vehicle; the camera on it is tilted by its mount: with the gravity reading in
    # camera axes, the pose is the vehicle's (level, heading 0.4)
    vehicle = rotation_world_from_camera(0.4)
    centre = np.array([6.0, 5.0, 0.9])
    rot = vehicle @ TRUE.mount_rotation  # world_from_camera
    uv = TRUE.ray_to_pixel((site.positions() - centre) @ rot)
    tracks = [TrackRecord(i, float(u), float(v), 10, 100.0, int(b), True)
              for i, (b, (u, v)) in enumerate(zip(site.ids, uv, strict=True))]  # fmt: skip
    gravity = rot.T @ np.array([0.0, 0.0, -1.0])
    loc = Localizer(site, TRUE, LocalizerConfig(filter=None, backproject_gate_px=None))
    res = loc.locate_detections(FrameDetections(0, 0.0, tracks), gravity)
    pose = res.pose
    assert pose.valid and math.hypot(pose.x - 6.0, pose.y - 5.0) < 1e-3
    assert pose.heading == pytest.approx(0.4, abs=1e-4)
    assert np.allclose(pose.tilt or (0.0, 0.0), (0.0, 0.0), atol=1e-4)
    np.testing.assert_allclose(res.gravity, [0.0, 0.0, -1.0], atol=1e-9)
