"""Annotated video: each frame with its tracks (circle, track number, ID) drawn on it.

Written losslessly (FFV1 in Matroska) when the OpenCV build has it, else MJPG; to a temporary file
renamed on :meth:`AnnotatedVideoWriter.close`, so an interrupted run leaves no half-written video
under the final name.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ringdot.errors import RingdotError
from ringdot.fileio import commit, temp_beside
from ringdot.vision.detections import FrameDetections


def draw_annotations(image: np.ndarray, fd: FrameDetections) -> np.ndarray:
    """A BGR uint8 copy of ``image`` with the tracks of ``fd`` drawn on it."""
    img = image
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(1.0, float(img.max())))
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img.copy()
    for r in fd.tracks:
        if not np.isfinite(r.u) or not np.isfinite(r.v):
            continue
        c = (int(round(r.u)), int(round(r.v)))
        radius = max(4, int(np.sqrt(max(r.area, 1.0) / np.pi)) + 4)
        if r.id is None:
            color = (0, 200, 255)
        elif r.confirmed:
            color = (0, 255, 0)
        else:
            color = (255, 200, 0)
        cv2.circle(out, c, radius, color, 1 if r.visible else 1, cv2.LINE_AA)
        label = f"t{r.track}" + ("" if r.id is None else f" id{r.id}")
        cv2.putText(
            out,
            label,
            (c[0] + radius + 2, c[1] - 2),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            color,
            1,
            cv2.LINE_AA,
        )
    cv2.putText(
        out,
        f"frame {fd.frame}",
        (5, 15),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.45,
        (200, 200, 200),
        1,
        cv2.LINE_AA,
    )
    return out


class AnnotatedVideoWriter:
    """Collects annotated frames into a video file (size taken from the first frame)."""

    def __init__(self, path: str | Path, fps: float) -> None:
        self.path = Path(path)
        self.fps = float(fps) if fps and fps > 0 else 30.0
        self._writer: cv2.VideoWriter | None = None
        directory = self.path.parent if str(self.path.parent) else Path(".")
        directory.mkdir(parents=True, exist_ok=True)
        self._tmp = temp_beside(self.path, self.path.suffix or ".mkv")

    def _open(self, shape: tuple[int, int]) -> cv2.VideoWriter:
        h, w = shape
        for code in ("FFV1", "MJPG"):
            wr = cv2.VideoWriter(
                str(self._tmp), cv2.VideoWriter_fourcc(*code), self.fps, (w, h), True
            )
            if wr.isOpened():
                return wr
        raise RingdotError(
            f"{self.path}: OpenCV cannot write a video here (no FFV1 or MJPG encoder)"
        )

    def write(self, image: np.ndarray, fd: FrameDetections) -> None:
        out = draw_annotations(image, fd)
        if self._writer is None:
            self._writer = self._open(out.shape[:2])
        self._writer.write(out)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            commit(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        self._tmp.unlink(missing_ok=True)
