"""Samples files: one per-frame value (intensity or blob area) per line, optional ``# fps=...``
header."""

from __future__ import annotations

import math
import os

import numpy as np

from ringdot.errors import FormatError, RingdotError
from ringdot.protocol.trace import _atomic_write


def read_samples(path: str | os.PathLike) -> tuple[np.ndarray, float | None]:
    """Values (float64) and the fps from the header (None if absent). Blank lines are skipped."""
    src = str(path)
    values: list[float] = []
    fps: float | None = None
    with open(path) as f:
        for lineno, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                for tok in line[1:].split():
                    if tok.startswith("fps="):
                        try:
                            fps = float(tok[4:])
                            if not (fps > 0 and math.isfinite(fps)):
                                raise ValueError
                        except ValueError:
                            raise FormatError(
                                src, lineno, "fps must be a positive number"
                            ) from None
                continue
            try:
                v = float(line)
            except ValueError:
                raise FormatError(
                    src, lineno, f"expected one number per line, got {line[:40]!r}"
                ) from None
            if not math.isfinite(v):
                raise FormatError(src, lineno, f"expected a finite number, got {line[:40]!r}")
            values.append(v)
    return np.asarray(values, dtype=np.float64), fps


def write_samples(path: str | os.PathLike, values: np.ndarray, fps: float | None = None) -> None:
    """Write a samples file atomically (values with full float precision)."""
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise RingdotError("write_samples: values must be finite")
    lines = []
    if fps is not None:
        if not fps > 0:
            raise RingdotError(f"fps must be positive, got {fps!r}")
        lines.append(f"# fps={fps!r}" if not float(fps).is_integer() else f"# fps={int(fps)}")
    lines += [repr(float(v)) if not float(v).is_integer() else str(int(v)) for v in arr]
    _atomic_write(path, "\n".join(lines) + ("\n" if lines else ""))
