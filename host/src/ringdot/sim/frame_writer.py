"""Lossless frame output of the renderer: FFV1 in Matroska (.mkv) or a folder of PNG files, plus
the ground-truth JSONL (:mod:`ringdot.formats.truth`). Every output is written under a temporary
name and renamed at the end, so an interrupted run never leaves a half-written file behind."""

from __future__ import annotations

import functools
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ringdot.errors import RingdotError
from ringdot.fileio import commit, temp_beside
from ringdot.formats.frame_times import FOLDER_TIMES, format_frame_times, video_times_path
from ringdot.formats.truth import TruthWriter
from ringdot.progress import bar

if TYPE_CHECKING:  # the renderer calls render_to (Renderer.render_to): no import at run time
    from ringdot.sim.render import Renderer

VIDEO_SUFFIXES = (".mkv",)


@functools.lru_cache(maxsize=8)
def ffv1_round_trips(width: int = 64, height: int = 48) -> bool:
    """True when the installed OpenCV writes and reads back 8-bit grey FFV1 video of this frame
    size bit-exactly (odd sizes, for one, come back cropped)."""
    rng = np.random.default_rng(7)
    frames = [rng.integers(0, 256, (height, width), dtype=np.uint8) for _ in range(2)]
    with tempfile.TemporaryDirectory(prefix="ringdot-ffv1-") as tmp:
        path = os.path.join(tmp, "probe.mkv")
        writer = cv2.VideoWriter(
            path, cv2.VideoWriter_fourcc(*"FFV1"), 30.0, (width, height), isColor=False
        )
        if not writer.isOpened():
            return False
        for f in frames:
            writer.write(f)
        writer.release()
        got = read_video(path)
    return len(got) == len(frames) and all(
        a.shape == b.shape and np.array_equal(a, b) for a, b in zip(got, frames, strict=True)
    )


def read_video(path: str | os.PathLike) -> list[np.ndarray]:
    """All frames of a video file as 2-D uint8 arrays (grey), without colour conversion."""
    cap = cv2.VideoCapture(str(path))
    cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    frames = []
    try:
        while True:
            ok, img = cap.read()
            if not ok:
                break
            frames.append(img if img.ndim == 2 else img[..., 0])
    finally:
        cap.release()
    return frames


def read_png_folder(path: str | os.PathLike) -> list[np.ndarray]:
    """All ``frame_*.png`` images of a folder in name order (8 or 16 bit, unchanged)."""
    return [
        cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in sorted(Path(path).glob("frame_*.png"))
    ]


class FrameSink:
    """Writes frames to ``path`` (``.mkv`` -> FFV1 video, anything else -> PNG folder)."""

    def __init__(
        self, path: str | os.PathLike, width: int, height: int, fps: float, bit_depth: int = 8
    ) -> None:
        self.path = Path(path)
        self.count = 0
        self.fps = float(fps)
        self.times: list[tuple[int, float]] = []
        """(sensor frame index, exposure start s) of every frame written."""
        self.is_video = self.path.suffix.lower() in VIDEO_SUFFIXES
        if self.is_video and bit_depth > 8:
            raise RingdotError(
                f"{self.path}: FFV1 output holds 8-bit frames; "
                f"write a PNG folder for bit depth {bit_depth}"
            )
        if self.is_video and not ffv1_round_trips(int(width), int(height)):
            fallback = self.path.with_suffix("")
            sys.stderr.write(
                f"ringdot: warning: OpenCV cannot write {width}x{height} FFV1 video losslessly "
                f"here; writing PNG frames to {fallback}/\n"
            )
            self.path, self.is_video = fallback, False
        parent = self.path.parent if str(self.path.parent) else Path(".")
        if not parent.is_dir():
            raise RingdotError(f"{self.path}: directory {parent} does not exist")
        if self.is_video:
            self._tmp = temp_beside(self.path, ".mkv")
            self._writer = cv2.VideoWriter(
                str(self._tmp),
                cv2.VideoWriter_fourcc(*"FFV1"),
                float(fps),
                (int(width), int(height)),
                isColor=False,
            )
            if not self._writer.isOpened():
                self._tmp.unlink(missing_ok=True)
                raise RingdotError(f"{self.path}: OpenCV cannot open an FFV1 writer")
        else:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise RingdotError(f"{self.path}: expected a new or empty folder for PNG frames")
            self._tmp = Path(tempfile.mkdtemp(prefix=f".{self.path.name}-", dir=parent))

    def write(self, image: np.ndarray, index: int | None = None, t: float | None = None) -> None:
        """Append a frame: ``index`` the sensor frame number (default: frames written so far),
        ``t`` its exposure start in s (default: index / fps)."""
        index = self.count if index is None else int(index)
        t = index / self.fps if t is None else float(t)
        if self.times and index <= self.times[-1][0]:
            raise RingdotError(f"{self.path}: frame index {index} after {self.times[-1][0]}")
        if self.is_video:
            self._writer.write(np.ascontiguousarray(image, dtype=np.uint8))
        else:
            if not cv2.imwrite(str(self._tmp / f"frame_{index:06d}.png"), image):
                raise RingdotError(f"{self.path}: cannot write PNG frame {index}")
        self.times.append((index, t))
        self.count += 1

    @property
    def times_path(self) -> Path:
        """Where the frame times go: inside the PNG folder, or beside the video."""
        return self.path / FOLDER_TIMES if not self.is_video else video_times_path(self.path)

    def close(self) -> Path:
        """Finish and move the output (and its frame times) into place; returns the final path."""
        text = format_frame_times(self.times)
        if self.is_video:
            self._writer.release()
            times_tmp = temp_beside(self.times_path, ".txt")
            times_tmp.write_text(text, encoding="utf-8")
            commit(self._tmp, self.path)
            commit(times_tmp, self.times_path)
            return self.path
        (self._tmp / FOLDER_TIMES).write_text(text, encoding="utf-8")
        if self.path.exists():
            self.path.rmdir()
        commit(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the partial output."""
        if self.is_video:
            self._writer.release()
            self._tmp.unlink(missing_ok=True)
        else:
            shutil.rmtree(self._tmp, ignore_errors=True)


def render_to(
    renderer: Renderer,
    out: str | os.PathLike,
    truth_path: str | os.PathLike | None = None,
    progress_bar: bool = True,
) -> Path:
    """Render every frame of ``renderer`` into ``out`` (.mkv or PNG folder) and the optional truth
    JSONL, with a progress bar on a terminal; returns the path written (PNG folder if FFV1
    is unavailable)."""
    sink = FrameSink(
        out,
        renderer.camera.width,
        renderer.camera.height,
        renderer.fps,
        renderer.settings.bit_depth,
    )
    truth = TruthWriter(truth_path) if truth_path else None
    progress = bar(len(renderer), "render", unit="frames") if progress_bar else None
    try:
        for image, frame_truth in renderer.frames_with_truth():
            sink.write(image, frame_truth.frame, frame_truth.t)
            if truth is not None:
                truth.write(frame_truth)
            if progress is not None:
                progress.update(1)
    except BaseException:
        sink.abort()
        if truth is not None:
            truth.abort()
        raise
    finally:
        if progress is not None:
            progress.close()
    path = sink.close()
    if truth is not None:
        truth.close()
    return path
