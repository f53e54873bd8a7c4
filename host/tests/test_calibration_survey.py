"""``ringdot survey refine`` on a simulated 60 s drive with known truth: a beacon 30 cm off in the
site file and a beacon missing from it are estimated within 1 cm while the others stay fixed;
and the beacon-centre compensation."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from ringdot.calibration import SurveyOptions, from_detections, refine_survey
from ringdot.calibration.beacon_centre import centre_offsets
from ringdot.calibration.rotations import rotations
from ringdot.camera import equidistant
from ringdot.cli.main import main
from ringdot.errors import RingdotError
from ringdot.formats.camera import write_camera
from ringdot.formats.detections import write_detections
from ringdot.formats.jsonl import write_jsonl
from ringdot.formats.site import read_site, site_from_dict, write_site
from ringdot.sim.drive import project_drive, rocking_tilt
from ringdot.sim.trajectory import PathBuilder
from ringdot.site import Geometry

CAMERA = equidistant(640, 512, 185.0)
GRID = [(x, y) for x in np.arange(0.0, 16.1, 4.0) for y in np.arange(0.0, 12.1, 4.0)]
TRUE = [{"id": k + 1, "position": [float(x), float(y), 4.5]} for k, (x, y) in enumerate(GRID)]
NEW = {"id": 99, "position": [7.0, 5.0, 4.2]}
MOVED = 7  # in the site file 30 cm from where it is
OFFSET = (0.25, -0.166, 0.0)


def _site_file():
    beacons = [dict(b) for b in TRUE]
    k = MOVED - 1
    beacons[k] = {"id": MOVED, "position": list(np.add(TRUE[k]["position"], OFFSET))}
    return site_from_dict({"beacons": beacons})


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    d = tmp_path_factory.mktemp("survey")
    rng = np.random.default_rng(3)
    b = PathBuilder(2.0, 2.0, z=0.9, dt=0.05)
    for _ in range(3):
        b.straight(10.0, speed=1.0).turn(math.pi / 2, radius=1.0)
        b.straight(6.0, speed=1.0).turn(math.pi / 2, radius=1.0)
    traj = b.build()
    traj = dataclasses.replace(traj, tilt=rocking_tilt(traj.t, math.radians(0.3), rng))
    truth_site = site_from_dict({"beacons": [*TRUE, NEW]})
    sim = project_drive(truth_site, CAMERA, traj, 3.0, 0.25, rng, duration=60.0)
    write_detections(d / "det.jsonl", sim.detections)
    write_jsonl(d / "truth.jsonl", sim.truth)
    write_site(_site_file(), d / "site.yaml")
    write_camera(CAMERA, d / "camera.yaml")
    return d, truth_site


@pytest.fixture(scope="module")
def refined(drive):
    d, _ = drive
    return refine_survey(from_detections(d / "det.jsonl"), _site_file(), CAMERA)


def test_moved_and_new_beacons_are_recovered_within_1_cm(drive, refined):
    d, truth = drive
    site = _site_file()
    res = refined
    got = {b.id: b for b in res.beacons}
    assert set(got) == {MOVED, 99}
    assert got[MOVED].reason.startswith("suspect") and got[99].reason == "new"
    assert got[MOVED].shift == pytest.approx(0.30, abs=0.01)
    for i, b in got.items():
        err = np.linalg.norm(b.position - truth.by_id[i].position)
        assert err <= 0.01
        assert np.all(b.std < 0.005)
        assert err <= 5 * np.linalg.norm(b.std) + 0.001  # the uncertainty is realistic
    assert MOVED not in res.fixed and len(res.fixed) == len(TRUE) - 1
    # the refined site: the moved beacon corrected, the new one appended, the rest unchanged
    np.testing.assert_allclose(res.site.by_id[MOVED].position, got[MOVED].position)
    assert res.site.ids == [*site.ids, 99]
    np.testing.assert_array_equal(res.site.by_id[1].position, site.by_id[1].position)


def test_without_auto_only_new_and_listed_beacons_move(drive):
    d, truth = drive
    site = _site_file()
    obs = from_detections(d / "det.jsonl")
    res = refine_survey(obs, site, CAMERA, SurveyOptions(auto=False))
    assert [b.id for b in res.beacons] == [99]
    listed = refine_survey(obs, site, CAMERA, SurveyOptions(auto=False, refine=(MOVED, 3)))
    got = {b.id: b for b in listed.beacons}
    assert set(got) == {3, 99, MOVED}
    assert np.linalg.norm(got[3].position - truth.by_id[3].position) <= 0.01
    assert got[3].reason == "listed"


def test_three_beacons_must_stay_fixed(drive):
    d, _ = drive
    site = site_from_dict({"beacons": TRUE[:4]})
    obs = from_detections(d / "det.jsonl")
    with pytest.raises(RingdotError, match="at least 3 beacons fixed"):
        refine_survey(obs, site, CAMERA, SurveyOptions(refine=(1, 2)))


def test_cli_writes_the_refined_site_and_locate_improves(drive, capsys, tmp_path):
    d, truth = drive
    out = tmp_path / "refined.yaml"
    argv = ["survey", "refine", "--detections", str(d / "det.jsonl"), "--site",
            str(d / "site.yaml"), "--camera-model", str(d / "camera.yaml"), "--out", str(out),
            "--plot", str(tmp_path / "survey.png"), "--json"]  # fmt: skip
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert {b["id"] for b in report["refined"]} == {MOVED, 99}
    refined = read_site(out)
    assert np.linalg.norm(refined.by_id[MOVED].position - truth.by_id[MOVED].position) <= 0.01
    assert (tmp_path / "survey.png").read_bytes()[:4] == b"\x89PNG"
    truth_xy = {r["frame"]: (r["x"], r["y"]) for r in
                map(json.loads, (d / "truth.jsonl").read_text().splitlines())}  # fmt: skip
    rejected, mean_error = {}, {}
    for name, site in (("before", d / "site.yaml"), ("after", out)):
        poses = tmp_path / f"{name}.jsonl"
        argv_locate = ["locate", "--detections", str(d / "det.jsonl"), "--camera-model",
                       str(d / "camera.yaml"), "--site", str(site), "--out",
                       str(poses)]  # fmt: skip
        assert main(argv_locate) == 0
        recs = [json.loads(x) for x in poses.read_text().splitlines()]
        rejected[name] = np.mean([MOVED in r["outliers"] for r in recs if r["x"] is not None])
        mean_error[name] = np.mean(
            [
                math.hypot(r["x"] - truth_xy[r["frame"]][0], r["y"] - truth_xy[r["frame"]][1])
                for r in recs
                if r["x"] is not None
            ]
        )
    capsys.readouterr()
    # before, RBL keeps rejecting the misplaced beacon; after, it is an inlier like the others
    assert rejected["before"] > 0.5 and rejected["after"] < 0.05
    assert mean_error["after"] <= mean_error["before"]
    main(argv[:-1])  # the text report
    text = capsys.readouterr().out
    assert f"  {MOVED}: (" in text and "moved 30" in text and "new" in text


def _noisy_survey(error_m: float, seed: int):
    """The true grid with every beacon off by a uniform +-error_m per axis (tape and laser)."""
    rng = np.random.default_rng(seed)
    beacons = [
        {"id": b["id"], "position": list(np.add(b["position"], rng.uniform(-1, 1, 3) * error_m))}
        for b in TRUE
    ]
    return site_from_dict({"beacons": beacons})


def _errors(site, truth) -> np.ndarray:
    return np.array([np.subtract(site.by_id[b["id"]].position, truth.by_id[b["id"]].position)
                     for b in TRUE])  # fmt: skip


def test_network_adjustment_shrinks_every_beacons_survey_error(drive):
    """survey_std: all 20 beacons are off by up to 2 cm and none is held fixed; each keeps its
    survey as a prior. What the drive can see (the beacons relative to each other) is corrected;
    the datum (the mean error) stays the survey's, within survey_std / sqrt(20)."""
    d, truth = drive
    site = _noisy_survey(0.02, seed=5)
    std = 0.02 / math.sqrt(3)
    obs = from_detections(d / "det.jsonl")
    obs = obs.select(np.isin(obs.ids, site.ids))  # the surveyed beacons only
    res = refine_survey(obs, site, CAMERA, SurveyOptions(survey_std=std))
    assert res.fixed == [] and {b.id for b in res.beacons} == set(site.ids)
    assert all(b.reason.startswith("network") for b in res.beacons)
    before, after = _errors(site, truth), _errors(res.site, truth)
    rel_before = np.sqrt(np.mean((before - before.mean(0)) ** 2))
    rel_after = np.sqrt(np.mean((after - after.mean(0)) ** 2))
    assert rel_after < 0.5 * rel_before, (rel_before, rel_after)
    assert np.all(np.abs(after.mean(0) - before.mean(0)) < 3 * std / math.sqrt(len(TRUE)))
    assert np.sqrt(np.mean(after**2)) < np.sqrt(np.mean(before**2))
    # the reported stds do not claim more than the drive and the prior give
    for b in res.beacons:
        assert np.all(b.std > 0) and np.all(b.std < std)


def test_network_adjustment_cli_and_bad_std(drive, capsys, tmp_path):
    d, truth = drive
    site = tmp_path / "noisy.yaml"
    write_site(_noisy_survey(0.02, seed=6), site)
    out = tmp_path / "net.yaml"
    argv = ["survey", "refine", "--detections", str(d / "det.jsonl"), "--site", str(site),
            "--camera-model", str(d / "camera.yaml"), "--out", str(out)]  # fmt: skip
    assert main([*argv, "--survey-std", "0.0115", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["fixed"] == [] and {b["id"] for b in report["refined"]} >= {1, 2, 3}
    assert 99 in {b["id"] for b in report["refined"]}  # the new beacon, without a prior
    new = read_site(out).by_id[99].position
    assert np.linalg.norm(new - truth.by_id[99].position) <= 0.02
    for bad in ("0", "-0.01", "nan"):
        (tmp_path / "s.yaml").unlink(missing_ok=True)
        try:
            rc = main([*argv[:-1], str(tmp_path / "s.yaml"), "--survey-std", bad])
        except SystemExit as e:  # argparse's own check (not a finite number)
            rc = e.code
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and "--survey-std" in err, err
        assert not (tmp_path / "s.yaml").exists()


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--beacons", "7,x"], "--beacons: expected comma-separated"),
        (["--beacons", "555"], "beacon 555 is neither in the site nor seen"),
        (["--pixel-std", "-1"], "--pixel-std must be positive"),
    ],
)
def test_bad_input_exits_2_with_one_line(drive, capsys, tmp_path, extra, needle):
    d, _ = drive
    argv = ["survey", "refine", "--detections", str(d / "det.jsonl"), "--site",
            str(d / "site.yaml"), "--camera-model", str(d / "camera.yaml"), "--out",
            str(tmp_path / "s.yaml"), *extra]  # fmt: skip
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "s.yaml").exists()


def test_beacon_centre_offsets():
    level = rotations(np.zeros(1), np.zeros(1), np.zeros(1))
    cam = np.array([[0.0, 0.0, 0.0]])
    frame = np.zeros(2, dtype=int)
    big = Geometry(0.2, 0.3, 0.45)
    # straight above: symmetric, no offset; off axis: an offset that grows with the fixture's
    # size squared (a second-order effect of the shape's distortion)
    pts = np.array([[0.0, 0.0, 2.0], [1.5, 0.5, 1.0]])
    off = centre_offsets(CAMERA, level, cam, frame, pts, [big, big])
    assert np.abs(off[0]).max() < 1e-6
    assert np.hypot(*off[1]) > 0.05
    small = Geometry(0.1, 0.15, 0.225)
    off_small = centre_offsets(CAMERA, level, cam, frame, pts, [small, small])
    assert np.hypot(*off[1]) / np.hypot(*off_small[1]) == pytest.approx(4.0, rel=0.1)
