"""Feedback and errors of the long and the failing steps, as a user sees them in a log (stderr is
not a terminal here):

- a run writes periodic one-line status (``RINGDOT_STATUS_EVERY`` shortens the period for the test;
  the other long steps use the same :mod:`ringdot.progress`, host/tests/test_progress.py);
- a truncated video warns with the frame where it stopped; a damaged file is one error line; no
  FFmpeg or OpenCV log line gets through;
- "0 frames located" names the check that failed: model/image size, no blobs, no IDs;
- ``flash`` on a port where no bootloader answers fails with one line within 5 s.
"""

from __future__ import annotations

import os
import random
import subprocess
import time

import pytest
from support.builds import HEX, ROOT, require_build
from support.cli import PYTHON_BIN, ringdot
from support.example_run import EXAMPLES, render_example, run_args


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("feedback")
    return folder, render_example(folder)


def _process(*args: str, every: str | None = None, timeout: float = 120):
    env = dict(os.environ)
    if every is not None:
        env["RINGDOT_STATUS_EVERY"] = every
    return subprocess.run(
        [str(PYTHON_BIN / "ringdot"), *args],
        cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=env,
    )  # fmt: skip


def test_a_run_in_a_log_writes_periodic_status(example, tmp_path):
    _, video = example
    res = _process(*run_args(video, "--out", str(tmp_path / "p.jsonl")), every="0.05")
    assert res.returncode == 0, res.stderr
    status = [x for x in res.stderr.splitlines() if x.startswith("ringdot: decode + locate: ")]
    assert status and "/90 frames (" in status[0]
    assert status[-1].startswith("ringdot: decode + locate: done, 90/90 frames (100%) in ")
    assert res.stdout.count("\n") == 1  # the summary is unchanged: stdout carries results only


def test_a_truncated_video_warns_where_it_stopped(example, tmp_path):
    folder, video = example
    if not video.is_file():
        pytest.skip("this OpenCV writes PNG folders, not a video file to truncate")
    cut = tmp_path / "cut.mkv"
    cut.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    res = _process(*run_args(cut, "--out", str(tmp_path / "p.jsonl")))
    assert res.returncode == 0, res.stderr
    warning = [x for x in res.stderr.splitlines() if x.startswith("ringdot: warning: ")]
    assert len(warning) == 1 and "cut.mkv: the video stops at frame " in warning[0]
    stopped = int(warning[0].split("stops at frame ")[1].split()[0])
    assert 0 < stopped < 90 and "of the 90 its container announces" in warning[0]
    assert len((tmp_path / "p.jsonl").read_text().splitlines()) == stopped
    assert res.stderr.count("\n") == len(warning)  # nothing from FFmpeg ([matroska @ ...])


def test_a_damaged_video_is_one_line(tmp_path):
    bad = tmp_path / "bad.mkv"
    noise = random.Random(1).randbytes(4000)
    bad.write_bytes(b"\x1a\x45\xdf\xa3" + noise)  # a Matroska magic, then noise
    res = _process(*run_args(bad, "--out", str(tmp_path / "p.jsonl")))
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith("ringdot: error: ") and "bad.mkv" in res.stderr


def test_no_pose_says_which_check_failed(example, tmp_path):
    _, video = example
    half = tmp_path / "camera.yaml"
    text = (EXAMPLES / "camera.yaml").read_text()  # the lens calibrated at half the resolution
    for old, new in (("width: 640", "width: 320"), ("height: 480", "height: 240"),
                     ("fx: 160.0", "fx: 80.0"), ("fy: 160.0", "fy: 80.0"),
                     ("cx: 319.5", "cx: 159.5"), ("cy: 239.5", "cy: 119.5")):  # fmt: skip
        text = text.replace(old, new)
    half.write_text(text)
    args = ["--out", str(tmp_path / "p.jsonl"), "--max-frames", "60"]
    res = ringdot("run", "--video", str(video), "--camera-model", str(half), "--site",
                  str(EXAMPLES / "site.yaml"), *args)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stderr == (
        "ringdot: warning: the frames are 640x480 pixels, the camera model is for 320x240\n"
    )
    assert "no frame located: model/image size mismatch: the frames are 640x480 pixels, the " \
        "camera model is for 320x240" in res.stdout  # fmt: skip

    res = ringdot(*run_args(video, *args, "--threshold", "254"))
    assert "no frame located: no blobs: no pixel brighter than the binarisation level " \
        "Q = 254 in any frame (the brightest was " in res.stdout  # fmt: skip

    other_ids = tmp_path / "site.yaml"
    text = (EXAMPLES / "site.yaml").read_text()
    for old, new in (("23", "300"), ("57", "301"), ("88", "302"), ("121", "303")):
        text = text.replace(f"id: {old},", f"id: {new},")
    other_ids.write_text(text.replace("150", "304").replace("199", "305"))
    res = ringdot("run", "--video", str(video), "--camera-model", str(EXAMPLES / "camera.yaml"),
                  "--site", str(other_ids), *args, "--json")  # fmt: skip
    import json

    summary = json.loads(res.stdout)
    assert summary["poses"] == 0 and summary["no_pose_reason"].startswith(
        "no IDs: blobs in 60 frames, but no beacon ID of the site was decoded"
    )


def test_flash_without_a_bootloader_fails_within_5_s():
    from ringdot.device.flash import flash_firmware
    from ringdot.errors import DeviceError

    require_build(HEX)
    master, slave = os.openpty()  # a serial port where nothing answers
    try:
        start = time.monotonic()
        with pytest.raises(DeviceError, match="no sync with the bootloader within 2 s"):
            flash_firmware(os.ttyname(slave), HEX)
        took = time.monotonic() - start
        res = _process("flash", "--port", os.ttyname(slave), "--firmware", str(HEX), timeout=60)
    finally:
        os.close(master)
        os.close(slave)
    assert took < 5.0, f"took {took:.1f} s"  # avrdude alone retries for about a minute
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith("ringdot: error: ") and "no sync with the bootloader" in res.stderr
