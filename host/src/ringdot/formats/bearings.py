"""Bearings JSONL (docs/formats.md): one object per frame ``{frame, t, obs: [{id, azimuth,
elevation?, u?, v?}], gravity?: [gx, gy, gz]}``; angles in radians as
:mod:`ringdot.position.bearings` defines.

Reader rules: the JSON-lines rules of :mod:`ringdot.formats.jsonl` (no NaN/Infinity, bounded
depth and numbers, strict UTF-8, streamed), then per line: ``frame`` an integer, ``t`` a number or
null, ``obs`` a list of objects whose ``id`` is an integer (a beacon) or a string (a passive light)
and whose ``azimuth``, ``elevation``, ``u``, ``v`` are numbers (``null``/absent: not known),
``gravity`` three numbers, not all zero.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringdot.errors import FormatError
from ringdot.formats._text import show
from ringdot.formats.jsonl import iter_jsonl, write_jsonl


@dataclass
class BearingsFrame:
    """One line of a bearings file; NaN where a value was not given."""

    frame: int
    t: float | None
    ids: list[Any]
    azimuth: np.ndarray
    elevation: np.ndarray
    uv: np.ndarray  # (N, 2)
    gravity: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        obs = []
        for k, i in enumerate(self.ids):
            o: dict[str, Any] = {"id": i, "azimuth": float(self.azimuth[k])}
            if math.isfinite(self.elevation[k]):
                o["elevation"] = float(self.elevation[k])
            if np.all(np.isfinite(self.uv[k])):
                o["u"], o["v"] = float(self.uv[k, 0]), float(self.uv[k, 1])
            obs.append(o)
        rec: dict[str, Any] = {"frame": self.frame, "t": self.t, "obs": obs}
        if self.gravity is not None:
            rec["gravity"] = [float(v) for v in self.gravity]
        return rec


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_bearings_record(
    rec: Any, src: str = "<bearings>", line: int | None = None
) -> BearingsFrame:
    """Validate one bearings object (rules in the module doc)."""

    def fail(what: str) -> FormatError:
        return FormatError(src, line, what)

    def num(v: Any, where: str) -> float:
        if v is None:
            return math.nan
        if not _is_num(v):
            raise fail(f"{where}: expected a number or null, got {show(v)}")
        return float(v)

    if not isinstance(rec, dict):
        raise fail(f"expected an object {{frame, t, obs: [...]}}, got {show(rec)}")
    frame = rec.get("frame")
    if isinstance(frame, bool) or not isinstance(frame, int):
        raise fail(f"frame: expected an integer, got {show(frame)}")
    t = rec.get("t")
    if t is not None and not _is_num(t):
        raise fail(f"t: expected a number or null, got {show(t)}")
    if not isinstance(rec.get("obs"), list):
        raise fail(
            f"obs: expected a list of {{id, azimuth, elevation?}}, got {show(rec.get('obs'))}"
        )
    ids, az, el, uv = [], [], [], []
    for k, o in enumerate(rec["obs"]):
        where = f"obs[{k}]"
        if not isinstance(o, dict) or "id" not in o or "azimuth" not in o:
            raise fail(f"{where}: expected an object with 'id' and 'azimuth'")
        oid = o["id"]
        if isinstance(oid, bool) or not isinstance(oid, (int, str)):
            raise fail(f"{where}.id: expected a beacon id or a light name, got {show(oid)}")
        ids.append(oid)
        az.append(num(o["azimuth"], f"{where}.azimuth"))
        el.append(num(o.get("elevation"), f"{where}.elevation"))
        uv.append([num(o.get("u"), f"{where}.u"), num(o.get("v"), f"{where}.v")])
    grav = rec.get("gravity")
    if grav is not None:
        if not (isinstance(grav, list) and len(grav) == 3 and all(map(_is_num, grav))):
            raise fail(f"gravity: expected [gx, gy, gz], got {show(grav)}")
        if not any(grav):
            raise fail("gravity: expected a non-zero vector")
        grav = np.array(grav, dtype=float)
    return BearingsFrame(
        frame=frame,
        t=None if t is None else float(t),
        ids=ids,
        azimuth=np.array(az, dtype=float),
        elevation=np.array(el, dtype=float),
        uv=np.array(uv, dtype=float).reshape(-1, 2),
        gravity=grav,
    )


def iter_bearings(path: str | os.PathLike) -> Iterator[BearingsFrame]:
    """Every frame of a bearings file, streamed."""
    src = str(path)
    for line, rec in iter_jsonl(path):
        yield parse_bearings_record(rec, src, line)


def read_bearings(path: str | os.PathLike) -> list[BearingsFrame]:
    return list(iter_bearings(path))


def write_bearings(
    path: str | os.PathLike, frames: Iterable[BearingsFrame | dict[str, Any]]
) -> None:
    """Write a bearings file atomically (frames or their JSON objects)."""
    write_jsonl(path, (f.to_json() if isinstance(f, BearingsFrame) else f for f in frames))
