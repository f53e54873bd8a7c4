"""Ground-truth JSONL (DESIGN.md), written by the renderer: ``{frame, t, x, y, z, heading,
tilt?: [rx, ry], beacons?: [...]}`` per frame (``beacons`` lists what each beacon looked like in
the image; readers may ignore it).

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl`, then per line: ``frame`` an
integer; ``x``, ``y``, ``heading`` numbers; ``t`` and ``z`` numbers when present; ``tilt`` two
numbers when present; ``beacons`` a list when present. The records are returned as validated
dicts (what :func:`ringdot.localization.evaluation.truth_table` takes).
"""

from __future__ import annotations

import os
from typing import Any

from ringdot.errors import FormatError
from ringdot.formats._text import show
from ringdot.formats.jsonl import JsonlWriter, iter_jsonl


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_truth_record(rec: Any, src: str, line: int) -> dict[str, Any]:
    """Validate one ground-truth object (rules in the module doc)."""

    def fail(what: str) -> FormatError:
        return FormatError(src, line, what)

    if not isinstance(rec, dict):
        raise fail(f"expected an object {{frame, t, x, y, z, heading}}, got {show(rec)}")
    frame = rec.get("frame")
    if isinstance(frame, bool) or not isinstance(frame, int):
        raise fail(f"frame: expected an integer, got {show(frame)}")
    for key in ("x", "y", "heading", "t", "z"):
        if key not in rec and key in ("t", "z"):
            continue
        if not _is_num(rec.get(key)):
            raise fail(f"{key}: expected a number, got {show(rec.get(key))}")
    tilt = rec.get("tilt")
    if tilt is not None and not (
        isinstance(tilt, list) and len(tilt) == 2 and all(map(_is_num, tilt))
    ):
        raise fail(f"tilt: expected [rx, ry], got {show(tilt)}")
    if "beacons" in rec and not isinstance(rec["beacons"], list):
        raise fail(f"beacons: expected a list, got {show(rec['beacons'])}")
    return rec


def read_truth(path: str | os.PathLike) -> list[dict[str, Any]]:
    src = str(path)
    return [parse_truth_record(rec, src, line) for line, rec in iter_jsonl(path)]


class TruthWriter(JsonlWriter):
    """Streams ground-truth records (objects with ``to_json()``, e.g. the renderer's
    ``FrameTruth``, or plain dicts) to a temporary file renamed on :meth:`close`."""

    def write(self, record: Any) -> None:
        super().write(record.to_json() if hasattr(record, "to_json") else record)
