"""``ringdot run --mcap``: the recording read back with the ``mcap`` reader. Every channel carries
its Foxglove well-known schema (JSON Schema encoding, JSON messages), every message fits its
schema's declared fields and types, and the poses equal the poses JSONL of the same run."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest
from support.cli import ringdot
from support.example_run import render_example, run_args

FRAMES = 70
FOXGLOVE = {
    "/camera/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
    "/beacons": "foxglove.SceneUpdate",
    "/camera/annotated": "foxglove.CompressedImage",
}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mcap")
    video = render_example(folder)
    res = ringdot(*run_args(video, "--max-frames", str(FRAMES), "--out", str(folder / "p.jsonl"),
                            "--mcap", str(folder / "run.mcap"), "--mcap-images"))  # fmt: skip
    assert res.returncode == 0, res.stderr
    return folder


def _read(path):
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        messages = [
            (ch.topic, sc, json.loads(m.data), m.log_time) for sc, ch, m in reader.iter_messages()
        ]
    return summary, messages


def _fits(value, schema, where="") -> None:
    """``value`` has only the schema's properties, with its types (recursively)."""
    kind = schema.get("type")
    if kind == "object":
        assert isinstance(value, dict), where
        props = schema.get("properties")
        if props is not None:
            assert set(value) <= set(props), f"{where}: {set(value) - set(props)} not in the schema"
            for k, v in value.items():
                _fits(v, props[k], f"{where}.{k}")
    elif kind == "array":
        assert isinstance(value, list), where
        for i, v in enumerate(value):
            _fits(v, schema["items"], f"{where}[{i}]")
    elif kind == "number":
        assert isinstance(value, (int, float)) and math.isfinite(value), where
    elif kind == "integer":
        assert isinstance(value, int) and value >= schema.get("minimum", -math.inf), where
        assert value <= schema.get("maximum", math.inf), where
    elif kind == "string":
        assert isinstance(value, str), where
    elif kind == "boolean":
        assert isinstance(value, bool), where


def test_channels_carry_the_foxglove_schemas(recording):
    summary, messages = _read(recording / "run.mcap")
    topics = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    for topic, name in FOXGLOVE.items():
        assert topics[topic].name == name and topics[topic].encoding == "jsonschema"
        assert json.loads(topics[topic].data)["title"] == name
    assert {ch.message_encoding for ch in summary.channels.values()} == {"json"}
    assert topics["/ringdot/pose"].name == "ringdot.Pose"
    counts = {
        summary.channels[cid].topic: n
        for cid, n in summary.statistics.channel_message_counts.items()
    }
    assert counts["/beacons"] == counts["/ringdot/pose"] == counts["/camera/annotated"] == FRAMES
    for topic, schema, message, _ in messages:
        _fits(message, json.loads(schema.data), topic)


def test_poses_match_the_poses_file(recording):
    _, messages = _read(recording / "run.mcap")
    poses = [json.loads(x) for x in (recording / "p.jsonl").read_text().splitlines()]
    located = [p for p in poses if p["x"] is not None]
    in_frame = [(m, t) for topic, _, m, t in messages if topic == "/camera/pose"]
    assert len(in_frame) == len(located) > 10
    for (m, t), p in zip(in_frame, located, strict=True):
        assert m["frame_id"] == "world"
        assert t == round(p["t"] * 1e9)
        assert m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] == t
        pos = m["pose"]["position"]
        assert (pos["x"], pos["y"], pos["z"]) == pytest.approx((p["x"], p["y"], p["z"]))
        q = m["pose"]["orientation"]
        assert q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0)
        # rotating the camera +x axis by q gives the heading (the tilt is a fraction of a degree)
        x_axis = (1 - 2 * (q["y"] ** 2 + q["z"] ** 2), 2 * (q["x"] * q["y"] + q["w"] * q["z"]))
        assert math.atan2(x_axis[1], x_axis[0]) == pytest.approx(p["heading"], abs=2e-2)
    raw = [m for topic, _, m, _ in messages if topic == "/ringdot/pose"]
    assert raw == poses


def test_beacons_and_images(recording):
    import cv2

    _, messages = _read(recording / "run.mcap")
    scenes = [m for topic, _, m, _ in messages if topic == "/beacons"]
    entity = scenes[-1]["entities"][0]
    assert entity["frame_id"] == "world" and len(entity["spheres"]) == 6
    assert len(entity["texts"]) == 6 and {t["text"] for t in entity["texts"]} >= {"23", "57"}
    green = [s for s in entity["spheres"] if s["color"]["g"] > 0.5 > s["color"]["r"]]
    assert green and entity["lines"] and len(entity["lines"][0]["points"]) == 2 * len(green)
    image = next(m for topic, _, m, _ in messages if topic == "/camera/annotated")
    assert image["format"] == "jpeg" and image["frame_id"] == "camera"
    decoded = cv2.imdecode(
        np.frombuffer(base64.b64decode(image["data"]), np.uint8), cv2.IMREAD_COLOR
    )
    assert decoded.shape == (480, 640, 3)


def test_a_failed_run_leaves_no_recording(tmp_path):
    res = ringdot(*run_args(tmp_path / "missing.mkv", "--mcap", str(tmp_path / "r.mcap")))
    assert res.returncode == 2 and not (tmp_path / "r.mcap").exists()
    assert list(tmp_path.iterdir()) == []
    res = ringdot(*run_args(tmp_path / "missing.mkv", "--out", "-", "--mcap-images"))
    assert res.returncode == 2 and "--mcap-images: only with --mcap" in res.stderr
