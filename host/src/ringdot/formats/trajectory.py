"""Trajectory CSV: a header ``t,x,y,z,heading`` or ``t,x,y,z,heading,tilt_x,tilt_y``, then one row
per pose sample (seconds, metres, radians; conventions in :mod:`ringdot.sim.trajectory`).

Reader rules: ``#`` lines and blank lines are ignored; after the header every row has the header's
number of comma-separated finite numbers, with ``t`` strictly increasing; at least one row; the
text rules of :mod:`ringdot.formats._text` (UTF-8, no NUL bytes, bounded lines), streamed.
"""

from __future__ import annotations

import os

import numpy as np

from ringdot.fileio import write_text
from ringdot.formats._csv import read_table
from ringdot.sim.trajectory import Trajectory

COLUMNS = ("t", "x", "y", "z", "heading")
TILT_COLUMNS = ("tilt_x", "tilt_y")
MAX_LINE = 4096


def read_trajectory(path: str | os.PathLike) -> Trajectory:
    """Read a trajectory CSV (rules in the module doc)."""
    _, data = read_table(path, (COLUMNS, COLUMNS + TILT_COLUMNS), max_line=MAX_LINE)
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
