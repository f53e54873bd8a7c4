"""Ground-truth JSONL (docs/formats.md), written by the renderer: ``{frame, t, x, y, z, heading,
tilt?: [rx, ry], beacons?: [...]}`` per frame (``beacons`` lists what each beacon looked like in
the image; readers may ignore it).

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl`, then per line: ``frame`` an
integer; ``x``, ``y``, ``heading`` numbers; ``t`` and ``z`` numbers when present; ``tilt`` two
numbers when present; ``beacons`` when present a list of ``{id, u, v, kind, in_image, occluded}``
(``id`` an integer or a passive light's name, ``u``/``v`` numbers or null, ``kind`` a string, the
flags booleans). The records are returned as validated dicts (what
:func:`ringdot.localization.evaluation.truth_table` takes); :func:`truth_views` turns their
``beacons`` into the per-frame views the identification check takes.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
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
    if "beacons" in rec:
        if not isinstance(rec["beacons"], list):
            raise fail(f"beacons: expected a list, got {show(rec['beacons'])}")
        for k, view in enumerate(rec["beacons"]):
            _check_view(view, lambda what, k=k: fail(f"beacons[{k}]: {what}"))
    return rec


def _check_view(view: Any, fail: Any) -> None:
    if not isinstance(view, dict):
        raise fail(f"expected an object {{id, u, v, kind, in_image, occluded}}, got {show(view)}")
    bid = view.get("id")
    if isinstance(bid, bool) or not isinstance(bid, (int, str)):
        raise fail(f"id: expected an integer or a name, got {show(bid)}")
    for key in ("u", "v"):
        if key not in view or (view[key] is not None and not _is_num(view[key])):
            raise fail(f"{key}: expected a number or null, got {show(view.get(key))}")
    if not isinstance(view.get("kind"), str):
        raise fail(f"kind: expected a string, got {show(view.get('kind'))}")
    for key in ("in_image", "occluded"):
        if not isinstance(view.get(key), bool):
            raise fail(f"{key}: expected true or false, got {show(view.get(key))}")


@dataclass(frozen=True)
class TruthView:
    """Where one light (``kind``: beacon, reflection, passive) projects in one frame."""

    id: int | str
    u: float
    v: float
    kind: str
    in_image: bool
    occluded: bool


@dataclass(frozen=True)
class TruthViews:
    """The light views of one frame."""

    frame: int
    t: float
    views: tuple[TruthView, ...]


def truth_views(records: list[dict[str, Any]]) -> dict[int, TruthViews]:
    """frame -> views of the validated records that list their ``beacons`` (null u/v: NaN)."""

    def num(v: Any) -> float:
        return math.nan if v is None else float(v)

    return {
        int(r["frame"]): TruthViews(
            int(r["frame"]),
            float(r.get("t", math.nan)),
            tuple(
                TruthView(
                    b["id"], num(b["u"]), num(b["v"]), b["kind"], b["in_image"], b["occluded"]
                )
                for b in r["beacons"]
            ),
        )
        for r in records
        if "beacons" in r
    }


def read_truth(path: str | os.PathLike) -> list[dict[str, Any]]:
    src = str(path)
    return [parse_truth_record(rec, src, line) for line, rec in iter_jsonl(path)]


class TruthWriter(JsonlWriter):
    """Streams ground-truth records (objects with ``to_json()``, e.g. the renderer's
    ``FrameTruth``, or plain dicts) to a temporary file renamed on :meth:`close`."""

    def write(self, record: Any) -> None:
        super().write(record.to_json() if hasattr(record, "to_json") else record)
