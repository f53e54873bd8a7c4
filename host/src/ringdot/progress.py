"""Feedback for long steps: a progress bar on a terminal, periodic one-line status in a log.

On a terminal (stderr is a tty) a step shows a tqdm bar. Anywhere else (a log file, CI, a pipe) a
bar would be noise, but silence for a minute looks like a hang; so a step that is still running
after :data:`FIRST_S` seconds writes one line ``ringdot: <step>: 120/300 frames (40%), 12 s`` to
stderr, then one every :data:`EVERY_S` seconds, and a closing line when it ends. Steps shorter than
:data:`FIRST_S` stay silent. ``RINGDOT_STATUS_EVERY`` (seconds) overrides the period (the first line
then comes after ``min(FIRST_S, period)``).

::

    with bar(total=len(frames), desc="render", unit="frames") as p:
        for f in frames:
            ...
            p.update(1)

    with status("build the lookup table"):      # a step without a count
        ...
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

from tqdm import tqdm

T = TypeVar("T")

FIRST_S = 2.0
EVERY_S = 10.0
TICK_S = 0.5  # terminal bars are redrawn this often, so a step without a count shows its time


def enabled() -> bool:
    """True when stderr is an interactive terminal."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _periods() -> tuple[float, float]:
    text = os.environ.get("RINGDOT_STATUS_EVERY")
    try:
        every = float(text) if text else EVERY_S
    except ValueError:
        every = EVERY_S
    every = every if every > 0 else EVERY_S
    return min(FIRST_S, every), every


class Progress:
    """One step's progress: ``update(n)``, ``close()``; ``n`` is the count so far."""

    def __init__(self, total: int | None = None, desc: str = "", unit: str = "it") -> None:
        self.total = total
        self.desc = desc or "working"
        self.unit = unit
        self.n = 0
        self._start = time.monotonic()
        self._lines = 0
        self._bar: tqdm | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if enabled():
            self._bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)
            target = self._tick  # keeps the elapsed time moving while nothing is counted
        else:
            target = self._report
        self._thread = threading.Thread(target=target, name="ringdot-status", daemon=True)
        self._thread.start()

    def _line(self, what: str) -> None:
        sys.stderr.write(f"ringdot: {self.desc}: {what}\n")
        sys.stderr.flush()
        self._lines += 1

    def _count(self) -> str:
        if self.total:
            return f"{self.n}/{self.total} {self.unit} ({100 * self.n / self.total:.0f}%)"
        return f"{self.n} {self.unit}" if self.n else "running"

    def _report(self) -> None:
        first, every = _periods()
        wait = first
        while not self._stop.wait(wait):
            self._line(f"{self._count()}, {time.monotonic() - self._start:.0f} s")
            wait = every

    def _tick(self) -> None:
        while not self._stop.wait(TICK_S):
            bar = self._bar
            if bar is not None:
                bar.refresh()

    def update(self, n: int = 1) -> None:
        self.n += n
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._lines:  # the log said it was running: say that it ended
            self._line(f"done, {self._count()} in {time.monotonic() - self._start:.1f} s")
            self._lines = 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def bar(total: int | None, desc: str = "", unit: str = "it") -> Progress:
    """A step with a known (or unknown: None) number of items."""
    return Progress(total, desc, unit)


def status(desc: str) -> Progress:
    """A step without a count (a bar without total on a terminal, status lines in a log)."""
    return Progress(None, desc, "it")


def progress(
    iterable: Iterable[T], total: int | None = None, desc: str = "", unit: str = "it"
) -> Iterator[T]:
    """Iterate ``iterable`` with :func:`bar` feedback."""
    with Progress(total, desc, unit) as p:
        for item in iterable:
            yield item
            p.update(1)
