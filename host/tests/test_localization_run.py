"""``run_video`` (:mod:`ringdot.localization.run`) and its sinks, on in-process frames: results
reach the sinks frame by frame, the summary counts them, and a failed, interrupted or empty run
leaves no partial file. (Accuracy on rendered video: tests/test_demo_run_cli.py.)"""

from __future__ import annotations

import json

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.errors import RingdotError
from ringdot.formats.site import site_from_dict
from ringdot.localization import (
    DetectionsFileSink,
    MapPlotSink,
    ResultList,
    bearings_file,
    open_sinks,
    poses_file,
    run_video,
)
from ringdot.vision.sources import Frame

SITE = site_from_dict(
    {"beacons": [{"id": i, "position": [float(i), 1.0, 3.0]} for i in (1, 2, 3, 4)]}
)
CAMERA = equidistant(160, 120)


class Frames:
    """Blank frames; counts what was read, optionally fails at frame ``fail_at``."""

    def __init__(self, n: int, fail_at: int | None = None, error: BaseException | None = None):
        self.n, self.fail_at, self.error = n, fail_at, error
        self.read = 0
        self.closed = False
        self.length = n

    def __iter__(self):
        for i in range(self.n):
            if i == self.fail_at:
                raise self.error
            self.read += 1
            yield Frame(i, i / 30.0, np.zeros((CAMERA.height, CAMERA.width), np.uint8))

    def close(self) -> None:
        self.closed = True


class Recorder(ResultList):
    """Notes how many frames the source had given when each result arrived."""

    def __init__(self, source: Frames):
        super().__init__()
        self.source = source
        self.read_at: list[int] = []

    def write(self, result) -> None:
        super().write(result)
        self.read_at.append(self.source.read)


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_results_reach_the_sinks_as_they_are_computed(tmp_path):
    src = Frames(6)
    rec = Recorder(src)
    sinks = [
        poses_file(tmp_path / "p.jsonl"),
        bearings_file(tmp_path / "b.jsonl"),
        DetectionsFileSink(tmp_path / "d.jsonl"),
        rec,
    ]
    s = run_video(src, SITE, CAMERA, sinks=sinks, progress=None)
    assert rec.read_at == [1, 2, 3, 4, 5, 6]  # each result before the next frame is read
    assert [r.frame for r in rec] == list(range(6)) and src.closed
    poses = _lines(tmp_path / "p.jsonl")
    assert [p["frame"] for p in poses] == list(range(6)) and all(p["x"] is None for p in poses)
    assert [b["obs"] for b in _lines(tmp_path / "b.jsonl")] == [[]] * 6
    assert len(_lines(tmp_path / "d.jsonl")) == 6
    assert (s.frames, s.frames_located, s.identified, s.beacons) == (6, 0, 0, 4)
    assert s.errors is None and s.wrong_ids is None and not s.interrupted
    j = s.to_json()
    assert j["frames"] == 6 and j["poses"] == 0 and j["method"] == "rbl+filter"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.jsonl", "d.jsonl", "p.jsonl"]


def test_truth_adds_the_error_statistics(tmp_path):
    truth = {i: (0.0, 0.0, 0.0) for i in range(3)}
    s = run_video(Frames(3), SITE, CAMERA, truth=truth, progress=None)
    assert s.errors is not None and s.errors["poses"] == 0  # no fix on blank frames
    assert s.to_json()["pose_fraction"] == 0.0


def test_max_frames_stops_reading(tmp_path):
    src = Frames(10)
    s = run_video(src, SITE, CAMERA, max_frames=4, progress=None)
    assert s.frames == 4 and src.read == 4 and src.closed


def test_an_empty_source_is_an_error_and_leaves_no_file(tmp_path):
    src = Frames(0)
    with pytest.raises(RingdotError, match="cam0: no frames could be read"):
        run_video(src, SITE, CAMERA, sinks=[poses_file(tmp_path / "p.jsonl")], name="cam0")
    assert list(tmp_path.iterdir()) == [] and src.closed


@pytest.mark.parametrize("error", [RingdotError("v.mkv: broken frame"), KeyboardInterrupt()])
def test_a_failing_run_leaves_no_partial_file(tmp_path, error):
    src = Frames(6, fail_at=3, error=error)
    sinks = [poses_file(tmp_path / "p.jsonl"), DetectionsFileSink(tmp_path / "d.jsonl")]
    with pytest.raises(type(error)):
        run_video(src, SITE, CAMERA, sinks=sinks, progress=None)
    assert list(tmp_path.iterdir()) == [] and src.closed


def test_ctrl_c_can_end_a_live_run_normally(tmp_path):
    src = Frames(6, fail_at=3, error=KeyboardInterrupt())
    s = run_video(
        src,
        SITE,
        CAMERA,
        sinks=[poses_file(tmp_path / "p.jsonl")],
        keep_on_interrupt=True,
        progress=None,
    )
    assert s.interrupted and s.frames == 3 and s.to_json()["interrupted"] is True
    assert len(_lines(tmp_path / "p.jsonl")) == 3


def test_sinks_open_all_or_none_and_fail_before_the_run(tmp_path):
    with pytest.raises(RingdotError, match="does not exist"):
        open_sinks(
            [
                lambda: poses_file(tmp_path / "p.jsonl"),
                lambda: MapPlotSink(tmp_path / "missing" / "map.png", SITE),
            ]
        )
    assert list(tmp_path.iterdir()) == []
