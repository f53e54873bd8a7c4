"""Atomic file output for every writer in the package.

A file is written to a temporary file beside its destination and renamed over it only when complete,
so a crash or an error never leaves a half-written file; the result gets the mode a plain ``open()``
would have given (0666 minus the umask), not ``mkstemp``'s 0600.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def temp_beside(path: str | os.PathLike, suffix: str = ".tmp") -> Path:
    """Create an empty temporary file in ``path``'s folder (same file system: rename is atomic)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def commit(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Give ``tmp`` (a file or a folder) the default mode and rename it over ``path``."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, (0o777 if os.path.isdir(tmp) else 0o666) & ~mask)
    os.replace(tmp, path)


def discard(tmp: str | os.PathLike) -> None:
    Path(tmp).unlink(missing_ok=True)


@contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path to write; it replaces ``path`` if the block succeeds, else it goes.

    ``suffix`` matters to writers that pick the format from the name (``.png``, ``.mkv``).
    """
    tmp = temp_beside(path, suffix)
    try:
        yield tmp
        commit(tmp, path)
    except BaseException:
        discard(tmp)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 120) -> None:
    """Save a matplotlib figure as PNG atomically."""
    with atomic_output(path, ".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
