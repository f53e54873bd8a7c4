"""Pieces of the demo pipeline without rendering: the back-projection naming rules of
:mod:`ringdot.demo.localizer`, the error/identification bookkeeping of :mod:`ringdot.demo.report`,
the beacon-sim command lines of the scenario, and ``ringdot demo`` input errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.cli.main import main
from ringdot.demo.localizer import backproject_names, identified_observations
from ringdot.demo.report import error_stats, pose_errors, truth_table
from ringdot.demo.run import beacon_sim_command
from ringdot.demo.scenario import BEACONS, HIDDEN_ID, warehouse
from ringdot.vision.detections import TrackRecord


def _rec(track: int, u: float, v: float, bid: int | None, intensity: float = 100.0):
    return TrackRecord(track, u, v, 20, intensity, bid)


def test_identified_observations_keep_site_ids_and_the_brighter_duplicate():
    recs = [
        _rec(1, 10, 10, 5, 50.0),
        _rec(2, 90, 90, 5, 500.0),  # same id, brighter: kept
        _rec(3, 40, 40, 999),  # not a site beacon
        _rec(4, 60, 60, None),
    ]
    named = identified_observations(recs, {5, 7})
    assert list(named) == [5] and named[5].track == 2


def test_backprojection_moves_an_id_from_a_mirror_image_to_the_track_on_the_prediction():
    mirror = _rec(1, 300, 100, 57)  # decoded 57, far from where 57 should be
    direct = _rec(2, 101, 99, None)  # undecoded, on the prediction of 57
    other = _rec(3, 500, 500, 88)
    named = identified_observations([mirror, direct, other], {57, 88})
    out, renamed = backproject_names(
        named,
        [mirror, direct, other],
        {57: np.array([100.0, 100.0]), 88: np.array([500.0, 502.0])},
        12.0,
    )
    assert renamed == [57]
    assert out[57].track == 2 and out[88].track == 3


def test_backprojection_never_overrides_a_decoded_track_near_its_prediction():
    decoded = _rec(1, 100, 100, 57)
    near = _rec(2, 104, 100, None)
    named = identified_observations([decoded, near], {57})
    out, renamed = backproject_names(named, [decoded, near], {57: np.array([102.0, 100.0])}, 12.0)
    assert renamed == [] and out[57].track == 1


def test_backprojection_names_only_unambiguous_blobs():
    a, b = _rec(1, 100, 100, None), _rec(2, 108, 100, None)
    out, renamed = backproject_names({}, [a, b], {9: np.array([104.0, 100.0])}, 12.0)
    assert renamed == [] and out == {}
    out, renamed = backproject_names({}, [a], {9: np.array([104.0, 100.0])}, 12.0)
    assert renamed == [9] and out[9].track == 1
    out, renamed = backproject_names({}, [a], {9: np.array([150.0, 100.0])}, 12.0)
    assert renamed == []


def test_pose_errors_match_frames_and_wrap_heading():
    truth = truth_table(
        [
            {"frame": 0, "x": 0.0, "y": 0.0, "heading": math.pi - 0.01},
            {"frame": 1, "x": 1.0, "y": 1.0, "heading": 0.0},
        ]
    )
    recs = [
        {"frame": 0, "x": 0.03, "y": 0.04, "heading": -math.pi + 0.01},
        {"frame": 1, "x": None, "y": None, "heading": None},
        {"frame": 7, "x": 0.0, "y": 0.0, "heading": 0.0},  # no truth
    ]
    frames, e2d, eh = pose_errors(recs, truth)
    assert frames.tolist() == [0]
    assert e2d[0] == pytest.approx(0.05) and eh[0] == pytest.approx(0.02)
    s = error_stats(e2d, eh, 3)
    assert s["mean_error_m"] == pytest.approx(0.05) and s["pose_fraction"] == pytest.approx(1 / 3)


def test_scenario_has_the_required_shape_and_every_beacon_its_own_firmware_config(
    tmp_path,
):
    sc = warehouse()
    assert 10 <= len(sc.site.beacons) <= 12
    pos = sc.site.positions()
    assert pos[:, 2].min() >= 6.0 and pos[:, 2].max() <= 9.0
    assert sc.duration >= 30.0 and sc.camera.fps == 30.0 and sc.camera.field_of_view_deg == 185.0
    assert sc.mirrors and sc.occluders and sc.hidden[0].id == HIDDEN_ID
    speeds = np.hypot(*np.diff(sc.trajectory.xyz[:, :2], axis=0).T) / np.diff(sc.trajectory.t)
    assert np.isclose(speeds.max(), 1.0, atol=1e-6) and (speeds < 1e-9).sum() > 50  # a stop
    short = warehouse(short=True)
    assert short.duration < sc.duration and short.site.ids == sc.site.ids
    cmds = [
        beacon_sim_command(tmp_path / "sim", sc, bid, tmp_path / "t", 2.0) for bid, _ in BEACONS
    ]
    for (bid, _), cmd in zip(BEACONS, cmds, strict=True):
        assert f"beacon_id={bid}" in cmd and "coding=rupsook" in cmd and "--duration" in cmd
    assert len({" ".join(c) for c in cmds}) == len(cmds)


def test_demo_rejects_an_output_path_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["demo", "--short", "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a folder" in err


def _frame(tracks, views, t=0.0, frame=0):
    from ringdot.demo.localizer import FrameResult
    from ringdot.position.pose import Pose
    from ringdot.sim.render import BeaconView, FrameTruth
    from ringdot.sim.trajectory import Pose as TruePose
    from ringdot.vision.detections import FrameDetections

    truth = FrameTruth(
        frame,
        t,
        TruePose(t, np.zeros(3), 0.0),
        [BeaconView(i, u, v, kind, True, False) for i, u, v, kind in views],
    )
    fd = FrameDetections(frame, t, tracks)
    raw = Pose.invalid("test", "rbl")
    empty = np.zeros(0)
    res = FrameResult(frame, t, fd, [], [], empty, empty, np.zeros((0, 2)), [], raw, raw)
    return res, truth


def test_identification_counts_wrong_ids_latency_and_mirror_images():
    from ringdot.demo.report import identification

    views = [
        (5, 100.0, 100.0, "beacon"),
        (7, 300.0, 300.0, "beacon"),
        (5, 100.0, 400.0, "reflection"),
    ]
    f0 = _frame([_rec(1, 100, 101, None), _rec(2, 301, 300, None)], views, t=0.0, frame=0)
    f1 = _frame(
        [_rec(1, 100, 101, 5), _rec(2, 301, 300, 5), _rec(3, 100, 399, 5)],
        views,
        t=0.5,
        frame=1,
    )
    f2 = _frame([_rec(1, 100, 101, 5), _rec(2, 301, 300, 7)], views, t=1.0, frame=2)
    out = identification([f0[0], f1[0], f2[0]], [f0[1], f1[1], f2[1]], [5, 7])
    assert out["wrong_ids"] == 1 and out["wrong_id_tracks"] == [{"track": 2, "id": 5}]
    assert out["reflection_id_frames"] == 1
    lat = {b["id"]: b["latency_s"] for b in out["per_beacon"]}
    assert lat == {5: pytest.approx(0.5), 7: pytest.approx(1.0)}


def test_backprojection_skips_a_blob_two_predictions_could_claim():
    a = _rec(1, 100, 100, None)
    pred = {9: np.array([95.0, 100.0]), 10: np.array([106.0, 100.0])}
    out, renamed = backproject_names({}, [a], pred, 12.0)
    assert renamed == [] and out == {}


def test_a_bad_beacon_sim_override_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RINGDOT_BEACON_SIM", str(tmp_path / "no-such-sim"))
    assert main(["demo", "--short", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RINGDOT_BEACON_SIM" in err and "no-such-sim" in err
