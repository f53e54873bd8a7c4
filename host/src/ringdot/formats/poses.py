"""Poses JSONL (docs/formats.md), one object per frame as
:meth:`~ringdot.position.pose.Pose.to_record` makes it::

    {frame, t, x, y, z, heading, method, solution, tilt, covariance, inliers, outliers,
     residual_rms, reason?}

- ``x, y, z`` metres in the site frame, ``heading`` radians (the camera x axis from the world x
  axis, counter-clockwise seen from above, [-pi, pi)); ``null`` where a pose cannot be had, and
  then ``reason`` says why;
- ``method``: the level method (``rbl``, ``pnp-ransac``, ``hial``, ``lookup``, ``mex``, ``pnp``),
  ``+filter`` when the pose filter produced the pose;
- ``solution``: ``"full-attitude"`` (position, heading and camera tilt solved together from the
  rays), ``"level"`` (the level method's pose of a level or gravity-levelled camera) or
  ``"level-fallback: <why>"`` (the joint solution was tried but the tilt is not observable:
  few beacons, beacons in a row);
- ``tilt``: ``[tilt_x, tilt_y]`` radians when estimated, else ``null``; convention
  R_world_from_camera = Rz(heading) Rx(tilt_x) Ry(tilt_y);
- ``covariance``: ``{axes: ["x", "y", "heading"(, "tilt_x", "tilt_y")], matrix: [[...]]}``
  (m^2, m rad, rad^2) or ``null``: the solver's for a single-frame pose, the filter's own for
  (x, y, heading) of a filtered pose (the tilt block is the frame's);
- ``inliers`` / ``outliers``: beacon ids (or light names) used and rejected;
- ``residual_rms``: radians, the rms angle error of the inliers.

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl`, then per line: ``frame`` an
integer or null; ``t, x, y, z, heading, residual_rms`` numbers or null (``z`` may be absent);
``method``, ``solution`` and ``reason`` strings or null; ``inliers`` and ``outliers`` lists of
beacon ids (integers) or light names (strings); ``tilt`` (optional) null or two numbers;
``covariance`` (optional) null or ``{axes, matrix}`` with 1-5 distinct axis names from the list
above and a square, symmetric matrix of numbers of that size. Files written before ``solution``,
``tilt`` and ``covariance`` existed still read. The records are returned as validated dicts.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

from ringdot.errors import FormatError
from ringdot.formats._text import show
from ringdot.formats.jsonl import iter_jsonl, write_jsonl

_NUMBERS = ("t", "x", "y", "z", "heading", "residual_rms")
COVARIANCE_AXES = ("x", "y", "heading", "tilt_x", "tilt_y")  # = ringdot.position.pose.AXES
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
        _check_covariance(cov, fail)
    return rec


def _check_covariance(cov: Any, fail: Any) -> None:
    if not isinstance(cov, dict) or set(cov) != {"axes", "matrix"}:
        raise fail(f"covariance: expected {{axes, matrix}} or null, got {show(cov)}")
    axes, matrix = cov["axes"], cov["matrix"]
    if (
        not isinstance(axes, list)
        or not 1 <= len(axes) <= len(COVARIANCE_AXES)
        or not all(isinstance(a, str) and a in COVARIANCE_AXES for a in axes)
        or len(set(axes)) != len(axes)
    ):
        raise fail(
            f"covariance.axes: expected names from {list(COVARIANCE_AXES)}, got {show(axes)}"
        )
    n = len(axes)
    if not (
        isinstance(matrix, list)
        and len(matrix) == n
        and all(isinstance(r, list) and len(r) == n and all(map(_is_num, r)) for r in matrix)
    ):
        raise fail(f"covariance.matrix: expected {n} rows of {n} numbers, got {show(matrix)}")
    for i in range(n):
        for j in range(i):
            a, b = matrix[i][j], matrix[j][i]
            if abs(a - b) > 1e-9 * max(1.0, abs(a), abs(b)):
                raise fail("covariance.matrix: expected a symmetric matrix")


def read_poses(path: str | os.PathLike) -> list[dict[str, Any]]:
    src = str(path)
    return [parse_pose_record(rec, src, line) for line, rec in iter_jsonl(path)]


def write_poses(path: str | os.PathLike, records: Iterable[dict[str, Any]]) -> None:
    """Write pose records atomically; NaN becomes null."""
    write_jsonl(path, records)
