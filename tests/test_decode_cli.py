"""``ringdot decode`` end to end: a rendered video file / image folder + site.yaml + camera.yaml ->
detections JSONL, annotated video and summary; bad input -> one line, exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from ringdot.camera import equidistant
from ringdot.formats.camera import write_camera
from ringdot.formats.detections import read_detections
from ringdot.formats.site import site_from_dict, write_site
from ringdot.protocol import default_timing, encode
from ringdot.protocol.trace import EdgeTrace
from ringdot.sim.render import Renderer
from ringdot.sim.trajectory import Trajectory

FPS = 60.0
IDS = [5, 12, 33, 58]
RINGDOT = [sys.executable, "-m", "ringdot.cli.main"]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """site.yaml, camera.yaml and 1.3 s of frames of 4 RUPSOOK ring/dot beacons (6 bits, 60 fps)."""
    d = tmp_path_factory.mktemp("decode-cli")
    site = site_from_dict(
        {
            "protocol": {
                "coding": "rupsook",
                "bits": 6,
                "header": "long",
                "fps_nominal": FPS,
            },
            "geometry": {"dot_diameter": 0.10, "ring_inner": 0.16, "ring_outer": 0.30},
            "beacons": [
                {"id": i, "position": [x, y, 3.0]}
                for i, (x, y) in zip(IDS, [(-1, -1), (1, -1), (-1, 1), (1, 1)], strict=True)
            ],
        }
    )
    camera = equidistant(320, 240, 185.0, fps=FPS, exposure_s=2e-4)
    write_site(site, d / "site.yaml")
    write_camera(camera, d / "camera.yaml")
    timing = default_timing("rupsook", FPS, 6, "long")
    sources = {
        i: EdgeTrace.from_packet(encode("rupsook", i, 6, led_keys="ring_dot"), timing) for i in IDS
    }
    r = Renderer(
        site,
        camera,
        Trajectory.static(0.0, 0.0, 0.5, duration=1.3),
        sources,
        gain=250.0,
        read_noise=2.0,
        black_level=8.0,
    )
    frames = list(r.frames())
    return d, frames


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*RINGDOT, *args], check=False, capture_output=True, text=True, timeout=120
    )


def test_decode_video_file_writes_detections_annotation_and_summary(scene, tmp_path: Path) -> None:
    d, frames = scene
    video = tmp_path / "in.mkv"
    wr = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), FPS, (320, 240), False)
    for _, _, img in frames:
        wr.write(img)
    wr.release()
    out, ann = tmp_path / "det.jsonl", tmp_path / "ann.mkv"
    p = _run(
        "decode", "--video", str(video), "--camera-model", str(d / "camera.yaml"),
        "--site", str(d / "site.yaml"), "--out", str(out), "--annotate", str(ann), "--json",
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["frames"] == len(frames) and summary["dropped"] == 0
    assert sorted(int(k) for k in summary["identified"]) == IDS
    recs = read_detections(out)
    assert [r.frame for r in recs] == list(range(len(frames)))
    last = recs[-1]
    assert sorted(r.id for r in last.tracks if r.id is not None) == IDS
    # Each line follows the contract keys.
    first = json.loads(out.read_text().splitlines()[0])
    assert set(first) >= {"frame", "t", "tracks"}
    assert all(set(t) >= {"track", "u", "v", "area", "intensity", "id"} for t in first["tracks"])
    cap = cv2.VideoCapture(str(ann))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == len(frames)
    # Human summary names the IDs and their first frame.
    p = _run(
        "decode",
        "--video",
        str(video),
        "--site",
        str(d / "site.yaml"),
        "--out",
        str(tmp_path / "d2.jsonl"),
    )
    assert p.returncode == 0, p.stderr
    for i in IDS:
        assert f"  {i:>6}  frame" in p.stdout


def test_decode_image_folder_reports_a_missing_frame(scene, tmp_path: Path) -> None:
    d, frames = scene
    folder = tmp_path / "frames"
    folder.mkdir()
    for index, _, img in frames:
        if index != 40:  # one frame lost
            cv2.imwrite(str(folder / f"frame_{index:05d}.png"), img)
    out = tmp_path / "det.jsonl"
    p = _run(
        "decode",
        "--video",
        str(folder),
        "--fps",
        str(FPS),
        "--site",
        str(d / "site.yaml"),
        "--out",
        str(out),
        "--json",
    )
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["dropped"] == 1 and summary["dropped_events"] == [[41, 1]]
    assert sorted(int(k) for k in summary["identified"]) == IDS
    assert read_detections(out)[40].dropped_before == 1


@pytest.mark.parametrize(
    "args, message",
    [
        (["--video", "/nonexistent/v.mkv"], "v.mkv"),
        (["--video", "{d}/site.yaml"], "site.yaml"),
        (["--video", "{d}", "--site", "{d}/missing.yaml"], "missing.yaml"),
        (["--video", "{d}", "--camera-model", "{d}/site.yaml"], "site.yaml"),
        (["--camera", "63"], "camera 63"),
    ],
)
def test_decode_bad_input_is_one_line_and_exit_2(scene, tmp_path: Path, args, message) -> None:
    d, _ = scene
    args = [a.replace("{d}", str(d)) for a in args]
    if "--site" not in args:
        args += ["--site", str(d / "site.yaml")]
    out = tmp_path / "never.jsonl"
    p = _run("decode", *args, "--out", str(out))
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in p.stderr
    assert not out.exists()
