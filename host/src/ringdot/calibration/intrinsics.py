"""The camera parameters calibration adjusts, for each model kind, as one small vector.

``p = (du, dv, ln s, ln a)``: the principal point moved by (du, dv) pixels (u = column), the
focal length scaled by s and the row/column aspect by a. For Kannala-Brandt (also what an
equidistant or OpenCV fisheye file loads as) that is cx + du, cy + dv, fx s, fy s a. For OCamCalib,
the centre moves the same way; an image scaled by s about its centre keeps every ray if the direct
polynomial's coefficients become pol_k s^(1-k) and the inverse one's invpol_k s; the aspect
scales the affine row terms c and d.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ringdot.camera.kannala_brandt import KannalaBrandtModel
from ringdot.camera.model import CameraModel
from ringdot.camera.ocam import OcamModel
from ringdot.errors import ConfigError

NAMES = ("du", "dv", "ln_scale", "ln_aspect")


def supported(camera: CameraModel) -> None:
    if not isinstance(camera, (KannalaBrandtModel, OcamModel)):
        raise ConfigError(
            f"camera calibration supports Kannala-Brandt, equidistant, OpenCV fisheye and OCamCalib"
            f" models, not {type(camera).__name__}"
        )


def adjusted(
    camera: CameraModel, p: np.ndarray, mount_tilt: tuple[float, float] | None = None
) -> CameraModel:
    """``camera`` with the adjustment ``p`` (see the module doc) and, if given, a mount tilt."""
    du, dv, ls, la = (float(v) for v in p)
    s, a = math.exp(ls), math.exp(la)
    mount = camera.mount_tilt if mount_tilt is None else tuple(float(v) for v in mount_tilt)
    if isinstance(camera, KannalaBrandtModel):
        return replace(
            camera,
            cx=camera.cx + du,
            cy=camera.cy + dv,
            fx=camera.fx * s,
            fy=camera.fy * s * a,
            mount_tilt=mount,
        )
    if isinstance(camera, OcamModel):
        return replace(
            camera,
            center_col=camera.center_col + du,
            center_row=camera.center_row + dv,
            pol=tuple(c * s ** (1 - k) for k, c in enumerate(camera.pol)),
            invpol=tuple(c * s for c in camera.invpol),
            c=camera.c * a,
            d=camera.d * a,
            mount_tilt=mount,
        )
    supported(camera)
    raise AssertionError("unreachable")


def principal_point(camera: CameraModel) -> tuple[float, float]:
    """(u, v) of the optical axis."""
    if isinstance(camera, KannalaBrandtModel):
        return camera.cx, camera.cy
    if isinstance(camera, OcamModel):
        return camera.center_col, camera.center_row
    supported(camera)
    raise AssertionError("unreachable")
