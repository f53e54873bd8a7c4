"""Lossless frame output of the renderer: raw grey or FFV1 video in Matroska (.mkv, :data:`CODECS`)
or a folder of PNG files, plus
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


CODECS = ("raw", "ffv1")
"""Video codecs of the renderer: ``raw`` grey (fourcc Y800 in Matroska, the default: decoding is a
copy, ≈ 0.6 ms per 1280×1024 frame against ≈ 25–40 ms for FFV1) or ``ffv1`` (lossless compressed,
level 3 with 16 slices so a multi-threaded decoder can split a frame; the options reach FFmpeg
through OpenCV's ``OPENCV_FFMPEG_WRITER_OPTIONS``)."""
_FOURCC = {"raw": "Y800", "ffv1": "FFV1"}
_WRITER_OPTIONS = {"ffv1": "level;3|slices;16|slicecrc;1"}


def _video_writer(path: str, codec: str, fps: float, width: int, height: int) -> cv2.VideoWriter:
    key = "OPENCV_FFMPEG_WRITER_OPTIONS"
    old = os.environ.get(key)
    if codec in _WRITER_OPTIONS:
        os.environ[key] = _WRITER_OPTIONS[codec]
    try:
        return cv2.VideoWriter(
            path, cv2.VideoWriter_fourcc(*_FOURCC[codec]), fps, (width, height), isColor=False
        )
    finally:
        if codec in _WRITER_OPTIONS:
            if old is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = old


@functools.lru_cache(maxsize=16)
def video_round_trips(width: int = 64, height: int = 48, codec: str = "raw") -> bool:
    """True when the installed OpenCV writes and reads back 8-bit grey video of this codec and
    frame size bit-exactly (odd sizes, for one, may come back cropped)."""
    rng = np.random.default_rng(7)
    frames = [rng.integers(0, 256, (height, width), dtype=np.uint8) for _ in range(2)]
    with tempfile.TemporaryDirectory(prefix="ringdot-video-") as tmp:
        path = os.path.join(tmp, "probe.mkv")
        writer = _video_writer(path, codec, 30.0, width, height)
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
    """Writes frames to ``path`` (``.mkv`` -> grey video of ``codec``, anything else -> PNG
    folder)."""

    def __init__(
        self,
        path: str | os.PathLike,
        width: int,
        height: int,
        fps: float,
        bit_depth: int = 8,
        codec: str = "raw",
    ) -> None:
        self.path = Path(path)
        self.count = 0
        self.fps = float(fps)
        self.times: list[tuple[int, float]] = []
        """(sensor frame index, exposure start s) of every frame written."""
        self.is_video = self.path.suffix.lower() in VIDEO_SUFFIXES
        if codec not in CODECS:
            raise RingdotError(f"video codec: expected one of {', '.join(CODECS)}, got {codec!r}")
        self.codec = codec
        name = "raw grey" if codec == "raw" else "FFV1"
        if self.is_video and bit_depth > 8:
            raise RingdotError(
                f"{self.path}: {name} video holds 8-bit frames; "
                f"write a PNG folder for bit depth {bit_depth}"
            )
        if self.is_video and not video_round_trips(int(width), int(height), codec):
            fallback = self.path.with_suffix("")
            sys.stderr.write(
                f"ringdot: warning: OpenCV cannot write {width}x{height} {name} video losslessly "
                f"here; writing PNG frames to {fallback}/\n"
            )
            self.path, self.is_video = fallback, False
        parent = self.path.parent if str(self.path.parent) else Path(".")
        if not parent.is_dir():
            raise RingdotError(f"{self.path}: directory {parent} does not exist")
        if self.is_video:
            self._tmp = temp_beside(self.path, ".mkv")
            self._writer = _video_writer(str(self._tmp), codec, float(fps), int(width), int(height))
            if not self._writer.isOpened():
                self._tmp.unlink(missing_ok=True)
                raise RingdotError(f"{self.path}: OpenCV cannot open a {name} video writer")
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
    codec: str = "raw",
) -> Path:
    """Render every frame of ``renderer`` into ``out`` (.mkv of ``codec``, or PNG folder) and the
    optional truth JSONL, with a progress bar on a terminal; returns the path written (PNG folder
    if the video codec is unavailable)."""
    sink = FrameSink(
        out,
        renderer.camera.width,
        renderer.camera.height,
        renderer.fps,
        renderer.settings.bit_depth,
        codec,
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
