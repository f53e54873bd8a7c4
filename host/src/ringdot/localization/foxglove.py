"""Foxglove's well-known message types in JSON encoding: the JSON Schemas a recording carries and
the messages ringdot builds from a frame result (for :mod:`.mcap_sink`).

Foxglove recognises a channel by the schema *name* (``foxglove.PoseInFrame`` ...) and reads the
JSON message fields of that type; the schemas here list the fields ringdot writes, with the types
and meanings of Foxglove's definitions (``bytes`` fields are base64 strings in JSON encoding).

Frames: ``world`` is the site frame (metres, z up, beacons' positions in site.yaml); ``camera`` is
the camera frame of :mod:`ringdot.camera.model` (+z along the optical axis, up for a level
camera; +x toward increasing image column, +y toward increasing row). Its orientation in the world
is R = Rz(heading) Rx(tilt_x) Ry(tilt_y) (the trajectory convention; tilt 0 for a level solution).
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

from ringdot.localization.localizer import FrameResult
from ringdot.site import Site

WORLD = "world"
CAMERA = "camera"


def _num() -> dict[str, Any]:
    return {"type": "number"}


def _obj(title: str, **props: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props}


def _time(desc: str = "Timestamp") -> dict[str, Any]:
    return {
        "type": "object",
        "title": "time",
        "description": desc,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    }


def _vector3() -> dict[str, Any]:
    return _obj("foxglove.Vector3", x=_num(), y=_num(), z=_num())


def _quaternion() -> dict[str, Any]:
    return _obj("foxglove.Quaternion", x=_num(), y=_num(), z=_num(), w=_num())


def _color() -> dict[str, Any]:
    return _obj("foxglove.Color", r=_num(), g=_num(), b=_num(), a=_num())


def _pose() -> dict[str, Any]:
    return _obj("foxglove.Pose", position=_vector3(), orientation=_quaternion())


def _string() -> dict[str, Any]:
    return {"type": "string"}


def _array(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def _schema(body: dict[str, Any], description: str) -> dict[str, Any]:
    return {**body, "description": description}


# SceneEntity primitive lists ringdot leaves empty (written as [] so every reader finds them)
_UNUSED_PRIMITIVES = ("arrows", "cubes", "cylinders", "triangles", "models")

SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": _schema(
        _obj("foxglove.PoseInFrame", timestamp=_time(), frame_id=_string(), pose=_pose()),
        "A timestamped pose in a named coordinate frame",
    ),
    "foxglove.FrameTransform": _schema(
        _obj(
            "foxglove.FrameTransform",
            timestamp=_time(),
            parent_frame_id=_string(),
            child_frame_id=_string(),
            translation=_vector3(),
            rotation=_quaternion(),
        ),
        "A transform between two reference frames in 3D space",
    ),
    "foxglove.SceneUpdate": _schema(
        _obj(
            "foxglove.SceneUpdate",
            deletions=_array(
                _obj(
                    "foxglove.SceneEntityDeletion",
                    timestamp=_time(),
                    type={"type": "integer", "description": "0 MATCHING_ID, 1 ALL"},
                    id=_string(),
                )
            ),
            entities=_array(
                _obj(
                    "foxglove.SceneEntity",
                    timestamp=_time(),
                    frame_id=_string(),
                    id=_string(),
                    lifetime=_time("Duration after which the entity is removed (0: never)"),
                    frame_locked={"type": "boolean"},
                    metadata=_array(_obj("foxglove.KeyValuePair", key=_string(), value=_string())),
                    spheres=_array(
                        _obj(
                            "foxglove.SpherePrimitive",
                            pose=_pose(),
                            size=_vector3(),
                            color=_color(),
                        )
                    ),
                    lines=_array(
                        _obj(
                            "foxglove.LinePrimitive",
                            type={"type": "integer", "description": "0 strip, 1 loop, 2 list"},
                            pose=_pose(),
                            thickness=_num(),
                            scale_invariant={"type": "boolean"},
                            points=_array(_obj("foxglove.Point3", x=_num(), y=_num(), z=_num())),
                            color=_color(),
                            colors=_array(_color()),
                            indices=_array({"type": "integer", "minimum": 0}),
                        )
                    ),
                    **{kind: _array({"type": "object"}) for kind in _UNUSED_PRIMITIVES},
                    texts=_array(
                        _obj(
                            "foxglove.TextPrimitive",
                            pose=_pose(),
                            billboard={"type": "boolean"},
                            font_size=_num(),
                            scale_invariant={"type": "boolean"},
                            color=_color(),
                            text=_string(),
                        )
                    ),
                )
            ),
        ),
        "An update to the entities displayed in a 3D scene",
    ),
    "foxglove.CompressedImage": _schema(
        _obj(
            "foxglove.CompressedImage",
            timestamp=_time(),
            frame_id=_string(),
            data={"type": "string", "contentEncoding": "base64"},
            format={"type": "string", "description": "jpeg, png or webp"},
        ),
        "A compressed image",
    ),
}


def stamp(t: float) -> dict[str, int]:
    """Seconds -> Foxglove ``time`` (negative times clamp to 0)."""
    ns = max(0, int(round(t * 1e9)))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _q_axis(axis: int, angle: float) -> np.ndarray:
    q = np.zeros(4)  # x, y, z, w
    q[axis] = math.sin(angle / 2)
    q[3] = math.cos(angle / 2)
    return q


def _q_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def orientation(heading: float, tilt: tuple[float, float] | None = None) -> dict[str, float]:
    """Quaternion of R_world_from_camera = Rz(heading) Rx(tilt_x) Ry(tilt_y)."""
    q = _q_axis(2, heading)
    if tilt is not None:
        q = _q_mul(_q_mul(q, _q_axis(0, tilt[0])), _q_axis(1, tilt[1]))
    return dict(zip("xyzw", (float(v) for v in q), strict=True))


def camera_pose(result: FrameResult, default_z: float = 0.0) -> dict[str, Any] | None:
    """``{position, orientation}`` of the camera in ``world``; None without a valid pose."""
    rec = result.record()
    if rec["x"] is None or rec["y"] is None or rec["heading"] is None:
        return None
    z = rec["z"] if rec.get("z") is not None else default_z
    tilt = tuple(rec["tilt"]) if rec.get("tilt") else None
    return {
        "position": {"x": rec["x"], "y": rec["y"], "z": z},
        "orientation": orientation(rec["heading"], tilt),  # type: ignore[arg-type]
    }


def pose_in_frame(result: FrameResult, pose: dict[str, Any]) -> dict[str, Any]:
    return {"timestamp": stamp(result.t), "frame_id": WORLD, "pose": pose}


def frame_transform(result: FrameResult, pose: dict[str, Any]) -> dict[str, Any]:
    return {
        "timestamp": stamp(result.t),
        "parent_frame_id": WORLD,
        "child_frame_id": CAMERA,
        "translation": pose["position"],
        "rotation": pose["orientation"],
    }


_GREY = {"r": 0.6, "g": 0.6, "b": 0.6, "a": 0.8}
_INLIER = {"r": 0.1, "g": 0.8, "b": 0.2, "a": 1.0}
_OUTLIER = {"r": 0.9, "g": 0.1, "b": 0.1, "a": 1.0}
_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": orientation(0.0)}


def beacon_scene(site: Site, result: FrameResult, pose: dict[str, Any] | None) -> dict[str, Any]:
    """SceneUpdate of one frame: every beacon as a sphere (green: inlier of this frame's pose,
    red: outlier, grey: not observed) with its ID, and a line from the camera to each inlier."""
    rec = result.record()
    inliers = set(rec["inliers"])
    outliers = set(rec["outliers"])
    spheres, texts, ray_points = [], [], []
    for b in site.beacons:
        p = {"x": float(b.position[0]), "y": float(b.position[1]), "z": float(b.position[2])}
        color = _INLIER if b.id in inliers else _OUTLIER if b.id in outliers else _GREY
        size = 2 * float(b.geometry.ring_outer)
        spheres.append(
            {
                "pose": {"position": p, "orientation": orientation(0.0)},
                "size": {"x": size, "y": size, "z": size},
                "color": color,
            }
        )
        texts.append(
            {
                "pose": {"position": {**p, "z": p["z"] - size}, "orientation": orientation(0.0)},
                "billboard": True,
                "font_size": 14.0,
                "scale_invariant": True,
                "color": color,
                "text": str(b.id),
            }
        )
        if pose is not None and b.id in inliers:
            ray_points += [pose["position"], p]
    entity: dict[str, Any] = {
        "timestamp": stamp(result.t),
        "frame_id": WORLD,
        "id": "beacons",
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [{"key": "frame", "value": str(result.frame)}],
        "spheres": spheres,
        "texts": texts,
        "lines": [],
        **{kind: [] for kind in _UNUSED_PRIMITIVES},
    }
    if ray_points:
        entity["lines"].append(
            {
                "type": 2,
                "pose": _IDENTITY,
                "thickness": 2.0,
                "scale_invariant": True,
                "points": ray_points,
                "color": _INLIER,
                "colors": [],
                "indices": [],
            }
        )
    return {"deletions": [], "entities": [entity]}


def compressed_image(t: float, data: bytes, fmt: str = "jpeg") -> dict[str, Any]:
    return {
        "timestamp": stamp(t),
        "frame_id": CAMERA,
        "data": base64.b64encode(data).decode("ascii"),
        "format": fmt,
    }
