"""``ringdot run`` on a rendered clip of the ``field`` scenario (the AGV pitching as it speeds up
to 2 m/s, lens and survey errors, rack-face mirrors): the full-attitude pose by default, the IMU
path end to end (``--imu`` from the simulated IMU), and every ``--method``.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from ringdot.cli.main import main
from ringdot.demo.run import make_renderer
from ringdot.demo.scenario import field_warehouse
from ringdot.formats.camera import write_camera
from ringdot.formats.imu import write_imu
from ringdot.formats.site import write_site
from ringdot.formats.truth import TruthWriter
from ringdot.sim.frame_writer import FrameSink
from ringdot.sim.imu import simulate_imu
from ringdot.sim.sources import encoder_sources

DURATION = 4.5


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """(folder, video) of the first 4.5 s of the field scenario, with its site/camera (as
    surveyed and calibrated), truth and simulated IMU files."""
    tmp = tmp_path_factory.mktemp("field")
    sc = field_warehouse(short=True, seed=4)
    sc = dataclasses.replace(sc, duration=DURATION)
    renderer = make_renderer(sc, encoder_sources(sc.render_site))
    write_site(sc.site, tmp / "site.yaml")
    write_camera(sc.camera, tmp / "camera.yaml")
    write_imu(simulate_imu(sc.trajectory, sc.imu, t_end=DURATION + 1), tmp / "imu.csv")
    sink = FrameSink(tmp / "v.mkv", sc.camera.width, sc.camera.height, renderer.fps)
    truth = TruthWriter(tmp / "truth.jsonl")
    for image, tr in renderer.frames_with_truth():
        sink.write(image)
        truth.write(tr.to_json())
    video = sink.close()
    truth.close()
    return tmp, video


def _run(capsys, clip, *extra: str, out: str = "poses.jsonl") -> dict:
    tmp, video = clip
    args = ["run", "--video", str(video), "--camera-model", str(tmp / "camera.yaml")]
    args += ["--site", str(tmp / "site.yaml"), "--truth", str(tmp / "truth.jsonl")]
    args += ["--out", str(tmp / out), "--min-beacons", "4", "--threshold", "30", "--json"]
    assert main([*args, *extra]) == 0
    return json.loads(capsys.readouterr().out)


def _records(clip, name: str) -> list[dict]:
    return [json.loads(x) for x in (clip[0] / name).read_text().splitlines()]


def test_default_is_the_full_attitude_pose_with_its_covariance(clip, capsys):
    s = _run(capsys, clip)
    assert s["method"] == "rbl+filter"
    assert s["mean_error_m"] <= 0.05 and s["wrong_ids"] == 0
    located = [r for r in _records(clip, "poses.jsonl") if r["x"] is not None]
    assert len(located) > 40
    for r in located:
        assert r["solution"] == "full-attitude"
        assert r["covariance"]["axes"] == ["x", "y", "heading", "tilt_x", "tilt_y"]
        cov = np.array(r["covariance"]["matrix"])
        assert np.all(np.linalg.eigvalsh(cov) > 0)
        assert len(r["tilt"]) == 2 and r["inliers"]
    # the level camera model pays for the pitch of the accelerating vehicle
    level = _run(capsys, clip, "--attitude", "level", out="level.jsonl")
    assert level["mean_error_m"] > 1.5 * s["mean_error_m"]


def test_imu_path_end_to_end(clip, capsys):
    """--imu gives every frame its gravity (bearings JSONL), levels the bearings of the level
    method and is a prior of the full-attitude pose."""
    tmp, _ = clip
    level = _run(capsys, clip, "--attitude", "level", out="level.jsonl")
    with_imu = _run(
        capsys,
        clip,
        "--attitude",
        "level",
        "--imu",
        str(tmp / "imu.csv"),
        "--bearings",
        str(tmp / "b.jsonl"),
        out="level-imu.jsonl",
    )
    assert with_imu["mean_error_m"] < 0.6 * level["mean_error_m"]
    bearings = _records(clip, "b.jsonl")
    assert all(len(b["gravity"]) == 3 for b in bearings)
    full = _run(capsys, clip, "--imu", str(tmp / "imu.csv"), out="imu.jsonl")
    assert full["mean_error_m"] <= 0.05 and full["wrong_ids"] == 0
    assert all(r["solution"] == "full-attitude" for r in _records(clip, "imu.jsonl") if r["x"])
    # a time offset and a bad file are checked
    _run(capsys, clip, "--imu", str(tmp / "imu.csv"), "--imu-offset", "0.01", out="o.jsonl")
    (tmp / "bad.csv").write_text("t,ax,ay,az\n0,0,0,nan\n")
    assert main(["run", "--video", "x", "--camera-model", str(tmp / "camera.yaml"), "--site",
                 str(tmp / "site.yaml"), "--out", str(tmp / "bad.jsonl"), "--imu",
                 str(tmp / "bad.csv")]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.csv:2: az: expected a finite number" in err[0]
    assert not (tmp / "bad.jsonl").exists()


@pytest.mark.parametrize("method", ["pnp-ransac", "hial", "lookup"])
def test_every_method(clip, capsys, method):
    s = _run(capsys, clip, "--method", method, out=f"{method}.jsonl")
    assert s["method"] == f"{method}+filter"
    assert s["poses"] > 40 and s["mean_error_m"] <= 0.10
    located = [r for r in _records(clip, f"{method}.jsonl") if r["x"] is not None]
    assert all(r["method"] == f"{method}+filter" for r in located)


def test_decode_imu_then_locate(clip, capsys):
    """decode --imu writes each frame's gravity into the detections; locate --detections levels
    the level method's bearings with it. (decode has no poses, so its filter cannot remove the
    vehicle's acceleration: the plain complementary filter, less exact than run's.)"""
    tmp, video = clip
    det = tmp / "det-imu.jsonl"
    args = ["decode", "--video", str(video), "--site", str(tmp / "site.yaml"), "--threshold", "30"]
    args += ["--camera-model", str(tmp / "camera.yaml"), "--out", str(det), "--json"]
    assert main([*args, "--imu", str(tmp / "imu.csv")]) == 0
    capsys.readouterr()
    frames = [json.loads(x) for x in det.read_text().splitlines()]
    assert all(len(f["gravity"]) == 3 for f in frames)
    truth = {r["frame"]: r for r in _records(clip, "truth.jsonl")}

    plain = tmp / "det-plain.jsonl"
    plain.write_text(
        "".join(json.dumps({k: v for k, v in f.items() if k != "gravity"}) + "\n" for f in frames)
    )

    def mean_error(path, *extra: str) -> float:
        out = tmp / "loc.jsonl"
        base = ["locate", "--detections", str(path), "--camera-model", str(tmp / "camera.yaml")]
        base += ["--site", str(tmp / "site.yaml"), "--out", str(out), "--attitude", "level"]
        assert main([*base, *extra]) == 0
        capsys.readouterr()
        recs = [json.loads(x) for x in out.read_text().splitlines()]
        errs = [
            np.hypot(r["x"] - truth[r["frame"]]["x"], r["y"] - truth[r["frame"]]["y"])
            for r in recs
            if r["x"] is not None and len(r["inliers"]) >= 4
        ]
        assert len(errs) > 40
        return float(np.mean(errs))

    with_gravity, without = mean_error(det), mean_error(plain)
    assert with_gravity < 0.9 * without
