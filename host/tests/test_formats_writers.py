"""Every formats writer is all-or-nothing: a failure part way (a record that cannot be written, a
producer that raises) leaves the previous file untouched and no temporary file behind."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.errors import RingdotError
from ringdot.formats.bearings import write_bearings
from ringdot.formats.camera import write_camera
from ringdot.formats.detections import DetectionsWriter, write_detections
from ringdot.formats.jsonl import write_jsonl
from ringdot.formats.poses import write_poses
from ringdot.formats.samples import write_samples
from ringdot.formats.site import site_from_dict, write_site
from ringdot.formats.trace import write_trace
from ringdot.formats.trajectory import write_trajectory
from ringdot.formats.truth import TruthWriter
from ringdot.protocol.trace import EdgeTrace
from ringdot.sim.trajectory import Trajectory
from ringdot.vision.detections import FrameDetections


class Boom(Exception):
    pass


def _then_fail(first: Any) -> Iterator[Any]:
    yield first
    raise Boom


def _truth(path: Path) -> None:
    with TruthWriter(path) as out:
        out.write({"frame": 0, "x": 0, "y": 0, "heading": 0})
        raise Boom


def _detections_stream(path: Path) -> None:
    with DetectionsWriter(path) as out:
        out.write(FrameDetections(0, 0.0, []))
        raise Boom


class _NoDict:
    def to_dict(self) -> dict:
        raise Boom


TRACE = EdgeTrace(np.array([0.0, 0.001]), np.array([[1, 1], [0, 0]]))
WRITERS: dict[str, tuple[Callable[[Path], None], type[BaseException]]] = {
    "jsonl": (lambda p: write_jsonl(p, _then_fail({"a": 1})), Boom),
    "poses": (lambda p: write_poses(p, _then_fail({"frame": 0})), Boom),
    "bearings": (lambda p: write_bearings(p, _then_fail({"frame": 0, "obs": []})), Boom),
    "detections": (lambda p: write_detections(p, _then_fail(FrameDetections(0, 0.0))), Boom),
    "detections_stream": (_detections_stream, Boom),
    "truth": (_truth, Boom),
    "samples_nan": (lambda p: write_samples(p, np.array([1.0, np.nan])), RingdotError),
    "samples_empty": (lambda p: write_samples(p, np.array([])), RingdotError),
    "trace_bad_clock": (lambda p: write_trace(p, TRACE, 0.0), RingdotError),
    "trace_same_tick": (lambda p: write_trace(p, TRACE, 10.0), RingdotError),
    "camera": (lambda p: write_camera(_NoDict(), p), Boom),
    "site": (lambda p: write_site(_NoDict(), p), Boom),  # type: ignore[arg-type]
}


@pytest.mark.parametrize("name", sorted(WRITERS))
def test_failed_write_leaves_the_old_file_and_no_temp_file(tmp_path, name):
    write, error = WRITERS[name]
    path = tmp_path / "out"
    path.write_text("previous\n")
    with pytest.raises(error):
        write(path)
    assert path.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_writers_produce_what_the_readers_accept(tmp_path):
    from ringdot.formats.site import read_site
    from ringdot.formats.trace import read_trace
    from ringdot.formats.trajectory import read_trajectory

    site = site_from_dict({"beacons": [{"id": 3, "position": [1, 2, 3]}]})
    write_site(site, tmp_path / "site.yaml")
    assert read_site(tmp_path / "site.yaml").ids == [3]
    write_trace(tmp_path / "b.trace", TRACE, 16e6)
    assert np.array_equal(read_trace(tmp_path / "b.trace").levels, TRACE.levels)
    write_trajectory(Trajectory.static(1, 2, 0.5), tmp_path / "t.csv")
    assert np.allclose(read_trajectory(tmp_path / "t.csv").xyz[0], [1, 2, 0.5])
    write_camera(equidistant(32, 24), tmp_path / "camera.yaml")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "b.trace",
        "camera.yaml",
        "site.yaml",
        "t.csv",
    ]
