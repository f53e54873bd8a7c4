"""``ringdot calibrate camera`` on a rendered drive (renderer + encoder-driven beacons): the demo
warehouse seen through a camera whose principal point is 2.6 / -1.7 px off, focal length 0.6 %
longer and tilted 0.7 / -0.45 degrees on its mount, while the camera file says ideal. From the
detections of the drive, calibration recovers the principal point within 0.3 px and the mount
within 0.05 degrees, and ``ringdot run`` with the refined file is as accurate as with the true
camera. From the video, ``ringdot survey refine`` finds a beacon that the site file puts 30 cm
off and moves it back."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from ringdot.camera import load
from ringdot.cli.main import main
from ringdot.demo.run import make_renderer
from ringdot.demo.scenario import warehouse
from ringdot.formats.camera import write_camera
from ringdot.formats.site import read_site, write_site
from ringdot.sim.frame_writer import render_to
from ringdot.sim.sources import encoder_sources

DURATION = 4.0


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("calib")
    sc = warehouse(short=True, seed=5)
    nominal = sc.camera
    true = dataclasses.replace(
        nominal,
        cx=nominal.cx + 2.6,
        cy=nominal.cy - 1.7,
        fx=nominal.fx * 1.006,
        fy=nominal.fy * 1.006,
        mount_tilt=(math.radians(0.7), math.radians(-0.45)),
    )
    sc = dataclasses.replace(
        sc,
        duration=DURATION,
        true_camera=true,
        settings=dataclasses.replace(sc.settings, jitter_s=0.0),
    )
    renderer = make_renderer(sc, encoder_sources(sc.site))
    write_site(sc.site, tmp / "site.yaml")
    write_camera(nominal, tmp / "nominal.yaml")
    write_camera(true, tmp / "true.yaml")
    video = render_to(renderer, tmp / "v.mkv", tmp / "truth.jsonl", progress_bar=False)
    return tmp, video, true


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _run(capsys, tmp, video, camera: str, *extra: str) -> dict:
    return _json(capsys, ["run", "--video", str(video), "--camera-model", camera, "--site",
                          str(tmp / "site.yaml"), "--out", str(tmp / "p.jsonl"), "--truth",
                          str(tmp / "truth.jsonl"), "--no-filter", "--json", *extra])  # fmt: skip


@pytest.fixture(scope="module")
def with_true(rendered):
    """``ringdot run`` with the true camera file; its detections go to det.jsonl."""
    tmp, video, _ = rendered
    assert main(["run", "--video", str(video), "--camera-model", str(tmp / "true.yaml"), "--site",
                 str(tmp / "site.yaml"), "--out", str(tmp / "p_true.jsonl"), "--truth",
                 str(tmp / "truth.jsonl"), "--no-filter", "--detections",
                 str(tmp / "det.jsonl")]) == 0  # fmt: skip
    return [json.loads(x) for x in (tmp / "p_true.jsonl").read_text().splitlines()]


def test_calibration_from_a_rendered_drive(rendered, with_true, capsys):
    tmp, video, true = rendered
    site, out = str(tmp / "site.yaml"), str(tmp / "refined.yaml")
    capsys.readouterr()
    reference = _run(capsys, tmp, video, str(tmp / "true.yaml"))
    report = _json(capsys, ["calibrate", "camera", "--detections", str(tmp / "det.jsonl"),
                            "--site", site, "--camera-model", str(tmp / "nominal.yaml"),
                            "--out", out, "--truth", str(tmp / "truth.jsonl"), "--json"])  # fmt: skip
    refined = load(out)
    assert abs(refined.cx - true.cx) <= 0.3 and abs(refined.cy - true.cy) <= 0.3
    for got, want in zip(refined.mount_tilt, true.mount_tilt, strict=True):
        assert abs(math.degrees(got - want)) <= 0.05
    assert refined.fx / true.fx == pytest.approx(1.0, abs=1e-3)
    rms = report["reprojection_rms_px"]
    assert rms["after"] < 0.5 * rms["before"]
    err = report["pose_error"]
    assert err["after"]["mean_m"] < 0.25 * err["before"]["mean_m"]
    with_refined = _run(capsys, tmp, video, out)
    assert with_refined["poses"] == reference["poses"] > 0
    assert with_refined["mean_error_m"] <= reference["mean_error_m"] + 0.002
    assert with_refined["max_error_m"] <= reference["max_error_m"] + 0.005


def test_survey_refine_from_a_rendered_drive(rendered, capsys):
    tmp, video, _ = rendered
    site = read_site(tmp / "site.yaml")
    moved = 199
    wrong = [
        dataclasses.replace(b, position=b.position + np.array([0.25, -0.166, 0.0]))
        if b.id == moved
        else b
        for b in site.beacons
    ]
    write_site(dataclasses.replace(site, beacons=wrong), tmp / "bad_site.yaml")
    capsys.readouterr()
    report = _json(capsys, ["survey", "refine", "--video", str(video), "--site",
                            str(tmp / "bad_site.yaml"), "--camera-model", str(tmp / "true.yaml"),
                            "--out", str(tmp / "site_refined.yaml"), "--json"])  # fmt: skip
    assert [b["id"] for b in report["refined"]] == [moved]
    est = read_site(tmp / "site_refined.yaml").by_id[moved].position
    err = float(np.linalg.norm(est - site.by_id[moved].position))
    std = float(np.linalg.norm(report["refined"][0]["std_m"]))
    assert err <= 0.03 and err <= 4 * std + 0.005
