"""Pixels -> bearings, and the bearings / poses JSONL files.

Conventions (used by every module of :mod:`ringdot.position`):

* **Camera frame**: right-handed, z along the optical axis, which points *up* for a level camera;
  x and y span the image plane (the same axes as a camera model's ``pixel_to_ray`` and OpenCV's).
* **Level frame**: the camera frame rotated so that z is exactly world up (tilt compensated,
  Lookup eq. 3-4); for an ideally mounted camera the two coincide.
* **Azimuth** alpha = atan2(ray_y, ray_x) in the level frame: the direction of the ray projected on
  the horizontal plane, from the camera +x axis, counter-clockwise seen from above (z up), radians
  in [-pi, pi).
* **Elevation** = atan2(ray_z, hypot(ray_x, ray_y)): angle above the horizontal plane (0 on the
  camera's horizon, pi/2 straight up). Rays more than 90 deg off axis have negative elevation;
  nothing ever divides by ray_z.
* **Heading** phi = rotation of the camera x axis from the world x axis (counter-clockwise from
  above), so the world direction from the camera to a beacon is beta = alpha + phi (eq. 7.20).
* **Gravity**: a 3-vector in the camera frame along the vertical; either sign is accepted
  (accelerometer reading or gravity direction), the upward one being the one with positive z,
  since the camera looks upwards.

Files: bearings JSONL ``{frame, t, obs: [{id, azimuth, elevation?, u?, v?}], gravity?}`` and poses
JSONL ``{frame, t, x, y, z?, heading, method, inliers, outliers, residual_rms}``; all writes go
through a temporary file and a rename.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ringdot.camera.tilt import tilt_rotation
from ringdot.errors import FormatError
from ringdot.fileio import atomic_output
from ringdot.jsonable import jsonable

from .angles import wrap


def tilt_matrix(gravity: Any) -> np.ndarray:
    """Rotation T_inc (Lookup eq. 3) taking tilted-camera coordinates to the level frame.

    One implementation serves the whole package: :func:`ringdot.camera.tilt.tilt_rotation`
    (either sign of the gravity reading is accepted; T maps the up vector to +z).
    """
    return tilt_rotation(gravity)


def level_rays(rays: Any, gravity: Any = None) -> np.ndarray:
    """Apply tilt compensation (Lookup eq. 4) to unit rays (N, 3); unchanged without gravity."""
    r = np.asarray(rays, dtype=float).reshape(-1, 3)
    return r if gravity is None else r @ tilt_rotation(gravity).T


def rays_to_bearings(rays: Any, gravity: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Azimuths, elevations (radians) of camera-frame rays (N, 3); tilt-compensated with gravity."""
    r = level_rays(rays, gravity)
    az = np.arctan2(r[:, 1], r[:, 0])
    el = np.arctan2(r[:, 2], np.hypot(r[:, 0], r[:, 1]))
    return np.asarray(wrap(az)) if az.size else az, el


def pixels_to_bearings(camera: Any, uv: Any, gravity: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) -> azimuths, elevations via ``camera.pixel_to_ray`` and tilt compensation."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    if len(uv) == 0:
        return np.zeros(0), np.zeros(0)
    return rays_to_bearings(camera.pixel_to_ray(uv), gravity)


@dataclass
class BearingsFrame:
    """One line of a bearings JSONL file."""

    frame: int
    t: float | None
    ids: list[Any]
    azimuth: np.ndarray
    elevation: np.ndarray  # NaN where not given
    uv: np.ndarray  # (N, 2), NaN where not given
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


def _num(src: str, where: str, v: Any, name: str, optional: bool = False) -> float:
    if v is None and optional:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise FormatError(src, where, f"field {name!r} must be a number, got {v!r}")
    return float(v)


def parse_bearings_record(rec: Any, src: str = "<bearings>", where: str = "") -> BearingsFrame:
    """Validate one bearings JSON object."""
    if not isinstance(rec, dict):
        raise FormatError(src, where, "expected a JSON object {frame, t, obs: [...]}")
    if "obs" not in rec or not isinstance(rec["obs"], list):
        raise FormatError(src, where, "field 'obs' must be a list of {id, azimuth, elevation?}")
    frame = rec.get("frame")
    if isinstance(frame, bool) or not isinstance(frame, int):
        raise FormatError(src, where, f"field 'frame' must be an integer, got {frame!r}")
    t = rec.get("t")
    t = None if t is None else _num(src, where, t, "t")
    ids, az, el, uv = [], [], [], []
    for k, o in enumerate(rec["obs"]):
        w = f"{where} obs[{k}]"
        if not isinstance(o, dict) or "id" not in o or "azimuth" not in o:
            raise FormatError(src, w, "each observation needs 'id' and 'azimuth'")
        ids.append(o["id"])
        az.append(_num(src, w, o["azimuth"], "azimuth", optional=True))
        el.append(_num(src, w, o.get("elevation"), "elevation", optional=True))
        uv.append([_num(src, w, o.get("u"), "u", True), _num(src, w, o.get("v"), "v", True)])
    grav = rec.get("gravity")
    if grav is not None:
        if not (isinstance(grav, list) and len(grav) == 3):
            raise FormatError(src, where, "field 'gravity' must be [gx, gy, gz]")
        grav = np.array([_num(src, where, g, "gravity") for g in grav])
    return BearingsFrame(
        frame=frame,
        t=t,
        ids=ids,
        azimuth=np.array(az, dtype=float),
        elevation=np.array(el, dtype=float),
        uv=np.array(uv, dtype=float).reshape(-1, 2),
        gravity=grav,
    )


def iter_jsonl(path: str | Path) -> Iterator[tuple[int, Any]]:
    """(line number, parsed object) for every non-blank line; bad JSON raises FormatError."""
    src = str(path)
    with open(path, encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                yield lineno, json.loads(line)
            except json.JSONDecodeError as exc:
                raise FormatError(src, lineno, f"invalid JSON ({exc.msg})") from None


def read_bearings(path: str | Path) -> list[BearingsFrame]:
    """Read a bearings JSONL file."""
    return [parse_bearings_record(rec, str(path), str(n)) for n, rec in iter_jsonl(path)]


def write_jsonl_atomic(path: str | Path, records: Iterable[dict[str, Any]]) -> None:
    """Write JSON lines to ``path`` via a temporary file in the same directory and a rename."""
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        for rec in records:
            fh.write(json.dumps(jsonable(rec), separators=(",", ":")) + "\n")


def write_bearings(path: str | Path, frames: Iterable[BearingsFrame]) -> None:
    """Write a bearings JSONL file atomically."""
    write_jsonl_atomic(path, (f.to_json() for f in frames))


def write_poses(path: str | Path, records: Iterable[dict[str, Any]]) -> None:
    """Write poses JSONL records (from :meth:`Pose.to_record`) atomically; NaN becomes null."""
    write_jsonl_atomic(path, records)
