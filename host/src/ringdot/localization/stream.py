"""Live JSON lines: one record per line, flushed as soon as it is written, to standard output or a
file that grows while the run goes on (``ringdot run --out``, ``ringdot fleet record --out``).

This is the *streaming* writer; the batch commands keep the atomic writers of
:mod:`ringdot.formats` (temporary file renamed when complete). Rules:

* ``-`` is standard output (the stream the process had when the writer was made);
* the destination is checked when the writer is made (:func:`ringdot.fileio.check_output`), but
  opened only when the first line comes: a run that fails before its first frame leaves an
  existing file untouched and creates none;
* the first line replaces the file's contents (a new run is a new log); every later line is
  appended and flushed, so a reader (``tail -f``, a vehicle controller) sees each frame at once;
* a FIFO or character device is opened for writing and streamed into, never replaced;
* :meth:`LineStream.abort` keeps the lines already written (they were delivered live, and they are
  valid records); :meth:`LineStream.close` finishes the file (fsync for a regular file).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import IO, Any

from ringdot.fileio import check_output
from ringdot.formats.jsonl import dumps
from ringdot.localization.localizer import FrameResult


class LineStream:
    """JSON lines to ``path`` (``-``: standard output), each one flushed when written."""

    def __init__(self, path: str | os.PathLike, option: str | None = "--out") -> None:
        self.target = check_output(path, option)
        self.lines = 0
        self._stdout: IO[str] | None = sys.stdout if self.target.final is None else None
        self._fh: IO[str] | None = None

    @property
    def to_stdout(self) -> bool:
        return self.target.final is None

    def _open(self) -> IO[str]:
        if self._stdout is not None:
            return self._stdout
        assert self.target.final is not None
        if self.target.stream:  # a FIFO or device: no O_CREAT, no truncation of a device
            return os.fdopen(os.open(self.target.final, os.O_WRONLY), "w", encoding="utf-8")
        return open(self.target.final, "w", encoding="utf-8")

    def write(self, record: Any) -> None:
        if self._fh is None:
            self._fh = self._open()
        self._fh.write(dumps(record) + "\n")
        self._fh.flush()
        self.lines += 1

    def close(self) -> None:
        fh, self._fh = self._fh, None
        if fh is None or fh is self._stdout:
            return
        if not self.target.stream:
            os.fsync(fh.fileno())
        fh.close()

    def abort(self) -> None:
        """Stop writing; what was written stays (it was already delivered)."""
        fh, self._fh = self._fh, None
        if fh is not None and fh is not self._stdout:
            fh.close()


class PoseStreamSink:
    """A run's poses JSONL, streamed: ``record(result)`` per frame (default: the output pose)."""

    def __init__(
        self,
        path: str | os.PathLike,
        record: Callable[[FrameResult], dict[str, Any]] = FrameResult.record,
    ) -> None:
        self.record = record
        self.stream = LineStream(path)

    def write(self, result: FrameResult) -> None:
        self.stream.write(self.record(result))

    def close(self) -> None:
        self.stream.close()

    def abort(self) -> None:
        self.stream.abort()
