"""Numeric CSV tables with a header line, the rules the trajectory and IMU CSV readers share.

``#`` lines and blank lines are ignored; the first other line is the header, one of the reader's
layouts (spaces around names allowed); after it every row has the header's number of
comma-separated finite numbers, the first column (``t``) strictly increasing; at least one row;
the text rules of :mod:`ringdot.formats._text`, streamed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from ringdot.errors import FormatError
from ringdot.formats._text import finite_number, iter_lines, show

#: a per-row rule of one reader: (header, values) -> an "expected ..." message, or None
RowCheck = Callable[[tuple[str, ...], list[float]], "str | None"]


def read_table(
    path: str | os.PathLike,
    layouts: Sequence[tuple[str, ...]],
    *,
    max_line: int,
    max_rows: int | None = None,
    row_check: RowCheck | None = None,
    row_name: str = "row",
) -> tuple[tuple[str, ...], np.ndarray]:
    """The header (one of ``layouts``) and the rows as an (N, columns) float array."""
    src = str(path)
    header: tuple[str, ...] | None = None
    rows: list[list[float]] = []
    for lineno, line in iter_lines(path, max_line):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = tuple(cells)
            if header not in layouts:
                names = " or ".join(",".join(layout) for layout in layouts)
                raise FormatError(src, lineno, f"expected the header {names}, got {show(s)}")
            continue
        if len(cells) != len(header):
            raise FormatError(
                src, lineno, f"expected {len(header)} comma-separated values, got {len(cells)}"
            )
        vals: list[float] = []
        for name, cell in zip(header, cells, strict=True):
            val = finite_number(cell)
            if val is None:
                raise FormatError(
                    src, lineno, f"{name}: expected a finite number, got {show(cell)}"
                )
            vals.append(val)
        if rows and vals[0] <= rows[-1][0]:
            raise FormatError(
                src, lineno, f"{header[0]}: expected more than the previous row's {rows[-1][0]:g}"
            )
        problem = row_check(header, vals) if row_check is not None else None
        if problem is not None:
            raise FormatError(src, lineno, problem)
        if max_rows is not None and len(rows) >= max_rows:
            raise FormatError(src, lineno, f"expected at most {max_rows} {row_name}s")
        rows.append(vals)
    if header is None or not rows:
        raise FormatError(src, None, f"expected a header line and at least one {row_name}")
    return header, np.array(rows, dtype=float)
