"""Frame reading in its own thread: a live camera keeps delivering while the pipeline works, and a
video file is decoded while the previous frame is processed.

The thread reads ``(image, position ms, position frames)`` right after each ``read()`` (the
backend's properties describe the frame just read) into a bounded queue; the consumer takes them in
order. A full queue blocks the reader, so a slow consumer makes a camera driver drop frames, which
the frame source then sees as gaps in the times, never as a silent skip.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from typing import Any

import cv2

_END = object()


def read_inline(cap: Any) -> Iterator[tuple[Any, float, float]]:
    """The same items as :class:`CaptureThread`, read in the caller's thread (a file on one core:
    a second thread would only add hand-overs)."""
    while True:
        ok, img = cap.read()
        if not ok:
            return
        yield img, cap.get(cv2.CAP_PROP_POS_MSEC), cap.get(cv2.CAP_PROP_POS_FRAMES)


class CaptureThread:
    """Reads ``cap`` (a ``cv2.VideoCapture``) in a daemon thread; iterate for the frames."""

    def __init__(self, cap: Any, depth: int = 8) -> None:
        self.cap = cap
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, int(depth)))
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="ringdot-capture", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                ok, img = self.cap.read()
                if not ok:
                    break
                item = (
                    img,
                    self.cap.get(cv2.CAP_PROP_POS_MSEC),
                    self.cap.get(cv2.CAP_PROP_POS_FRAMES),
                )
                while not self._stop.is_set():
                    try:
                        self._queue.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
        except BaseException as exc:  # handed to the consumer, raised there
            self.error = exc
        finally:
            self._put_end()

    def _put_end(self) -> None:
        while True:
            try:
                self._queue.put(_END, timeout=0.1)
                return
            except queue.Full:
                if self._stop.is_set():
                    return

    def __iter__(self) -> Iterator[tuple[Any, float, float]]:
        while True:
            item = self._queue.get()
            if item is _END:
                if self.error is not None:
                    raise self.error
                return
            yield item

    def stop(self) -> None:
        """Stop reading (the thread ends after its current ``read()``)."""
        self._stop.set()
        while True:  # unblock a reader waiting on a full queue
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        self._thread.join(timeout=2.0)
