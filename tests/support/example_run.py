"""The shipped example (examples/site.yaml, camera.yaml, trajectory.csv) rendered to a short video,
for the tests of ``ringdot run``'s live outputs."""

from __future__ import annotations

from pathlib import Path

from support.builds import ROOT
from support.cli import ringdot

EXAMPLES = ROOT / "examples"


def render_example(folder: Path, duration: float = 3.0) -> Path:
    """Render ``duration`` s of the example into ``folder``/video.mkv (+ truth.jsonl); the video."""
    video = folder / "video.mkv"
    res = ringdot(
        "sim", "render", "--site", str(EXAMPLES / "site.yaml"),
        "--camera", str(EXAMPLES / "camera.yaml"), "--trajectory", str(EXAMPLES / "trajectory.csv"),
        "--encoders", "--duration", str(duration), "--out", str(video),
        "--truth", str(folder / "truth.jsonl"),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    # "wrote N frames to PATH": a PNG folder where this OpenCV cannot write FFV1
    return Path(res.stdout.strip().splitlines()[-1].split(" to ", 1)[1])


def run_args(video: Path, *extra: str) -> list[str]:
    """``ringdot run`` arguments for the example video."""
    return [
        "run", "--video", str(video), "--camera-model", str(EXAMPLES / "camera.yaml"),
        "--site", str(EXAMPLES / "site.yaml"), *extra,
    ]  # fmt: skip
