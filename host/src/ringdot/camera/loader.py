"""``ringdot.camera.load``: a model from ``camera.yaml``, ``calib_results.txt`` or cv2.fisheye YAML.

camera.yaml (docs/formats.md)::

    model: ocam                      # calib_results: path (relative to this file), or inline
    calib_results: calib_results.txt # pol: [..], invpol: [..], center: [row, col], affine: [c,d,e]
    width: 1280                      # optional for ocam (taken from the calibration; must agree)
    height: 1024
    fps: 60                          # defaults 30 fps, 1 ms when absent
    exposure_s: 0.0005               # fps, exposure_s, gain, width, height are set on a live camera
    gain: 0                          # optional: sensor gain in the device's units (V4L2 gain)
    mount_tilt: [0.001, -0.002]      # optional: camera tilt on the vehicle [tilt_x, tilt_y], rad

    model: kannala_brandt            # fx, fy, cx, cy, k1..k4 [, alpha, fov_deg]
    model: equidistant               # fov_deg (default 185) [, image_circle_px]
    model: opencv_fisheye            # calibration: path to a FileStorage YAML with K and D
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

from ringdot.camera.kannala_brandt import KannalaBrandtModel, equidistant
from ringdot.camera.model import DEFAULT_EXPOSURE_S, DEFAULT_FPS, CameraModel
from ringdot.camera.ocam import OcamModel, read_calib_results
from ringdot.camera.opencv_fisheye import read_opencv_fisheye
from ringdot.errors import FormatError
from ringdot.formats._yaml import line_of
from ringdot.formats.camera import read_camera_doc

MODELS = ("ocam", "kannala_brandt", "equidistant", "opencv_fisheye")
_COMMON_KEYS = {"model", "width", "height", "fps", "exposure_s", "mount_tilt", "gain"}
# the IMU mounting, read by ringdot.formats.imu.read_imu_rotation (R_camera_from_imu, 3 rows)
_IMU_KEYS = {"imu_rotation"}
_KEYS = {
    "ocam": {"calib_results", "pol", "invpol", "center", "affine"},
    "kannala_brandt": {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4", "alpha", "fov_deg"},
    "equidistant": {"fov_deg", "image_circle_px"},
    "opencv_fisheye": {"calibration"},
}


def load(path: str | os.PathLike) -> CameraModel:
    """Load a camera model; the file type is recognised from its content."""
    path = str(path)
    doc = read_camera_doc(path)
    if doc is not None:
        return camera_from_dict(doc, path)
    with open(path, "rb") as fh:
        head = fh.read(64).decode("utf-8", errors="replace").lstrip()
    if head.startswith("%YAML") or head.startswith("<?xml"):
        return read_opencv_fisheye(path)
    return read_calib_results(path)


def _fail(path: str, doc: dict, key: str, expected: str) -> FormatError:
    """``file:line: key: expected ...`` (the line when ``doc`` came from the YAML reader)."""
    line = line_of(doc, key)
    if line is None:
        return FormatError(path, key, expected)
    return FormatError(path, line, f"{key}: expected {expected}")


def _number(
    path: str, doc: dict, key: str, default: float | None = None, positive: bool = False
) -> float:
    if key not in doc or doc[key] is None:
        if default is None:
            raise _fail(path, doc, key, "a number (required)")
        return default
    val = doc[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise _fail(path, doc, key, f"a finite number, got {val!r}")
    if positive and val <= 0:
        raise _fail(path, doc, key, f"a positive number, got {val!r}")
    return float(val)


def _integer(path: str, doc: dict, key: str) -> int:
    val = doc.get(key)
    if isinstance(val, bool) or not isinstance(val, int) or val < 1:
        raise _fail(path, doc, key, f"a positive integer, got {val!r}")
    return val


def _numbers(path: str, doc: dict, key: str, count: int | None = None) -> list[float]:
    val = doc.get(key)
    ok = isinstance(val, list) and all(
        not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) for v in val
    )
    if not ok or (count is not None and len(val) != count):
        n = f"{count} " if count is not None else ""
        raise _fail(path, doc, key, f"a list of {n}finite numbers, got {val!r}")
    return [float(v) for v in val]


def camera_from_dict(doc: dict[str, Any], path: str = "camera.yaml") -> CameraModel:
    """A model from a parsed ``camera.yaml`` mapping; relative file names are next to ``path``."""
    cam = _model_from_dict(doc, path)
    if doc.get("gain") is not None:  # a live camera's setting, not part of the geometry
        cam = replace(cam, gain=_number(path, doc, "gain"))
    return cam


def _model_from_dict(doc: dict[str, Any], path: str) -> CameraModel:
    model = doc.get("model")
    if model not in MODELS:
        raise _fail(path, doc, "model", f"one of {', '.join(MODELS)}, got {model!r}")
    unknown = set(doc) - _COMMON_KEYS - _IMU_KEYS - _KEYS[model]
    if unknown:
        raise _fail(
            path,
            doc,
            sorted(unknown)[0],
            f"a known key for model {model} "
            f"({', '.join(sorted(_KEYS[model] | _COMMON_KEYS | _IMU_KEYS))})",
        )
    timing = {
        "fps": _number(path, doc, "fps", DEFAULT_FPS, positive=True),
        "exposure_s": _number(path, doc, "exposure_s", DEFAULT_EXPOSURE_S, positive=True),
    }
    if timing["exposure_s"] > 1.0 / timing["fps"]:
        raise _fail(
            path,
            doc,
            "exposure_s",
            f"at most one frame period (1/fps = {1.0 / timing['fps']:.6g} s)",
        )
    if doc.get("mount_tilt") is not None:
        tilt = _numbers(path, doc, "mount_tilt", 2)
        if max(abs(v) for v in tilt) >= math.pi / 2:
            raise _fail(path, doc, "mount_tilt", "tilts below pi/2 (radians)")
        timing["mount_tilt"] = (tilt[0], tilt[1])
    base = Path(path).parent

    def resolve(key: str) -> str:
        val = doc.get(key)
        if not isinstance(val, str) or not val:
            raise _fail(path, doc, key, "a file name")
        p = Path(val)
        return str(p if p.is_absolute() else base / p)

    def check_size(cam: CameraModel) -> CameraModel:
        for key in ("width", "height"):
            if key in doc and doc[key] != getattr(cam, key):
                raise _fail(
                    path, doc, key, f"{getattr(cam, key)} as in the calibration, got {doc[key]!r}"
                )
        return cam

    try:
        if model == "ocam":
            if "calib_results" in doc:
                return check_size(read_calib_results(resolve("calib_results"), **timing))
            center = _numbers(path, doc, "center", 2)
            affine = _numbers(path, doc, "affine", 3) if "affine" in doc else [1.0, 0.0, 0.0]
            pol = _numbers(path, doc, "pol")
            if not pol or pol[0] >= 0:
                raise _fail(
                    path, doc, "pol", "ascending coefficients with a negative constant term"
                )
            return OcamModel(
                _integer(path, doc, "width"),
                _integer(path, doc, "height"),
                pol=tuple(pol),
                invpol=tuple(_numbers(path, doc, "invpol")) if doc.get("invpol") else (),
                center_row=center[0],
                center_col=center[1],
                c=affine[0],
                d=affine[1],
                e=affine[2],
                source=path,
                **timing,
            )
        if model == "kannala_brandt":
            return KannalaBrandtModel(
                _integer(path, doc, "width"),
                _integer(path, doc, "height"),
                fx=_number(path, doc, "fx", positive=True),
                fy=_number(path, doc, "fy", positive=True),
                cx=_number(path, doc, "cx"),
                cy=_number(path, doc, "cy"),
                k1=_number(path, doc, "k1", 0.0),
                k2=_number(path, doc, "k2", 0.0),
                k3=_number(path, doc, "k3", 0.0),
                k4=_number(path, doc, "k4", 0.0),
                alpha=_number(path, doc, "alpha", 0.0),
                fov_deg=_number(path, doc, "fov_deg", positive=True)
                if doc.get("fov_deg") is not None
                else None,
                **timing,
            )
        if model == "equidistant":
            circle = doc.get("image_circle_px")
            return equidistant(
                _integer(path, doc, "width"),
                _integer(path, doc, "height"),
                fov_deg=_number(path, doc, "fov_deg", 185.0, positive=True),
                image_circle_px=_number(path, doc, "image_circle_px", positive=True)
                if circle is not None
                else None,
                **timing,
            )
        # opencv_fisheye
        w = _integer(path, doc, "width") if "width" in doc else None
        h = _integer(path, doc, "height") if "height" in doc else None
        return read_opencv_fisheye(resolve("calibration"), width=w, height=h, **timing)
    except ValueError as exc:
        if isinstance(exc, FormatError):
            raise
        raise _fail(path, doc, "model", str(exc)) from None
