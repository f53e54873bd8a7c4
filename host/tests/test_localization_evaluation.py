"""Evaluation against ground truth (:mod:`ringdot.localization.evaluation`): pose errors matched by
frame, their statistics, and the identification check against beacon views (duck-typed truth, no
simulator)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from ringdot.localization import FrameResult, IdentificationTally, identification
from ringdot.localization.evaluation import error_stats, pose_errors, truth_table
from ringdot.position.pose import Pose
from ringdot.vision.detections import FrameDetections, TrackRecord


@dataclass
class View:
    id: int
    u: float
    v: float
    kind: str
    in_image: bool = True
    occluded: bool = False


@dataclass
class Truth:
    frame: int
    t: float
    views: list[View] = field(default_factory=list)


def _rec(track: int, u: float, v: float, bid: int | None):
    return TrackRecord(track, u, v, 20, 100.0, bid)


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


def test_error_stats_without_poses_are_nan_and_zero():
    s = error_stats(np.zeros(0), np.zeros(0), 5)
    assert math.isnan(s["mean_error_m"]) and s["poses"] == 0 and s["pose_fraction"] == 0.0


def _frame(tracks, views, t=0.0, frame=0):
    fd = FrameDetections(frame, t, tracks)
    raw = Pose.invalid("test", "rbl")
    empty = np.zeros(0)
    res = FrameResult(frame, t, fd, [], [], empty, empty, np.zeros((0, 2)), [], raw, raw)
    return res, Truth(frame, t, [View(i, u, v, kind) for i, u, v, kind in views])


def test_identification_counts_wrong_ids_latency_and_mirror_images():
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
    # frame by frame, the tally says the same
    tally = IdentificationTally([5, 7])
    for res, tr in (f0, f1, f2):
        tally.add(res, tr)
    assert tally.wrong_ids == 1 and tally.to_json() == out


def test_a_track_far_from_every_light_with_an_id_is_a_wrong_id_and_hidden_beacons_are_not_in_view():
    views = [(5, 100.0, 100.0, "beacon")]
    res, tr = _frame([_rec(1, 400, 400, 5)], views)
    tr.views[0].occluded = True
    out = identification([res], [tr], [5])
    assert out["wrong_ids"] == 1 and out["in_view_ids"] == [] and out["identified_ids"] == []


def test_a_track_between_two_close_lights_is_right_when_one_of_them_has_its_id():
    # mirror images of 57 and 347 four pixels apart: the track on 57's image is not a wrong ID
    views = [(57, 733.0, 890.0, "reflection"), (347, 737.0, 880.0, "reflection")]
    res, tr = _frame([_rec(20, 734.8, 884.6, 57)], views)
    out = identification([res], [tr], [57, 347])
    assert out["wrong_ids"] == 0 and out["reflection_id_frames"] == 1
    # an ID that neither light has is still wrong
    res, tr = _frame([_rec(20, 734.8, 884.6, 150)], views)
    assert identification([res], [tr], [57, 347])["wrong_ids"] == 1


def test_ground_truth_files_with_beacon_views_feed_the_identification_check(tmp_path):
    import json

    from ringdot.errors import FormatError
    from ringdot.formats.truth import read_truth, truth_views

    view = {"id": 5, "u": 100.0, "v": 100.0, "kind": "beacon", "in_image": True}
    lines = [
        {
            "frame": 0,
            "t": 0.0,
            "x": 0,
            "y": 0,
            "heading": 0,
            "beacons": [{**view, "occluded": False}],
        },
        {"frame": 1, "t": 0.5, "x": 0, "y": 0, "heading": 0},  # no views listed
    ]
    f = tmp_path / "truth.jsonl"
    f.write_text("".join(json.dumps(x) + "\n" for x in lines))
    views = truth_views(read_truth(f))
    assert list(views) == [0] and views[0].views[0].kind == "beacon"
    res, _ = _frame([_rec(1, 101, 100, 5)], [])
    out = identification([res], [views[0]], [5])
    assert out["identified_ids"] == [5] and out["wrong_ids"] == 0
    f.write_text(json.dumps({**lines[0], "beacons": [{**view, "occluded": "no"}]}) + "\n")
    with pytest.raises(FormatError, match=r"truth.jsonl:1: beacons\[0\]: occluded"):
        read_truth(f)
