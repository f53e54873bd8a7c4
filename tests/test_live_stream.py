"""``ringdot run`` live outputs on files and standard output: poses stream out one line per frame
while the run is going (stdout and a growing file), Ctrl-C ends the run with the poses so far, and
the annotated video is written; the MCAP recording is in tests/test_live_mcap.py."""

from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import time

import pytest
from support.builds import ROOT
from support.cli import PYTHON_BIN, ringdot
from support.example_run import render_example, run_args


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("live")
    return folder, render_example(folder)


@pytest.fixture(scope="module")
def long_video(example):
    """An image folder cycling through the example's frames 40 times (a run of many seconds)."""
    import cv2

    folder, video = example
    frames = folder / "frames"
    if not frames.exists():
        frames.mkdir()
        cap = cv2.VideoCapture(str(video)) if video.is_file() else None
        images = []
        if cap is not None:
            while True:
                ok, img = cap.read()
                if not ok:
                    break
                images.append(img)
            cap.release()
        else:
            images = [cv2.imread(str(p)) for p in sorted(video.glob("*.png"))]
        first = frames / "src"
        first.mkdir()
        for k, img in enumerate(images):
            cv2.imwrite(str(first / f"{k:05d}.png"), img)
        for n in range(40 * len(images)):
            (frames / f"frame_{n:06d}.png").symlink_to(first / f"{n % len(images):05d}.png")
    return frames


def _readline(proc: subprocess.Popen, timeout: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        assert sel.select(timeout), f"no line within {timeout} s"
        return proc.stdout.readline()
    finally:
        sel.unregister(proc.stdout)


def _start(*args: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # ringdot flushes
    return subprocess.Popen(
        [str(PYTHON_BIN / "ringdot"), *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_out_dash_streams_poses_while_the_run_goes_on(long_video):
    proc = _start(*run_args(long_video, "--out", "-", "--fps", "30"))
    try:
        first = json.loads(_readline(proc, 60))
        assert proc.poll() is None, "the run ended before its first pose was read"
        assert first["frame"] == 0 and "heading" in first and "covariance" in first
        second = json.loads(_readline(proc, 10))
        assert second["frame"] == 1
        proc.send_signal(signal.SIGINT)  # a live run ends with Ctrl-C: normal end, summary
        rest, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    lines = [json.loads(x) for x in rest.splitlines()]
    assert [r["frame"] for r in lines] == list(range(2, 2 + len(lines)))
    summary = next(x for x in err.splitlines() if " frames located " in x)
    assert f"/{2 + len(lines)} frames located" in summary and summary.endswith("-> -")


def test_out_file_grows_while_the_run_goes_on(long_video, tmp_path):
    out = tmp_path / "poses.jsonl"
    out.write_text("old contents\n")
    proc = _start(*run_args(long_video, "--out", str(out), "--fps", "30", "--json"))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            text = out.read_text()
            if text.count("\n") >= 3 and not text.startswith("old"):
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before the file was read"
        lines = out.read_text().splitlines()
        assert json.loads(lines[0])["frame"] == 0 and len(lines) >= 3
        proc.send_signal(signal.SIGINT)
        stdout, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    summary = json.loads(stdout)
    assert summary["interrupted"] is True
    assert len(out.read_text().splitlines()) == summary["frames"]


def test_out_dash_json_summary_goes_to_stderr(example):
    _, video = example
    res = subprocess.run(
        [str(PYTHON_BIN / "ringdot"), *run_args(video, "--out", "-", "--max-frames", "12", "--json")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    poses = [json.loads(x) for x in res.stdout.splitlines()]
    assert [p["frame"] for p in poses] == list(range(12))
    assert json.loads(res.stderr.strip().splitlines()[-1])["frames"] == 12


def test_a_run_failing_before_its_first_frame_leaves_an_existing_out_file(example, tmp_path):
    _, video = example
    out = tmp_path / "p.jsonl"
    out.write_text("kept\n")
    res = ringdot(*run_args(tmp_path / "missing.mkv", "--out", str(out)))
    assert res.returncode == 2 and "missing.mkv" in res.stderr
    assert out.read_text() == "kept\n"


def test_out_cannot_share_a_destination(example, tmp_path):
    _, video = example
    out = tmp_path / "p.jsonl"
    res = ringdot(*run_args(video, "--out", str(out), "--bearings", str(out)))
    assert res.returncode == 2 and "same destination" in res.stderr
    res = ringdot(*run_args(video, "--out", "-", "--detections", "-"))
    assert res.returncode == 2 and "same destination" in res.stderr
    res = ringdot(*run_args(video))
    assert res.returncode == 2 and "--out, --mqtt or --mcap" in res.stderr


def test_annotate_writes_a_video_of_every_frame(example, tmp_path):
    import cv2

    _, video = example
    ann = tmp_path / "ann.mkv"
    res = ringdot(*run_args(video, "--out", str(tmp_path / "p.jsonl"), "--max-frames", "20",
                            "--annotate", str(ann)))  # fmt: skip
    assert res.returncode == 0, res.stderr
    cap = cv2.VideoCapture(str(ann))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 20
