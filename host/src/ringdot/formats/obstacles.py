"""Ceiling obstacles for the site planner (``ringdot plan --ceiling-obstacles F``)::

    obstacles:
      - {name: duct-1, min: [2.0, 0.0, 5.2], max: [2.6, 20.0, 5.6]}
      - {min: [10, 4, 0], max: [14, 8, 6]}          # a rack from the floor to 6 m

Each obstacle is an axis-aligned box (metres, site frame) that blocks the line of sight between
the floor and a beacon, and under whose footprint no new beacon is suggested. ``name`` is
optional. Reader rules: those of :func:`ringdot.formats._yaml.load_yaml` (512 KiB, no aliases or
duplicate keys); every box needs finite ``min`` < ``max`` on all three axes; unknown keys are
refused. Errors read ``file:line: field: expected ...``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ringdot.errors import FormatError
from ringdot.fileio import write_text
from ringdot.formats._yaml import line_of, load_yaml

_KEYS = {"name", "min", "max"}


@dataclass(frozen=True, eq=False)
class Obstacle:
    """An axis-aligned box from corner ``lo`` to corner ``hi`` (metres)."""

    lo: np.ndarray
    hi: np.ndarray
    name: str = ""

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name} if self.name else {}
        d["min"] = [float(v) for v in self.lo]
        d["max"] = [float(v) for v in self.hi]
        return d


def read_obstacles(path: str | os.PathLike) -> list[Obstacle]:
    """The obstacles of a ``--ceiling-obstacles`` file (see the module doc)."""
    src = str(path)
    doc = load_yaml(path)

    def fail(where: str, expected: str) -> FormatError:
        return FormatError(src, line_of(doc, where) or 1, f"{where}: expected {expected}")

    if not isinstance(doc, dict) or set(doc) != {"obstacles"}:
        where = None if doc is None else (getattr(doc, "line", None) or 1)  # None: an empty file
        raise FormatError(src, where, "expected a mapping with one key, obstacles")
    items = doc["obstacles"]
    if not isinstance(items, list):
        raise fail("obstacles", "a list of boxes {name?, min: [x, y, z], max: [x, y, z]}")
    out = []
    for k, item in enumerate(items):
        where = f"obstacles[{k}]"
        if not isinstance(item, dict):
            raise fail(where, "a mapping {name?, min, max}")
        unknown = sorted(set(item) - _KEYS)
        if unknown:
            raise fail(f"{where}.{unknown[0]}", "one of name, min, max")
        corners = []
        for key in ("min", "max"):
            val = item.get(key)
            ok = (
                isinstance(val, list)
                and len(val) == 3
                and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in val
                )
            )
            if not ok:
                raise fail(f"{where}.{key}", "3 finite numbers [x, y, z] (metres)")
            corners.append(np.array(val, dtype=float))
        if not np.all(corners[0] < corners[1]):
            raise fail(f"{where}.max", "a corner above min on every axis")
        name = item.get("name", "")
        if not isinstance(name, str):
            raise fail(f"{where}.name", "a string")
        out.append(Obstacle(corners[0], corners[1], name))
    return out


def write_obstacles(obstacles: list[Obstacle], path: str | os.PathLike) -> None:
    """Write obstacles in the reader's format, atomically."""
    doc = {"obstacles": [o.to_dict() for o in obstacles]}
    write_text(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
