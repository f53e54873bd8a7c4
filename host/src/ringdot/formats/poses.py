"""Poses JSONL (DESIGN.md): ``{frame, t, x, y, z?, heading, method, inliers: [ids], outliers: [ids],
residual_rms}`` per frame, ``null`` where a pose cannot be had (then ``reason`` says why); the
objects come from :meth:`ringdot.position.pose.Pose.to_record`.

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl`, then per line: ``frame`` an
integer or null; ``t, x, y, z, heading, residual_rms`` numbers or null (``z`` may be absent);
``method`` and ``reason`` strings or null; ``inliers`` and ``outliers`` lists of beacon ids
(integers) or light names (strings). Optional: ``solution`` ("level", "full-attitude" or
"level-fallback: <reason>") a string or null; ``tilt`` [tilt_x, tilt_y] (radians) or null;
``covariance`` null or ``{axes: [names], matrix: [[numbers]]}`` with a square matrix over the axes
(x, y, heading and, with a tilt, tilt_x, tilt_y). The records are returned as validated dicts.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

from ringdot.errors import FormatError
from ringdot.formats._text import show
from ringdot.formats.jsonl import iter_jsonl, write_jsonl

_NUMBERS = ("t", "x", "y", "z", "heading", "residual_rms")
_REQUIRED = ("frame", "t", "x", "y", "heading", "method", "inliers", "outliers", "residual_rms")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_pose_record(rec: Any, src: str, line: int) -> dict[str, Any]:
    """Validate one poses object (rules in the module doc)."""

    def fail(what: str) -> FormatError:
        return FormatError(src, line, what)

    if not isinstance(rec, dict):
        raise fail(f"expected an object {{frame, t, x, y, heading, ...}}, got {show(rec)}")
    for key in _REQUIRED:
        if key not in rec:
            raise fail(f"expected the field '{key}'")
    frame = rec["frame"]
    if frame is not None and (isinstance(frame, bool) or not isinstance(frame, int)):
        raise fail(f"frame: expected an integer or null, got {show(frame)}")
    for key in _NUMBERS:
        if rec.get(key) is not None and not _is_num(rec[key]):
            raise fail(f"{key}: expected a number or null, got {show(rec[key])}")
    for key in ("method", "reason", "solution"):
        if rec.get(key) is not None and not isinstance(rec[key], str):
            raise fail(f"{key}: expected a string or null, got {show(rec[key])}")
    for key in ("inliers", "outliers"):
        ids = rec[key]
        if not isinstance(ids, list) or not all(
            isinstance(i, (int, str)) and not isinstance(i, bool) for i in ids
        ):
            raise fail(f"{key}: expected a list of beacon ids, got {show(ids)}")
    tilt = rec.get("tilt")
    if tilt is not None and not (
        isinstance(tilt, list) and len(tilt) == 2 and all(_is_num(v) for v in tilt)
    ):
        raise fail(f"tilt: expected [tilt_x, tilt_y] or null, got {show(tilt)}")
    cov = rec.get("covariance")
    if cov is not None:
        axes = cov.get("axes") if isinstance(cov, dict) else None
        matrix = cov.get("matrix") if isinstance(cov, dict) else None
        if not (
            isinstance(axes, list)
            and all(isinstance(a, str) for a in axes)
            and isinstance(matrix, list)
            and len(matrix) == len(axes)
            and all(
                isinstance(row, list) and len(row) == len(axes) and all(_is_num(v) for v in row)
                for row in matrix
            )
        ):
            raise fail(
                "covariance: expected {axes: [names], matrix: [[numbers]]} (square, one row"
                f" per axis) or null, got {show(cov)}"
            )
    return rec


def read_poses(path: str | os.PathLike) -> list[dict[str, Any]]:
    src = str(path)
    return [parse_pose_record(rec, src, line) for line, rec in iter_jsonl(path)]


def write_poses(path: str | os.PathLike, records: Iterable[dict[str, Any]]) -> None:
    """Write pose records atomically; NaN becomes null."""
    write_jsonl(path, records)
