"""Detections JSONL (docs/formats.md): one object per frame ``{frame, t, tracks: [{track, u, v,
area, intensity, id|null}]}``; the records are :class:`ringdot.vision.detections.FrameDetections`.

Extensions (readers ignore unknown keys): per track ``confirmed`` (the ID was confirmed over k
packets) and ``visible: false`` for a track shown at its predicted position while unseen; per frame
``dropped_before`` (frames missing before this one) when it is not 0, and ``gravity: [gx, gy, gz]``
(camera frame, either sign) when an accelerometer was recorded; per track ``spb`` (the samples per
bit its RUPSOOK decoder measures from the track's own samples, eq. 5.21) when known. ``intensity``
is the sum of
the raw pixel values over the blob (LSB), ``area`` its pixel count, ``u, v`` its centroid
(u = column, v = row, px); ``null`` where a value is not known.

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl` (no NaN/Infinity, bounded
depth and numbers, strict UTF-8, streamed), then per line: ``frame`` an integer, ``t`` a number,
``tracks`` a list of objects with an integer ``track``, numbers or null for ``u, v, area,
intensity``, an integer or null ``id``, booleans for ``confirmed``/``visible``, a positive number
or null ``spb``. Writing streams to a
temporary file renamed when complete, so a reader never sees half a file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator
from typing import Any

from ringdot.errors import FormatError
from ringdot.formats._text import show
from ringdot.formats.jsonl import JsonlWriter, iter_jsonl
from ringdot.vision.detections import FrameDetections, TrackRecord

_TRACK_KEYS = ("track", "u", "v", "area", "intensity", "id")


def _num(x: float) -> float | int | None:
    if isinstance(x, int):
        return x
    x = float(x)
    if not math.isfinite(x):
        return None
    if x.is_integer() and abs(x) < 2**53:
        return int(x)
    return round(x, 6)


def track_record(r: TrackRecord) -> dict[str, Any]:
    """The JSON object of one track."""
    d: dict[str, Any] = {
        "track": r.track,
        "u": _num(r.u),
        "v": _num(r.v),
        "area": _num(r.area),
        "intensity": _num(r.intensity),
        "id": r.id,
    }
    if r.id is not None:
        d["confirmed"] = bool(r.confirmed)
    if not r.visible:
        d["visible"] = False
    if r.spb is not None and math.isfinite(r.spb):
        d["spb"] = round(float(r.spb), 5)
    return d


def frame_record(f: FrameDetections) -> dict[str, Any]:
    """The JSON object of one frame (one line of the file)."""
    d: dict[str, Any] = {
        "frame": f.frame,
        "t": _num(f.t),
        "tracks": [track_record(r) for r in f.tracks],
    }
    if f.dropped_before:
        d["dropped_before"] = f.dropped_before
    if f.gravity is not None:
        d["gravity"] = [float(g) for g in f.gravity]
    return d


class DetectionsWriter(JsonlWriter):
    """Streams frames to a detections file (temporary file, renamed on :meth:`close`)."""

    def write(self, frame: FrameDetections) -> None:  # type: ignore[override]
        super().write(frame_record(frame))


def write_detections(path: str | os.PathLike, frames: Iterable[FrameDetections]) -> None:
    with DetectionsWriter(path) as out:
        for f in frames:
            out.write(f)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_frame(obj: Any, src: str, line: int) -> FrameDetections:
    """Validate one line's object (rules in the module doc)."""

    def fail(what: str) -> FormatError:
        return FormatError(src, line, what)

    if not isinstance(obj, dict):
        raise fail(f"expected an object {{frame, t, tracks}}, got {show(obj)}")
    for key in ("frame", "t", "tracks"):
        if key not in obj:
            raise fail(f"expected the field '{key}'")
    if not _is_int(obj["frame"]):
        raise fail(f"frame: expected an integer, got {show(obj['frame'])}")
    if not _is_num(obj["t"]):
        raise fail(f"t: expected a number (seconds), got {show(obj['t'])}")
    if not isinstance(obj["tracks"], list):
        raise fail(f"tracks: expected a list, got {show(obj['tracks'])}")
    dropped = obj.get("dropped_before", 0)
    if not _is_int(dropped) or dropped < 0:
        raise fail(f"dropped_before: expected a count, got {show(dropped)}")
    gravity = obj.get("gravity")
    if gravity is not None:
        if not (isinstance(gravity, list) and len(gravity) == 3 and all(map(_is_num, gravity))):
            raise fail(f"gravity: expected [gx, gy, gz], got {show(gravity)}")
        if not any(gravity):
            raise fail("gravity: expected a non-zero vector")
        gravity = tuple(float(g) for g in gravity)
    tracks = []
    for i, tr in enumerate(obj["tracks"]):
        where = f"tracks[{i}]"
        if not isinstance(tr, dict):
            raise fail(f"{where}: expected an object {{{', '.join(_TRACK_KEYS)}}}")
        for key in _TRACK_KEYS:
            if key not in tr:
                raise fail(f"{where}: expected the field '{key}'")
        if not _is_int(tr["track"]):
            raise fail(f"{where}.track: expected an integer, got {show(tr['track'])}")
        for key in ("u", "v", "area", "intensity"):
            if tr[key] is not None and not _is_num(tr[key]):
                raise fail(f"{where}.{key}: expected a number or null, got {show(tr[key])}")
        if tr["id"] is not None and not _is_int(tr["id"]):
            raise fail(f"{where}.id: expected an integer or null, got {show(tr['id'])}")
        for key in ("confirmed", "visible"):
            if key in tr and not isinstance(tr[key], bool):
                raise fail(f"{where}.{key}: expected true or false, got {show(tr[key])}")
        spb = tr.get("spb")
        if spb is not None and not (_is_num(spb) and spb > 0):
            raise fail(f"{where}.spb: expected a positive number or null, got {show(spb)}")
        tracks.append(
            TrackRecord(
                track=tr["track"],
                u=math.nan if tr["u"] is None else float(tr["u"]),
                v=math.nan if tr["v"] is None else float(tr["v"]),
                area=float(tr["area"] or 0),
                intensity=float(tr["intensity"] or 0),
                id=tr["id"],
                confirmed=tr.get("confirmed", False),
                visible=tr.get("visible", True),
                spb=None if spb is None else float(spb),
            )
        )
    return FrameDetections(
        frame=obj["frame"],
        t=float(obj["t"]),
        tracks=tracks,
        dropped_before=dropped,
        gravity=gravity,
    )


def iter_detections(path: str | os.PathLike) -> Iterator[tuple[int, FrameDetections]]:
    """(line number, frame) for every line of a detections file."""
    src = str(path)
    for line, obj in iter_jsonl(path):
        yield line, parse_frame(obj, src, line)


def read_detections(path: str | os.PathLike) -> list[FrameDetections]:
    return [frame for _, frame in iter_detections(path)]
