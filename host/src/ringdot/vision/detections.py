"""Detections JSONL (DESIGN.md contract): one object per frame ``{frame, t, tracks: [{track, u, v,
area, intensity, id|null}]}``.

Extensions (readers must ignore unknown keys): per track ``confirmed`` (the ID was confirmed over k
packets) and ``visible: false`` for a track shown at its predicted position while unseen (only when
the pipeline is asked to); per frame ``dropped_before`` (frames missing before this one) when it is
not 0. ``intensity`` is the sum of the raw pixel values over the blob (LSB), ``area`` its pixel
count, ``u, v`` its centroid (u = column, v = row, px). Files are written to a temporary name and
renamed when complete, so a reader never sees half a file.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ringdot.errors import FormatError
from ringdot.fileio import commit, temp_beside


@dataclass
class TrackRecord:
    track: int
    u: float
    v: float
    area: float
    intensity: float
    id: int | None = None
    confirmed: bool = False
    visible: bool = True

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "track": self.track,
            "u": _num(self.u),
            "v": _num(self.v),
            "area": _num(self.area),
            "intensity": _num(self.intensity),
            "id": self.id,
        }
        if self.id is not None:
            d["confirmed"] = bool(self.confirmed)
        if not self.visible:
            d["visible"] = False
        return d


@dataclass
class FrameDetections:
    frame: int
    t: float
    tracks: list[TrackRecord] = field(default_factory=list)
    dropped_before: int = 0

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "frame": self.frame,
            "t": _num(self.t),
            "tracks": [r.to_json() for r in self.tracks],
        }
        if self.dropped_before:
            d["dropped_before"] = self.dropped_before
        return d

    def ids(self) -> dict[int, int]:
        """Track -> ID for the identified tracks of this frame."""
        return {r.track: r.id for r in self.tracks if r.id is not None}


def _num(x: float) -> float | int | None:
    if isinstance(x, int):
        return x
    x = float(x)
    if not math.isfinite(x):
        return None
    if x.is_integer() and abs(x) < 2**53:
        return int(x)
    return round(x, 6)


class DetectionsWriter:
    """Write frames to a detections JSONL file atomically (temp file + rename on :meth:`close`)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        directory = self.path.parent if str(self.path.parent) else Path(".")
        directory.mkdir(parents=True, exist_ok=True)
        self._tmp = temp_beside(self.path)
        self._f = open(self._tmp, "w", encoding="utf-8")

    def write(self, frame: FrameDetections) -> None:
        self._f.write(json.dumps(frame.to_json(), separators=(",", ":")) + "\n")

    def close(self) -> None:
        """Finish the file and give it its final name."""
        if self._f.closed:
            return
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        commit(self._tmp, self.path)

    def abort(self) -> None:
        """Discard the partial file."""
        if not self._f.closed:
            self._f.close()
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> DetectionsWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_detections(path: str | Path, frames: Iterable[FrameDetections]) -> None:
    with DetectionsWriter(path) as w:
        for f in frames:
            w.write(f)


def iter_detections(path: str | Path) -> Iterator[FrameDetections]:
    """Read a detections JSONL file; a bad line raises :class:`FormatError` (line and field)."""
    src = str(path)
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                raise FormatError(
                    src, n, f"expected one JSON object per line ({exc.msg})"
                ) from None
            yield _parse_frame(obj, src, n)


def read_detections(path: str | Path) -> list[FrameDetections]:
    return list(iter_detections(path))


def _parse_frame(obj: Any, src: str, n: int) -> FrameDetections:
    if not isinstance(obj, dict):
        raise FormatError(src, n, "expected an object {frame, t, tracks}")
    for key in ("frame", "t", "tracks"):
        if key not in obj:
            raise FormatError(src, n, f"missing field '{key}'")
    if not isinstance(obj["frame"], int) or isinstance(obj["frame"], bool):
        raise FormatError(src, n, "field 'frame': expected an integer")
    if not isinstance(obj["t"], (int, float)):
        raise FormatError(src, n, "field 't': expected a number (seconds)")
    if not isinstance(obj["tracks"], list):
        raise FormatError(src, n, "field 'tracks': expected a list")
    tracks = []
    for i, tr in enumerate(obj["tracks"]):
        where = f"{n} tracks[{i}]"
        if not isinstance(tr, dict):
            raise FormatError(src, where, "expected an object {track, u, v, area, intensity, id}")
        for key in ("track", "u", "v", "area", "intensity", "id"):
            if key not in tr:
                raise FormatError(src, where, f"missing field '{key}'")
        if not isinstance(tr["track"], int):
            raise FormatError(src, where, "field 'track': expected an integer")
        for key in ("u", "v", "area", "intensity"):
            if tr[key] is not None and not isinstance(tr[key], (int, float)):
                raise FormatError(src, where, f"field '{key}': expected a number")
        if tr["id"] is not None and (not isinstance(tr["id"], int) or isinstance(tr["id"], bool)):
            raise FormatError(src, where, "field 'id': expected an integer or null")
        tracks.append(
            TrackRecord(
                track=tr["track"],
                u=float("nan") if tr["u"] is None else float(tr["u"]),
                v=float("nan") if tr["v"] is None else float(tr["v"]),
                area=float(tr["area"] or 0),
                intensity=float(tr["intensity"] or 0),
                id=tr["id"],
                confirmed=bool(tr.get("confirmed", False)),
                visible=bool(tr.get("visible", True)),
            )
        )
    return FrameDetections(
        frame=obj["frame"],
        t=float(obj["t"]),
        tracks=tracks,
        dropped_before=int(obj.get("dropped_before", 0)),
    )
