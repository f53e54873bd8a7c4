"""Round trips and reader details of the formats not covered by their own test files: bearings,
poses, ground truth, trajectory, camera.yaml, and the shared text / YAML / JSON-lines layers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.camera import equidistant, load
from ringdot.errors import FormatError
from ringdot.formats._text import iter_lines, read_text
from ringdot.formats._yaml import YamlMap, line_of, parse_yaml
from ringdot.formats.bearings import BearingsFrame, read_bearings, write_bearings
from ringdot.formats.camera import read_camera_doc, write_camera
from ringdot.formats.jsonl import JsonlWriter, iter_jsonl, write_jsonl
from ringdot.formats.poses import read_poses, write_poses
from ringdot.formats.trajectory import read_trajectory, write_trajectory
from ringdot.formats.truth import TruthWriter, read_truth
from ringdot.sim.trajectory import PathBuilder


def test_bearings_round_trip_keeps_missing_values_missing(tmp_path):
    frame = BearingsFrame(
        frame=4,
        t=0.25,
        ids=[3, "lamp"],
        azimuth=np.array([0.5, -1.0]),
        elevation=np.array([1.2, np.nan]),
        uv=np.array([[10.0, 20.0], [np.nan, np.nan]]),
        gravity=np.array([0.0, 0.1, -1.0]),
    )
    path = tmp_path / "b.jsonl"
    write_bearings(path, [frame, {"frame": 5, "t": None, "obs": []}])
    first, second = read_bearings(path)
    assert first.ids == [3, "lamp"] and first.t == 0.25
    assert np.array_equal(first.azimuth, frame.azimuth)
    assert first.elevation[0] == 1.2 and math.isnan(first.elevation[1])
    assert np.isnan(first.uv[1]).all() and np.array_equal(first.gravity, frame.gravity)
    assert second.frame == 5 and second.t is None and second.ids == []


def test_poses_round_trip_writes_nan_as_null(tmp_path):
    path = tmp_path / "p.jsonl"
    rec = {
        "frame": 1,
        "t": 0.1,
        "x": 1.5,
        "y": np.float64(2.0),
        "z": math.nan,
        "heading": 0.3,
        "method": "rbl",
        "inliers": [1, 2, 3],
        "outliers": [np.int64(4)],
        "residual_rms": 0.01,
    }
    write_poses(path, [rec])
    (back,) = read_poses(path)
    assert back["z"] is None and back["y"] == 2.0 and back["outliers"] == [4]
    assert "NaN" not in path.read_text()


def test_truth_writer_takes_records_with_to_json_and_dicts(tmp_path):
    class Truth:
        def to_json(self):
            return {"frame": 0, "t": 0.0, "x": 1, "y": 2, "z": 0.5, "heading": 0.1}

    path = tmp_path / "gt.jsonl"
    with TruthWriter(path) as out:
        out.write(Truth())
        out.write({"frame": 1, "x": 1, "y": 2, "heading": 0.2, "tilt": [0.01, 0.0]})
    assert [r["frame"] for r in read_truth(path)] == [0, 1]


def test_jsonl_writer_leaves_nothing_on_failure_and_skips_blank_lines(tmp_path):
    path = tmp_path / "x.jsonl"
    with pytest.raises(RuntimeError), JsonlWriter(path) as out:
        out.write({"a": 1})
        raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
    write_jsonl(path, [{"a": 1}, {"b": [1, 2]}])
    path.write_text(path.read_text() + "\n   \n")
    assert list(iter_jsonl(path)) == [(1, {"a": 1}), (2, {"b": [1, 2]})]


def test_trajectory_round_trip_with_tilt(tmp_path):
    traj = PathBuilder(0.0, 0.0, z=0.5).straight(1.0, speed=1.0).build()
    path = tmp_path / "t.csv"
    write_trajectory(traj, path)
    back = read_trajectory(path)
    assert np.allclose(back.t, traj.t) and np.allclose(back.xyz, traj.xyz, atol=1e-8)
    path.write_text("# comment\nt,x,y,z,heading,tilt_x,tilt_y\n0,1,2,3,0,0.1,-0.1\n")
    assert np.array_equal(read_trajectory(path).tilt, [[0.1, -0.1]])


def test_camera_yaml_round_trip_and_other_calibration_formats(tmp_path):
    cam = equidistant(64, 48, fov_deg=190.0)
    path = tmp_path / "camera.yaml"
    write_camera(cam, path)
    doc = read_camera_doc(path)
    assert isinstance(doc, YamlMap) and doc["model"] == cam.to_dict()["model"]
    uv = np.array([[30.0, 22.0], [32.0, 24.0]])
    assert np.allclose(load(path).pixel_to_ray(uv), cam.pixel_to_ray(uv))
    calib = tmp_path / "calib_results.txt"
    calib.write_text("#polynomial coefficients\n\n2 -100 0\n")
    assert read_camera_doc(calib) is None  # not camera.yaml: the OCamCalib reader's job
    (tmp_path / "cv.yaml").write_text("%YAML:1.0\n---\nK: !!opencv-matrix\n")
    assert read_camera_doc(tmp_path / "cv.yaml") is None


def test_text_reader_reports_the_line_and_column_of_a_bad_byte(tmp_path):
    path = tmp_path / "f.txt"
    path.write_bytes(b"ok\nalso ok\nbad \xe2\x28 here\n")
    with pytest.raises(
        FormatError, match=r"f.txt:3: expected UTF-8 text, found byte 0xe2 at column 5"
    ):
        read_text(path, 1000)
    with pytest.raises(FormatError, match=r"f.txt:3: expected UTF-8"):
        list(iter_lines(path))
    path.write_bytes(b"a\r\nb")
    assert list(iter_lines(path)) == [(1, "a"), (2, "b")]
    with pytest.raises(FormatError, match="at most 3 bytes"):
        read_text(path, 3)


def test_text_reader_handles_lines_and_characters_split_across_blocks(tmp_path):
    from ringdot.formats import _text

    path = tmp_path / "f.txt"
    first = "x" * (_text.BLOCK - 1) + "\u00e9"  # the 2-byte character straddles the block edge
    second = "y" * (3 * _text.BLOCK)  # a line longer than a block
    path.write_text(f"{first}\n{second}\n\u00e9")
    assert list(iter_lines(path)) == [(1, first), (2, second), (3, "\u00e9")]
    path.write_bytes(b"a\n" * _text.BLOCK + b"\x00")
    with pytest.raises(FormatError, match=rf"f.txt:{_text.BLOCK + 1}: expected text, found a NUL"):
        list(iter_lines(path))


def test_yaml_lines_of_fields():
    doc = parse_yaml("a:\n  b:\n    - 1\n    - {c: 2}\n", "f.yaml")
    assert line_of(doc, "a") == 1 and line_of(doc, "a.b") == 2
    assert line_of(doc, "a.b[1].c") == 4 and line_of(doc, "a.zzz") == 1
    assert line_of({"plain": "dict"}, "plain") is None
    with pytest.raises(
        FormatError, match=r"f.yaml:3: expected each key once \('a' is also on line 1\)"
    ):
        parse_yaml("a: 1\nb: 2\na: 3\n", "f.yaml")
    with pytest.raises(FormatError, match="f.yaml:2: expected no YAML aliases"):
        parse_yaml("x: &x 1\ny: *x\n", "f.yaml")
