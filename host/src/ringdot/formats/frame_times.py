"""Frame-time files: one ``index,t`` pair per line (frame number, seconds), comma or whitespace
separated — ``timestamps.txt`` (or ``frames.csv``) inside an image folder, and the sidecar
``NAME.timestamps.txt`` beside a video ``NAME.mkv`` (:func:`video_times_path`), because OpenCV's
video writer cannot store a time per frame. The renderer writes them (:func:`format_frame_times`),
so a dropped frame shows as a gap in the indices and the times are the true exposure starts.

Reader rules: blank lines, ``#`` lines and a header line starting with ``frame`` or ``index`` are
skipped; every other line starts with an integer index and a finite number of seconds (further
columns are ignored); an index may appear once; the text rules of :mod:`ringdot.formats._text`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from ringdot.errors import FormatError
from ringdot.formats._text import iter_lines, show

MAX_LINE = 4096
FOLDER_TIMES = "timestamps.txt"
"""The frame-time file inside an image folder."""


def video_times_path(video: str | os.PathLike) -> Path:
    """The frame-time sidecar of a video: ``NAME.timestamps.txt`` beside ``NAME.ext``."""
    p = Path(video)
    return p.with_name(p.stem + ".timestamps.txt")


def format_frame_times(rows) -> str:
    """The text of a frame-time file for ``(index, t)`` rows (t in seconds, 9 decimals: ns)."""
    lines = ["index,t_s"] + [f"{int(i)},{float(t):.9f}" for i, t in rows]
    return "\n".join(lines) + "\n"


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
