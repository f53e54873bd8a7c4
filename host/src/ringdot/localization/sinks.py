"""Where per-frame results go while a run is going: the :class:`PoseSink` and :class:`ImageSink`
protocols and the atomic file sinks (poses, bearings and detections JSONL). The live sinks of
``ringdot run`` have a module each: :mod:`.stream`, :mod:`.mqtt_sink`, :mod:`.mcap_sink`,
:mod:`.annotate_sink`.

:func:`ringdot.localization.run.run_video` hands every :class:`FrameResult` to each sink as soon as
it is computed, calls :meth:`PoseSink.close` after the last frame of a run that produced frames and
:meth:`PoseSink.abort` otherwise. The file sinks stream into a temporary file beside their
destination and give it its name only on ``close``, so a failed or empty run leaves no partial file
(the writers of :mod:`ringdot.formats`); they open it at construction, so a destination that
cannot be written fails before the first frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ringdot.formats.detections import DetectionsWriter
from ringdot.formats.jsonl import JsonlWriter
from ringdot.localization.localizer import FrameResult


class PoseSink(Protocol):
    """Receives a run's frame results one by one."""

    def write(self, result: FrameResult) -> None: ...

    def close(self) -> None:
        """The run ended normally: finish the output."""

    def abort(self) -> None:
        """The run failed or produced nothing: discard the output."""


@runtime_checkable
class ImageSink(Protocol):
    """A sink that also needs the frame's image (annotated video, images in a recording):
    :func:`~ringdot.localization.run.run_video` calls :meth:`write_image` instead of ``write``."""

    def write_image(self, result: FrameResult, image: np.ndarray) -> None: ...

    def close(self) -> None: ...

    def abort(self) -> None: ...


class JsonlFileSink:
    """One JSON object per frame (``record(result)``) into ``path``, atomically on close."""

    def __init__(self, path: str | Path, record: Callable[[FrameResult], dict[str, Any]]) -> None:
        self.record = record
        self._writer = JsonlWriter(path)

    def write(self, result: FrameResult) -> None:
        self._writer.write(self.record(result))

    def close(self) -> None:
        self._writer.close()

    def abort(self) -> None:
        self._writer.abort()


def poses_file(path: str | Path) -> JsonlFileSink:
    """Poses JSONL (docs/formats.md) of the output poses."""
    return JsonlFileSink(path, FrameResult.record)


def bearings_file(path: str | Path) -> JsonlFileSink:
    """Bearings JSONL (docs/formats.md) of the observations handed to the position solver."""
    return JsonlFileSink(path, FrameResult.bearings_record)


class DetectionsFileSink:
    """Detections JSONL (docs/formats.md) of every frame's tracks."""

    def __init__(self, path: str | Path) -> None:
        self._writer = DetectionsWriter(path)

    def write(self, result: FrameResult) -> None:
        self._writer.write(result.detections)

    def close(self) -> None:
        self._writer.close()

    def abort(self) -> None:
        self._writer.abort()


class ResultList(list):
    """Keeps every frame result in memory (for a run that is evaluated afterwards)."""

    def write(self, result: FrameResult) -> None:
        self.append(result)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


def open_sinks(openers: Sequence[Callable[[], PoseSink]]) -> list[PoseSink]:
    """Open every sink or none: when one cannot be opened, those already open are aborted."""
    sinks: list[PoseSink] = []
    try:
        for opener in openers:
            sinks.append(opener())
    except BaseException:
        for sink in sinks:
            sink.abort()
        raise
    return sinks
