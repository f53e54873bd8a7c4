"""Settings of a live camera (``--camera N``): what camera.yaml asks for, set through OpenCV's V4L2
properties, read back and reported.

These codes need a fixed exposure: auto-exposure changes S (eq. 2.3–2.5) and the levels the
thresholds were set for, so it is switched off first. Exposure is V4L2's ``exposure_absolute``,
in units of 100 µs. Frames are read as the sensor delivers them: grey (``GREY`` pixel format when
the device has it) and without OpenCV's colour conversion (``CAP_PROP_CONVERT_RGB`` off; a YUYV
frame then arrives as luma + chroma bytes and the luma is used).

Every setting is read back after all were written (a device may change one when another is set,
e.g. the frame rate after the exposure); a setting the device refused or changed is reported as a
warning, never silently kept.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any

import cv2

V4L2_EXPOSURE_UNIT_S = 100e-6
"""V4L2 ``exposure_absolute`` counts 100 µs."""
V4L2_MANUAL_EXPOSURE = 1.0
"""``CAP_PROP_AUTO_EXPOSURE`` value of V4L2_EXPOSURE_MANUAL (OpenCV's V4L2 backend)."""
RELATIVE_TOLERANCE = 0.02


@dataclass(frozen=True)
class SettingReport:
    """One setting: what was asked, what the device reports afterwards."""

    name: str
    asked: float
    got: float | None
    """Read back in the same unit as ``asked`` (None: the device does not report it)."""

    @property
    def applied(self) -> bool:
        if self.got is None or not math.isfinite(self.got):
            return False
        if self.name == "auto_exposure":  # V4L2 reports 1, the old DC1394 mapping 0.25
            return self.got in (V4L2_MANUAL_EXPOSURE, 0.25)
        if self.name == "exposure_s":  # one V4L2 unit of rounding
            return abs(self.got - self.asked) <= max(
                V4L2_EXPOSURE_UNIT_S / 2 + 1e-12, RELATIVE_TOLERANCE * self.asked
            )
        return abs(self.got - self.asked) <= RELATIVE_TOLERANCE * max(abs(self.asked), 1.0)

    def describe(self) -> str:
        got = "nothing" if self.got is None else f"{self.got:g}"
        return f"{self.name} {self.asked:g} asked, the device reports {got}"


def requested_settings(camera: Any) -> dict[str, float]:
    """The settings camera.yaml gives for a live camera: width, height, fps, exposure_s and, when
    set, gain (a :class:`~ringdot.camera.model.CameraModel`)."""
    out = {
        "width": float(camera.width),
        "height": float(camera.height),
        "fps": float(camera.fps),
        "exposure_s": float(camera.exposure_s),
    }
    if getattr(camera, "gain", None) is not None:
        out["gain"] = float(camera.gain)
    return out


_PROPS = {
    "width": cv2.CAP_PROP_FRAME_WIDTH,
    "height": cv2.CAP_PROP_FRAME_HEIGHT,
    "fps": cv2.CAP_PROP_FPS,
    "exposure_s": cv2.CAP_PROP_EXPOSURE,
    "gain": cv2.CAP_PROP_GAIN,
}
_SCALE = {"exposure_s": V4L2_EXPOSURE_UNIT_S}


def apply_settings(cap: Any, asked: dict[str, float]) -> list[SettingReport]:
    """Set ``asked`` on an open ``cv2.VideoCapture`` (or anything with its ``set``/``get``) and
    return one report per setting, auto-exposure and colour conversion included."""
    cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"GREY"))
    reports_extra: list[SettingReport] = []
    if "exposure_s" in asked:
        cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, V4L2_MANUAL_EXPOSURE)
    for name in ("width", "height", "fps", "exposure_s", "gain"):
        if name in asked:
            cap.set(_PROPS[name], asked[name] / _SCALE.get(name, 1.0))
    if "exposure_s" in asked:
        reports_extra.append(
            SettingReport(
                "auto_exposure", V4L2_MANUAL_EXPOSURE, _get(cap, cv2.CAP_PROP_AUTO_EXPOSURE)
            )
        )
    reports_extra.append(SettingReport("convert_rgb", 0.0, _get(cap, cv2.CAP_PROP_CONVERT_RGB)))
    reports = []
    for name in ("width", "height", "fps", "exposure_s", "gain"):
        if name in asked:
            got = _get(cap, _PROPS[name])
            reports.append(
                SettingReport(
                    name, asked[name], None if got is None else got * _SCALE.get(name, 1.0)
                )
            )
    return reports + reports_extra


def _get(cap: Any, prop: int) -> float | None:
    """A property as the device reports it; None when it reports nothing (OpenCV gives 0 or −1
    for a property the backend does not know)."""
    try:
        v = float(cap.get(prop))
    except (TypeError, ValueError, cv2.error):
        return None
    return v if math.isfinite(v) and v != -1.0 else None


def warn_unapplied(where: str, reports: list[SettingReport]) -> list[str]:
    """One ``ringdot: warning:`` line on stderr per setting the device did not take; returns the
    lines."""
    lines = [
        f"ringdot: warning: {where}: {r.describe()} (the device ignored or changed it)"
        for r in reports
        if not r.applied
    ]
    for line in lines:
        sys.stderr.write(line + "\n")
    sys.stderr.flush()
    return lines
