"""Trajectory CSV: a header ``t,x,y,z,heading`` or ``t,x,y,z,heading,tilt_x,tilt_y``, then one row
per pose sample (seconds, metres, radians; conventions in :mod:`ringdot.sim.trajectory`).

Reader rules: ``#`` lines and blank lines are ignored; after the header every row has the header's
number of comma-separated finite numbers, with ``t`` strictly increasing; at least one row; the
text rules of :mod:`ringdot.formats._text` (UTF-8, no NUL bytes, bounded lines), streamed.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ringdot.errors import FormatError
from ringdot.fileio import write_text
from ringdot.formats._text import iter_lines, show
from ringdot.sim.trajectory import Trajectory

COLUMNS = ("t", "x", "y", "z", "heading")
TILT_COLUMNS = ("tilt_x", "tilt_y")
MAX_LINE = 4096


def _number(text: str) -> float | None:
    try:
        val = float(text)
    except ValueError:
        return None
    return val if math.isfinite(val) else None


def read_trajectory(path: str | os.PathLike) -> Trajectory:
    """Read a trajectory CSV (rules in the module doc)."""
    src = str(path)
    header: tuple[str, ...] | None = None
    rows: list[list[float]] = []
    for lineno, line in iter_lines(path, MAX_LINE):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = tuple(cells)
            if header not in (COLUMNS, COLUMNS + TILT_COLUMNS):
                raise FormatError(
                    src,
                    lineno,
                    "expected the header t,x,y,z,heading or t,x,y,z,heading,tilt_x,tilt_y, "
                    f"got {show(s)}",
                )
            continue
        if len(cells) != len(header):
            raise FormatError(
                src, lineno, f"expected {len(header)} comma-separated values, got {len(cells)}"
            )
        vals = [_number(c) for c in cells]
        for name, cell, val in zip(header, cells, vals, strict=True):
            if val is None:
                raise FormatError(
                    src, lineno, f"{name}: expected a finite number, got {show(cell)}"
                )
        if rows and vals[0] <= rows[-1][0]:
            raise FormatError(
                src, lineno, f"t: expected more than the previous row's {rows[-1][0]:g}"
            )
        rows.append(vals)  # type: ignore[arg-type]
    if header is None or not rows:
        raise FormatError(src, None, "expected a header line and at least one row")
    data = np.array(rows)
    return Trajectory(
        t=data[:, 0].copy(),
        xyz=data[:, 1:4].copy(),
        heading=data[:, 4].copy(),
        tilt=data[:, 5:7].copy() if data.shape[1] == 7 else None,
    )


def write_trajectory(traj: Trajectory, path: str | os.PathLike) -> None:
    """Write a trajectory CSV atomically."""
    cols = COLUMNS + (TILT_COLUMNS if traj.tilt is not None else ())
    data = np.column_stack(
        [traj.t, traj.xyz, traj.heading] + ([traj.tilt] if traj.tilt is not None else [])
    )
    lines = [",".join(cols)] + [",".join(f"{v:.9g}" for v in row) for row in data]
    write_text(path, "\n".join(lines) + "\n")
