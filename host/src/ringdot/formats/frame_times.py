"""Frame-time files of an image folder (``timestamps.txt`` or ``frames.csv`` next to the images):
one ``index,t`` pair per line (frame number, seconds), comma or whitespace separated.

Reader rules: blank lines, ``#`` lines and a header line starting with ``frame`` or ``index`` are
skipped; every other line starts with an integer index and a finite number of seconds (further
columns are ignored); an index may appear once; the text rules of :mod:`ringdot.formats._text`.
"""

from __future__ import annotations

import math
import os
import re

from ringdot.errors import FormatError
from ringdot.formats._text import iter_lines, show

MAX_LINE = 4096
_SPLIT = re.compile(r"[,\s]+")


def read_frame_times(path: str | os.PathLike) -> dict[int, float]:
    """frame index -> time (s)."""
    src = str(path)
    out: dict[int, float] = {}
    for lineno, line in iter_lines(path, MAX_LINE):
        s = line.strip()
        low = s.lower()
        if not s or s.startswith("#") or low.startswith("frame") or low.startswith("index"):
            continue
        parts = _SPLIT.split(s)
        try:
            if len(parts[0]) > 18:
                raise ValueError
            index, t = int(parts[0]), float(parts[1])
        except (ValueError, IndexError):
            raise FormatError(
                src, lineno, f"expected 'index,t' (frame number, seconds), got {show(s)}"
            ) from None
        if not math.isfinite(t):
            raise FormatError(src, lineno, f"expected a finite time in seconds, got {show(s)}")
        if index in out:
            raise FormatError(src, lineno, f"expected each frame index once ({index} repeats)")
        out[index] = t
    return out
