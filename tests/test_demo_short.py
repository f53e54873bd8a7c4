"""The reduced demo (``ringdot demo --short``: the first 9 s of the embedded warehouse scenario
``ideal`` and the first 8 s of ``field``, same code path as the full demo and
``make demo DEMO_ARGS=--short`` in CI).

End to end: beacon-sim traces for all 12 beacons -> rendered 185 deg fisheye frames with noise, a
glossy wall's mirror images and a hidden beacon -> decode / track / identify -> bearings -> RBL ->
pose filter. Checked against the renderer's ground truth: mean 2D error <= 5 cm, every beacon
identified, no track ever shows a wrong ID; the scenario's outliers really reach RBL (the hidden
beacon's mirror image carries its ID) and are rejected; the output files follow docs/formats.md.
"""

from __future__ import annotations

import json
import math

import pytest
from ringdot.cli.main import main
from ringdot.demo.report import summary_table
from ringdot.demo.scenario import HIDDEN_ID


@pytest.fixture(scope="module")
def short_demo(tmp_path_factory):
    """``ringdot demo --short --json`` once for the module: (output folder, printed summaries)."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("demo") / "demo-out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["demo", "--short", "--json", "--out", str(out)]) == 0
    return out, json.loads(buf.getvalue())


def test_short_demo_prints_and_writes_both_scenarios(short_demo):
    out, both = short_demo
    assert set(both) == {"ideal", "field"}
    assert json.loads((out / "summary.json").read_text()).keys() == both.keys()
    for name in both:
        assert (out / name / "poses.jsonl").is_file()
    assert "with_imu" in both["field"] and "with_imu" not in both["ideal"]
    assert (out / "field" / "imu.csv").read_text().startswith("t,ax,ay,az,gx,gy,gz\n")


def test_short_field_demo_holds_under_tilt_lens_and_survey_errors(short_demo):
    out, both = short_demo
    field = both["field"]
    assert field["conditions"]["max_tilt_deg"] > 1.0
    assert field["mean_error_m"] <= 0.03
    assert field["heading_error_deg"] <= 0.2
    assert field["wrong_ids"] == 0
    assert field["identified"] == field["beacons"]
    # the full-attitude pose is what the run gives by default
    assert field["solutions"].get("full-attitude", 0) > 0.9 * sum(field["solutions"].values())
    imu = field["with_imu"]
    assert imu["mean_error_m"] <= 0.03
    assert imu["wrong_ids"] == 0
    poses = [json.loads(line) for line in (out / "field" / "poses.jsonl").read_text().splitlines()]
    located = [p for p in poses if p["x"] is not None]
    assert all(p["solution"] == "full-attitude" for p in located[-50:])
    assert all(
        p["covariance"]["axes"] == ["x", "y", "heading", "tilt_x", "tilt_y"] for p in located[-50:]
    )


def test_short_field_demo_commissions_the_site_from_its_own_drive(short_demo):
    """Camera calibration and the survey network adjustment on the field drive: the principal
    point comes back towards the lens, the beacons' relative survey error shrinks, and the same
    frames located with the refined files are better than with the files as given."""
    out, both = short_demo
    field = both["field"]
    com = field["commissioned"]
    pp = com["principal_point_error_px"]
    assert math.hypot(*pp["after"]) < 0.5 * math.hypot(*pp["before"])
    survey = com["survey_error"]
    assert survey["after"]["relative_rms_m"] < 0.8 * survey["before"]["relative_rms_m"]
    assert com["mean_error_m"] < 0.8 * field["mean_error_m"]
    assert com["with_imu"]["mean_error_m"] < 0.8 * field["with_imu"]["mean_error_m"]
    assert com["wrong_ids"] == 0 and com["with_imu"]["wrong_ids"] == 0
    from ringdot.camera import load as load_camera
    from ringdot.formats.site import read_site

    cam = load_camera(out / "field" / "camera-commissioned.yaml")
    assert abs(cam.cx - load_camera(out / "field" / "camera.yaml").cx) > 0.5
    assert (
        read_site(out / "field" / "site-commissioned.yaml").ids
        == read_site(out / "field" / "site.yaml").ids
    )


def test_short_demo_meets_the_accuracy_and_identification_targets(short_demo):
    root, both = short_demo
    out = root / "ideal"
    summary = both["ideal"]

    # the contract keys of `ringdot demo --json`
    for key in (
        "mean_error_m",
        "p90_error_m",
        "max_error_m",
        "heading_error_deg",
        "wrong_ids",
        "beacons",
        "identified",
        "fps",
    ):
        assert key in summary, key
    assert summary["mean_error_m"] <= 0.05
    assert summary["p90_error_m"] <= 0.05
    assert summary["heading_error_deg"] <= 0.5
    assert summary["beacons"] == 12
    assert summary["identified"] == summary["beacons"]
    assert summary["wrong_ids"] == 0
    assert summary["pose_fraction"] > 0.75  # a fix from about 1 s on
    assert summary["fps"] > 0

    # the hazards of the scenario were really there: the hidden beacon was out of view for a
    # while, its mirror image carried its ID into RBL, and RBL rejected every such observation
    hidden = next(b for b in summary["per_beacon"] if b["id"] == HIDDEN_ID)
    assert hidden["frames_in_view"] < summary["frames"] - 30
    assert summary["reflection_observations_used"] > 0
    assert summary["outliers_rejected"] >= summary["reflection_observations_used"]
    for b in summary["per_beacon"]:
        assert b["latency_s"] is not None and b["latency_s"] < 6.0

    # files: summary.json equals the printed summary; poses JSONL has one record per frame
    assert json.loads((out / "summary.json").read_text())["mean_error_m"] == pytest.approx(
        summary["mean_error_m"]
    )
    poses = [json.loads(line) for line in (out / "poses.jsonl").read_text().splitlines()]
    assert len(poses) == summary["frames"]
    keys = {
        "frame",
        "t",
        "x",
        "y",
        "z",
        "heading",
        "method",
        "inliers",
        "outliers",
        "residual_rms",
    }
    assert all(keys <= set(p) for p in poses)
    located = [p for p in poses if p["x"] is not None]
    assert len(located) == summary["poses"]
    assert all(p["method"] == "rbl+filter" for p in located)
    # while the beacon is hidden its ID comes only from the mirror image: never an RBL inlier
    h = summary["hidden"]
    during = [p for p in located if h["t_start"] <= p["t"] < h["t_end"]]
    assert len(during) > 30
    assert all(HIDDEN_ID not in p["inliers"] for p in during)
    assert sum(HIDDEN_ID in p["outliers"] for p in during) > 10
    truth = {r["frame"]: r for r in map(json.loads, (out / "truth.jsonl").read_text().splitlines())}
    errors = [
        math.hypot(p["x"] - truth[p["frame"]]["x"], p["y"] - truth[p["frame"]]["y"])
        for p in located
    ]
    assert sum(errors) / len(errors) == pytest.approx(summary["mean_error_m"], rel=1e-9)
    for name in ("map.png", "frame.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert len(list((out / "traces").glob("beacon-*.trace"))) == 12

    # the terminal table shows the same figures, one row per beacon
    table = summary_table(summary).splitlines()
    assert any("wrong IDs 0" in line for line in table)
    assert (
        sum(
            line.split()[0] == str(b["id"])
            for line in table[1:]
            if line.split()
            for b in summary["per_beacon"]
        )
        == 12
    )


def test_tilt_from_the_beacons_matches_the_rendered_truth_on_the_ideal_path(short_demo):
    # issue 15: the full-attitude pose's own tilt estimate (no IMU) against the renderer's truth
    out, _ = short_demo
    truth = {}
    for line in (out / "ideal" / "truth.jsonl").read_text().splitlines():
        rec = json.loads(line)
        truth[rec["frame"]] = rec.get("tilt") or [0.0, 0.0]
    errors = []
    for line in (out / "ideal" / "poses.jsonl").read_text().splitlines():
        p = json.loads(line)
        if p["x"] is None or p.get("tilt") is None or p["frame"] not in truth:
            continue
        tx, ty = truth[p["frame"]]
        errors.append(math.degrees(math.hypot(p["tilt"][0] - tx, p["tilt"][1] - ty)))
    assert len(errors) > 100
    errors.sort()
    assert errors[int(0.9 * len(errors))] <= 0.1  # p90
    assert sum(errors) / len(errors) <= 0.05
