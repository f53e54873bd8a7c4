"""Progress bars that show on a terminal and stay quiet in pipes and CI logs."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def enabled() -> bool:
    """True when stderr is an interactive terminal."""
    return sys.stderr.isatty()


def progress(iterable: Iterable[T], total: int | None = None, desc: str = "") -> Iterator[T]:
    """Wrap ``iterable`` in a tqdm bar on a terminal; pass it through unchanged otherwise."""
    if not enabled():
        yield from iterable
        return
    yield from tqdm(iterable, total=total, desc=desc, leave=False, file=sys.stderr)


def bar(total: int | None, desc: str = "") -> tqdm:
    """A manual bar (``.update(n)``, ``.close()``); disabled off a terminal."""
    return tqdm(total=total, desc=desc, leave=False, file=sys.stderr, disable=not enabled())
