"""``ringdot run`` on a rendered video: the first 4 s of the demo warehouse rendered losslessly to an
.mkv in a temporary folder, then decoded and located from the file.

- the poses JSONL (docs/formats.md) is close to the renderer's ground truth (mean 2D error <= 5 cm);
- it is the demo's pipeline: the single-frame poses from the file equal the in-process
  :class:`ringdot.localization.Localizer` on the very same frames (FFV1 is lossless);
- :func:`ringdot.localization.run_video` given the renderer's beacon views finds no wrong ID;
- the optional outputs (detections, bearings, map) are written; bad input exits 2 with one line.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from ringdot.cli.main import main
from ringdot.demo.run import make_renderer
from ringdot.demo.scenario import warehouse
from ringdot.formats.camera import write_camera
from ringdot.formats.site import write_site
from ringdot.formats.truth import TruthWriter
from ringdot.localization import Localizer, LocalizerConfig, run_video, truth_table
from ringdot.sim.frame_writer import FrameSink
from ringdot.sim.sources import encoder_sources

DURATION = 4.0


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """(folder, video path, in-process raw pose records, scenario, ground truth) of a 4 s render of
    the demo scenario."""
    tmp = tmp_path_factory.mktemp("run")
    sc = warehouse(short=True, seed=5)
    sc = dataclasses.replace(
        sc, duration=DURATION, settings=dataclasses.replace(sc.settings, jitter_s=0.0)
    )
    renderer = make_renderer(sc, encoder_sources(sc.site))
    write_site(sc.site, tmp / "site.yaml")
    write_camera(sc.camera, tmp / "camera.yaml")
    sink = FrameSink(tmp / "v.mkv", sc.camera.width, sc.camera.height, renderer.fps)
    truth = TruthWriter(tmp / "truth.jsonl")
    loc = Localizer(sc.site, sc.camera, LocalizerConfig(filter=None))
    records = []
    truths = []
    for image, tr in renderer.frames_with_truth():
        sink.write(image)
        truth.write(tr.to_json())
        truths.append(tr)
        records.append(loc.process(tr.frame, tr.t, image).record())
    video = sink.close()  # a PNG folder where this OpenCV cannot write FFV1 losslessly
    truth.close()
    return tmp, video, records, sc, truths


def _run(capsys, *args: str) -> dict:
    assert main(["run", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_run_on_a_rendered_video_is_close_to_the_truth(rendered, capsys):
    tmp, video, *_ = rendered
    s = _run(
        capsys,
        "--video",
        str(video),
        "--camera-model",
        str(tmp / "camera.yaml"),
        "--site",
        str(tmp / "site.yaml"),
        "--out",
        str(tmp / "poses.jsonl"),
        "--truth",
        str(tmp / "truth.jsonl"),
        "--plot",
        str(tmp / "map.png"),
        "--detections",
        str(tmp / "det.jsonl"),
        "--bearings",
        str(tmp / "b.jsonl"),
    )
    frames = int(DURATION * 30)
    assert s["frames"] == frames and s["dropped_frames"] == 0
    assert s["method"] == "rbl+filter"
    assert s["poses"] > 0.6 * frames
    assert s["mean_error_m"] <= 0.05 and s["max_error_m"] <= 0.15
    assert s["wrong_ids"] == 0  # the truth file lists the beacon views: the wrong-ID check ran
    poses = [json.loads(x) for x in (tmp / "poses.jsonl").read_text().splitlines()]
    truth = [json.loads(x) for x in (tmp / "truth.jsonl").read_text().splitlines()]
    assert [p["frame"] for p in poses] == [t["frame"] for t in truth]
    err = [
        np.hypot(p["x"] - t["x"], p["y"] - t["y"])
        for p, t in zip(poses, truth, strict=True)
        if p["x"] is not None
    ]
    assert np.mean(err) == pytest.approx(s["mean_error_m"])
    assert len((tmp / "det.jsonl").read_text().splitlines()) == frames
    bear = [json.loads(x) for x in (tmp / "b.jsonl").read_text().splitlines()]
    assert len(bear) == frames and max(len(b["obs"]) for b in bear) >= 8
    assert (tmp / "map.png").read_bytes()[:4] == b"\x89PNG"


def test_run_uses_the_demo_pipeline(rendered, capsys):
    tmp, video, in_process, *_ = rendered
    _run(
        capsys,
        "--video",
        str(video),
        "--camera-model",
        str(tmp / "camera.yaml"),
        "--site",
        str(tmp / "site.yaml"),
        "--out",
        str(tmp / "raw.jsonl"),
        "--no-filter",
    )
    from_file = [json.loads(x) for x in (tmp / "raw.jsonl").read_text().splitlines()]
    assert len(from_file) == len(in_process)
    assert sum(r["x"] is not None for r in in_process) > 60
    for a, b in zip(from_file, in_process, strict=True):
        assert a["frame"] == b["frame"] and a["method"] == b["method"] == "rbl"
        assert a["inliers"] == b["inliers"] and a["outliers"] == b["outliers"]
        if b["x"] is None:
            assert a["x"] is None
        else:
            assert a["x"] == pytest.approx(b["x"], abs=1e-6)
            assert a["y"] == pytest.approx(b["y"], abs=1e-6)
            assert a["heading"] == pytest.approx(b["heading"], abs=1e-6)


def test_run_reports_bad_input_in_one_line(rendered, tmp_path, capsys):
    tmp, video, *_ = rendered
    bad_site = tmp_path / "site.yaml"
    bad_site.write_text("beacons:\n  - {id: 1, position: [0, 0]}\n")
    rc = main(
        [
            "run",
            "--video",
            str(video),
            "--camera-model",
            str(tmp / "camera.yaml"),
            "--site",
            str(bad_site),
            "--out",
            str(tmp_path / "p.jsonl"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "position" in err
    rc = main(
        [
            "run",
            "--video",
            str(tmp_path / "missing.mkv"),
            "--camera-model",
            str(tmp / "camera.yaml"),
            "--site",
            str(tmp / "site.yaml"),
            "--out",
            str(tmp_path / "p.jsonl"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "missing.mkv" in err
    assert not (tmp_path / "p.jsonl").exists()


def test_run_video_with_the_beacon_views_counts_no_wrong_id(rendered):
    from ringdot.vision.sources import open_source

    tmp, video, _, sc, truths = rendered
    s = run_video(
        open_source(video=str(video), fps=sc.camera.fps),
        sc.site,
        sc.camera,
        truth=truth_table(t.to_json() for t in truths),
        truth_frames={t.frame: t for t in truths},
        progress=None,
    )
    assert s.frames == len(truths) and s.wrong_ids == 0
    assert s.identification is not None and len(s.identification["identified_ids"]) >= 8
    assert s.identified_ids == s.identification["identified_ids"]
    assert s.errors is not None and s.errors["mean_error_m"] <= 0.05


def test_run_prints_one_summary_line_without_json(rendered, tmp_path, capsys):
    tmp, video, *_ = rendered
    out = tmp_path / "p.jsonl"
    args = ["run", "--video", str(video), "--camera-model", str(tmp / "camera.yaml")]
    args += ["--site", str(tmp / "site.yaml"), "--out", str(out), "--max-frames", "45"]
    assert main([*args, "--truth", str(tmp / "truth.jsonl")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(tuple(f"{k}/45 frames located (rbl+filter)" for k in range(46)))
    assert lines[0].endswith(f"-> {out}") and "beacons identified" in lines[0]
    assert len(lines) == 2 and lines[1].startswith("2D error mean ")
    assert len(out.read_text().splitlines()) == 45
