"""Renderer output: lossless FFV1 video and PNG folders round-trip bit-exactly; truth JSONL; CLI."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.cli.main import main
from ringdot.errors import RingdotError
from ringdot.formats.camera import write_camera
from ringdot.formats.site import site_from_dict, write_site
from ringdot.formats.trace import write_trace
from ringdot.formats.trajectory import write_trajectory
from ringdot.protocol import default_timing, encode
from ringdot.protocol.trace import EdgeTrace
from ringdot.sim.frame_writer import read_png_folder, read_video, render_to, video_round_trips
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.sources import encoder_sources, load_trace_sources
from ringdot.sim.trajectory import PathBuilder

CAM = equidistant(160, 128, 185.0, fps=30.0, exposure_s=1e-3)
SITE = site_from_dict(
    {
        "protocol": {"coding": "rupsook", "bits": 5, "header": "long", "fps_nominal": 30},
        "beacons": [
            {"id": 3, "position": [0.5, 0.0, 2.0]},
            {"id": 9, "position": [-0.5, 0.5, 2.0], "coding": "tupsook"},
        ],
    }
)
TRAJ = PathBuilder(0.0, 0.0, z=0.3).straight(0.3, speed=1.0).turn(0.5, radius=0.5).build()


def make_renderer(**kw):
    kw.setdefault("read_noise", 3.0)
    kw.setdefault("black_level", 10.0)
    return Renderer(SITE, CAM, TRAJ, encoder_sources(SITE), duration=0.4, seed=2, **kw)


def test_raw_and_ffv1_video_are_available_and_lossless():
    assert video_round_trips(codec="raw") and video_round_trips(codec="ffv1")


def test_ffv1_output_round_trips_bit_exact(tmp_path):
    expected = [img for _, _, img in make_renderer().frames()]
    out = render_to(make_renderer(), tmp_path / "f.mkv", codec="ffv1")
    got = read_video(out)
    assert len(got) == len(expected) and all(
        np.array_equal(a, b) for a, b in zip(got, expected, strict=True)
    )


def test_mkv_round_trips_bit_exact_and_truth_matches(tmp_path):
    expected = [img for _, _, img in make_renderer().frames()]
    out = render_to(make_renderer(), tmp_path / "v.mkv", tmp_path / "truth.jsonl")
    assert out == tmp_path / "v.mkv"
    got = read_video(out)
    assert len(got) == len(expected) == 12
    assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
    assert any(img.max() > 50 for img in got)
    lines = [json.loads(s) for s in (tmp_path / "truth.jsonl").read_text().splitlines()]
    assert [d["frame"] for d in lines] == list(range(12))
    r = make_renderer()
    for d in lines:
        assert set(d) >= {"frame", "t", "x", "y", "z", "heading", "beacons"}
        t = r.truth(d["frame"])
        assert d["t"] == t.t and d["x"] == pytest.approx(t.pose.position[0])
        ids = {b["id"] for b in d["beacons"]}
        assert ids == {3, 9}
    assert sorted(os.listdir(tmp_path)) == ["truth.jsonl", "v.mkv", "v.timestamps.txt"]


def test_png_folder_holds_16_bit_frames(tmp_path):
    r = make_renderer(bit_depth=12, gain=3000.0)
    expected = [img for _, _, img in r.frames()]
    make_renderer(bit_depth=12, gain=3000.0).render_to(tmp_path / "frames")
    got = read_png_folder(tmp_path / "frames")
    assert len(got) == len(expected) and got[0].dtype == np.uint16
    assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
    assert max(int(g.max()) for g in got) > 255


def test_refuses_non_empty_folder_and_deep_mkv(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(RingdotError, match="empty folder"):
        render_to(make_renderer(), tmp_path / "full")
    with pytest.raises(RingdotError, match="8-bit"):
        render_to(make_renderer(bit_depth=10), tmp_path / "v.mkv")
    assert sorted(os.listdir(tmp_path)) == ["full"]


def test_trace_folder_sources(tmp_path):
    for b in SITE.beacons:
        coding = SITE.coding_of(b.id)
        packet = encode(coding, b.id, 5, header="long", led_keys="ring_dot")
        trace = EdgeTrace.from_packet(packet, default_timing(coding, 30.0, 5, "long"))
        write_trace(tmp_path / f"beacon{b.id}.trace", trace, 16e6)
    sources = load_trace_sources(tmp_path, SITE)
    assert set(sources) == {3, 9}
    direct = encoder_sources(SITE)
    t0 = np.linspace(0.0, 2.0, 200)
    for bid in (3, 9):
        np.testing.assert_allclose(
            sources[bid].on_time(t0, t0 + 1e-3), direct[bid].on_time(t0, t0 + 1e-3), atol=1e-4
        )
    (tmp_path / "stray.trace").write_text("# clock_hz=16000000 id=4\n0 1 1\n")
    with pytest.raises(RingdotError, match="id=4 is not a beacon"):
        load_trace_sources(tmp_path, SITE)


@pytest.fixture
def files(tmp_path):
    write_site(SITE, tmp_path / "site.yaml")
    write_camera(CAM, tmp_path / "camera.yaml")
    write_trajectory(TRAJ, tmp_path / "traj.csv")
    return tmp_path


def test_cli_renders_video_and_truth(files, capsys):
    args = [
        "sim",
        "render",
        "--site",
        str(files / "site.yaml"),
        "--camera",
        str(files / "camera.yaml"),
    ]
    args += ["--trajectory", str(files / "traj.csv"), "--encoders", "--duration", "0.2"]
    args += [
        "--out",
        str(files / "v.mkv"),
        "--truth",
        str(files / "t.jsonl"),
        "--noise",
        "2",
        "--json",
    ]
    args += [
        "--mirror",
        "2,0,0,-1,0,0,0.4",
        "--occluder",
        "0,0,1,1,1.5,0.1,0.15",
        "--hide",
        "3,0,0.05",
    ]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 6 and summary["beacons"] == 2
    assert len(read_video(files / "v.mkv")) == 6
    truth = [json.loads(s) for s in (files / "t.jsonl").read_text().splitlines()]
    assert any(b["kind"] == "reflection" for b in truth[0]["beacons"])
    assert [
        b["occluded"] for b in truth[0]["beacons"] if b["id"] == 3 and b["kind"] == "beacon"
    ] == [True]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--duration", "0"], "--duration"),
        (["--duration", "1", "--mirror", "1,2"], "--mirror"),
        (["--duration", "1", "--hide", "77,0,1"], "--hide"),
        (["--duration", "1", "--bit-depth", "20"], "bit_depth"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(files, capsys, extra, message):
    args = [
        "sim",
        "render",
        "--site",
        str(files / "site.yaml"),
        "--camera",
        str(files / "camera.yaml"),
    ]
    args += [
        "--trajectory",
        str(files / "traj.csv"),
        "--steady",
        "--out",
        str(files / "o.mkv"),
        *extra,
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (files / "o.mkv").exists()


def test_cli_bad_site_file(files, capsys):
    (files / "site.yaml").write_text("beacons:\n  - {id: 1}\n")
    args = [
        "sim",
        "render",
        "--site",
        str(files / "site.yaml"),
        "--camera",
        str(files / "camera.yaml"),
    ]
    args += [
        "--trajectory",
        str(files / "traj.csv"),
        "--steady",
        "--out",
        str(files / "o"),
        "--duration",
        "1",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "beacons[0].position" in err and err.count("\n") == 1


def test_renderer_rejects_sources_for_unknown_ids():
    with pytest.raises(ValueError, match="not in the site"):
        Renderer(SITE, CAM, TRAJ, {42: SteadySource()})


def test_cli_with_trace_folder_to_png_and_short_trace_warning(files, capsys):
    traces = files / "traces"
    traces.mkdir()
    for b in SITE.beacons:
        coding = SITE.coding_of(b.id)
        packet = encode(coding, b.id, 5, header="long", led_keys="ring_dot")
        trace = EdgeTrace.from_packet(packet, default_timing(coding, 30.0, 5, "long"))
        write_trace(traces / f"b{b.id}.trace", trace, 16e6)
    args = [
        "sim",
        "render",
        "--site",
        str(files / "site.yaml"),
        "--camera",
        str(files / "camera.yaml"),
    ]
    args += ["--trajectory", str(files / "traj.csv"), "--traces", str(traces), "--duration", "0.2"]
    assert main([*args, "--out", str(files / "png")]) == 0
    assert len(read_png_folder(files / "png")) == 6
    assert "warning" not in capsys.readouterr().err
    # a finite (non-periodic) trace that stops early is reported, not silently extended
    (traces / "b9.trace").write_text(
        "# clock_hz=16000000 id=9 coding=tupsook bits=5\n0 1 0\n1000 0 1\n"
    )
    assert main([*args, "--out", str(files / "png2")]) == 0
    err = capsys.readouterr().err
    assert "beacon(s) 9 end before" in err and "3" not in err.split("beacon(s)")[1].split("end")[0]


def test_odd_frame_size_falls_back_to_png_frames(tmp_path, capsys):
    odd = equidistant(161, 127, 185.0)
    r = Renderer(SITE, odd, TRAJ, encoder_sources(SITE), duration=0.1, seed=2)
    expected = [img for _, _, img in r.frames()]
    out = r.render_to(tmp_path / "odd.mkv")
    assert out == tmp_path / "odd" and "PNG frames" in capsys.readouterr().err
    got = read_png_folder(out)
    assert len(got) == 3 and all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
