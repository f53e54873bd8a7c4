"""Samples files (docs/formats.md): one per-frame value (an intensity or a blob area) per line, an
optional ``# fps=F`` header.

Reader rules (the one reader of this contract; the SPB bench and ``protocol decode`` both use it):

* blank lines are skipped; lines starting with ``#`` are comments, in which a ``fps=F`` token sets
  the frame rate (a positive finite number);
* every other line is exactly one finite number (``1 2`` and ``nan`` are refused);
* at least one value is required (an empty file is refused);
* text rules of :mod:`ringdot.formats._text` (UTF-8, no NUL bytes, bounded line length).
"""

from __future__ import annotations

import math
import os

import numpy as np

from ringdot.errors import FormatError, RingdotError
from ringdot.fileio import write_text
from ringdot.formats._text import finite_number, iter_lines, show


def read_samples(path: str | os.PathLike) -> tuple[np.ndarray, float | None]:
    """Values (float64) and the fps from the header (None if absent)."""
    src = str(path)
    values: list[float] = []
    fps: float | None = None
    for lineno, raw in iter_lines(path):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            for tok in line[1:].split():
                if tok.startswith("fps="):
                    fps = finite_number(tok[4:])
                    if fps is None or not fps > 0:
                        raise FormatError(
                            src, lineno, f"expected fps= a positive number, got {show(tok[4:])}"
                        )
            continue
        try:
            val = float(line)
        except ValueError:
            raise FormatError(
                src, lineno, f"expected one number per line, got {show(line)}"
            ) from None
        if not math.isfinite(val):
            raise FormatError(src, lineno, f"expected a finite number, got {show(line)}")
        values.append(val)
    if not values:
        raise FormatError(src, None, "expected at least one sample value (one number per line)")
    return np.asarray(values, dtype=np.float64), fps


def _fmt(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 2**53 else repr(float(v))


def write_samples(
    path: str | os.PathLike,
    values: np.ndarray,
    fps: float | None = None,
    notes: dict[str, object] | None = None,
) -> None:
    """Write a samples file atomically (values with full float precision); ``notes`` become
    ``key=value`` tokens of the header comment (readers ignore every token but ``fps=``)."""
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise RingdotError("write_samples: expected at least one value, all finite")
    lines = []
    if fps is not None:
        if not (fps > 0 and math.isfinite(fps)):
            raise RingdotError(f"write_samples: expected a positive finite fps, got {fps!r}")
        lines.append(f"# fps={_fmt(fps)}")
    if notes:
        tokens = [f"{key}={val}" for key, val in notes.items()]
        if "fps" in notes or any(len(tok.split()) != 1 for tok in tokens):
            raise RingdotError("write_samples: expected notes without spaces (and fps= apart)")
        lines.append("# " + " ".join(tokens))
    lines += [_fmt(v) for v in arr.tolist()]
    write_text(path, "\n".join(lines) + "\n")
