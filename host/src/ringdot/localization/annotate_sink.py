"""``ringdot run --annotate out.mkv``: every frame with its tracks drawn on it
(:mod:`ringdot.vision.annotate`), written to a video that gets its name when the run ends."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ringdot.localization.localizer import FrameResult
from ringdot.vision.annotate import AnnotatedVideoWriter


class AnnotatedVideoSink:
    """An :class:`~ringdot.localization.sinks.ImageSink`: the annotated frames of a run."""

    def __init__(self, path: str | Path, fps: float | None) -> None:
        self._video = AnnotatedVideoWriter(path, fps or 30.0)

    def write_image(self, result: FrameResult, image: np.ndarray) -> None:
        self._video.write(image, result.detections)

    def close(self) -> None:
        self._video.close()

    def abort(self) -> None:
        self._video.abort()
