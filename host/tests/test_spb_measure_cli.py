"""``ringdot spb measure`` on a samples file and a video (OpenCV): JSON, plot, bad input."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from ringdot import sampling
from ringdot.cli.main import main
from ringdot.protocol import default_timing, encode
from ringdot.protocol.rupsook import packet_length
from ringdot.protocol.trace import EdgeTrace

CAM_FPS = 29.97


def _record(n: int, header: str = "long", noise: float = 1.5):
    timing = default_timing("spb", 30.0, 9, header, spb=3.6)
    trace = EdgeTrace.from_packet(encode("spb", 0, 9, led_keys="both"), timing)
    x, _ = sampling.sample(
        trace,
        n,
        CAM_FPS,
        exposure_s=100e-6,
        start_s=0.3,
        low=20,
        high=200,
        noise_sigma=noise,
        rng=3,
    )
    t_b, t_cam = timing.symbol_period_s, 1 / CAM_FPS
    frac = math.fmod(t_cam / (2 * t_b), 1.0)
    m = packet_length(9, header)
    return x, 1 / min(frac, 1 - frac), 2 * t_b / math.fmod(t_cam, m * t_b)


def test_measure_samples_file_json_and_plot(tmp_path, capsys):
    x, true_pattern, true_protocol = _record(300)
    f = tmp_path / "s.txt"
    f.write_text(f"# fps={CAM_FPS}\n" + "\n".join(f"{v:.3f}" for v in x) + "\n")
    png = tmp_path / "spb.png"
    args = ["spb", "measure", "--samples", str(f), "--bits", "9", "--header", "long"]
    assert main([*args, "--json", "--plot", str(png)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fps"] == CAM_FPS and doc["M"] == 23
    assert abs(doc["spb_pattern"] - true_pattern) <= doc["uncertainty"]
    assert abs(doc["spb_count"] - true_pattern) <= doc["spb_count_uncertainty"]
    assert abs(doc["spb_fit"] - true_pattern) <= doc["spb_fit_uncertainty"]
    assert abs(doc["spb_protocol"] - true_protocol) <= doc["spb_protocol_uncertainty"]
    reach = doc["frames_to_0.01"]
    assert reach["phase_fit"] is not None and (
        reach["count"] is None or reach["phase_fit"] < reach["count"]
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "spb_count" in out and "spb_protocol" in out


def _write_video(path, x, roi_box=(20, 12, 10, 10), size=(64, 48)):
    w, h = size
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (w, h), False)
    assert vw.isOpened()
    bx, by, bw, bh = roi_box
    for v in x:
        img = np.full((h, w), 5, np.uint8)
        cv2.circle(img, (bx + bw // 2, by + bh // 2), 4, int(min(255, v)), -1)
        vw.write(img)
    vw.release()


def test_measure_video_with_and_without_roi(tmp_path, capsys):
    x, true_pattern, _ = _record(240, header="short")
    video = tmp_path / "beacon.avi"
    _write_video(video, x)
    for extra in ([], ["--roi", "18,10,14,14"]):
        assert main(["spb", "measure", "--video", str(video), "--json", *extra]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["frames"] == 240
        assert abs(doc["spb_pattern"] - true_pattern) <= doc["uncertainty"]
        assert abs(doc["spb_count"] - true_pattern) <= doc["spb_count_uncertainty"]


def test_bad_input_is_one_line(tmp_path, capsys):
    f = tmp_path / "bad.txt"
    f.write_text("1\n2\nthree\n")
    assert main(["spb", "measure", "--samples", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.txt:3" in err[0]
    f.write_text("5\n" * 50)
    assert main(["spb", "measure", "--samples", str(f)]) == 2
    assert "constant" in capsys.readouterr().err
    assert main(["spb", "measure", "--video", str(tmp_path / "none.avi")]) == 2
    assert main(["spb", "measure", "--samples", str(f), "--roi", "1,2,3"]) == 2


def test_video_command_source_records_and_reads(tmp_path):
    from ringdot.device.spb_sources import VideoCommandSource, VideoSource
    from ringdot.errors import DeviceError, RingdotError

    x, _, _ = _record(90)
    video = tmp_path / "clip.avi"
    _write_video(video, x)
    direct = VideoSource(str(video))
    direct.start()
    expected = direct.read(90)
    direct.close()
    with VideoCommandSource(f"cp {video} {{out}} && test {{frames}} -eq 90") as src:
        got = src.read(90)
    assert np.array_equal(got, expected)
    with (
        VideoCommandSource("false {out}") as src,
        pytest.raises(DeviceError, match="video-cmd failed"),
    ):
        src.read(10)
    with pytest.raises(RingdotError, match=r"\{out\}"):
        VideoCommandSource("record-something")
