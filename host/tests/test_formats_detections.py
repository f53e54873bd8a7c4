"""Detections JSONL (ringdot.formats.detections): round trip, the contract's keys, atomic writing,
field errors with the line."""

from __future__ import annotations

import json

import pytest
from ringdot.errors import FormatError
from ringdot.formats.detections import (
    DetectionsWriter,
    iter_detections,
    read_detections,
    write_detections,
)
from ringdot.vision.detections import FrameDetections, TrackRecord


def test_detections_jsonl_round_trip_and_contract(tmp_path) -> None:
    frames = [
        FrameDetections(0, 0.0, [TrackRecord(0, 10.25, 20.5, 31, 4000.0, None)]),
        FrameDetections(
            2,
            0.0667,
            [
                TrackRecord(0, 11.0, 21.0, 30, 3900.0, 7, True),
                TrackRecord(3, 1.0, 2.0, 0, 0.0, None, visible=False),
            ],
            dropped_before=1,
        ),
    ]
    path = tmp_path / "d.jsonl"
    write_detections(path, frames)
    lines = path.read_text().splitlines()
    first = json.loads(lines[0])
    assert first == {
        "frame": 0,
        "t": 0,
        "tracks": [{"track": 0, "u": 10.25, "v": 20.5, "area": 31, "intensity": 4000, "id": None}],
    }
    back = read_detections(path)
    assert back[1].tracks[0].id == 7 and back[1].tracks[0].confirmed
    assert back[1].tracks[1].visible is False and back[1].dropped_before == 1
    assert back[1].ids() == {0: 7}


def test_detections_writer_is_atomic(tmp_path) -> None:
    path = tmp_path / "d.jsonl"
    path.write_text("old\n")
    with pytest.raises(KeyError):
        with DetectionsWriter(path) as w:
            w.write(FrameDetections(0, 0.0, []))
            raise KeyError("boom")
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["d.jsonl"]


TRACK = '{"track": 0, "u": 1, "v": 2, "area": 3, "intensity": 4'


@pytest.mark.parametrize(
    "line, where",
    [
        ("not json", "d.jsonl:1"),
        ('{"frame": 0, "t": 0}', "d.jsonl:1: expected the field 'tracks'"),
        ('{"frame": "a", "t": 0, "tracks": []}', "d.jsonl:1: frame: expected an integer"),
        (
            '{"frame": 0, "t": 0, "tracks": [' + TRACK + "}]}",
            "tracks[0]: expected the field 'id'",
        ),
        ('{"frame": 0, "t": 0, "tracks": [' + TRACK + ', "id": "x"}]}', "tracks[0].id: expected"),
        ('{"frame": 0, "t": 0, "tracks": [' + TRACK + ', "id": 1, "visible": 0}]}', ".visible:"),
        (
            '{"frame": 0, "t": 0, "tracks": [], "gravity": [0, 0, 0]}',
            "gravity: expected a non-",
        ),
        ('{"frame": 0, "t": 0, "tracks": [], "dropped_before": -1}', "dropped_before: expected"),
    ],
)
def test_detections_reader_names_the_bad_field(tmp_path, line: str, where: str) -> None:
    path = tmp_path / "d.jsonl"
    path.write_text(line + "\n")
    with pytest.raises(FormatError) as exc:
        read_detections(path)
    assert where in str(exc.value)


def test_gravity_extension_round_trips_and_lines_are_numbered(tmp_path) -> None:
    path = tmp_path / "d.jsonl"
    write_detections(path, [FrameDetections(3, 0.1, [], gravity=(0.0, 0.1, -1.0))])
    path.write_text("\n" + path.read_text())  # a blank first line is skipped, not miscounted
    ((line, frame),) = list(iter_detections(path))
    assert line == 2 and frame.frame == 3 and frame.gravity == (0.0, 0.1, -1.0)
