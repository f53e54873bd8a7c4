"""IMU CSV: inertial samples in the camera's time base, for ``ringdot run|decode|locate --imu``.

One header line, then one row per sample; three layouts::

    t,ax,ay,az                  accelerometer only
    t,ax,ay,az,gx,gy,gz         accelerometer and gyroscope
    t,tilt_x,tilt_y             an attitude the IMU already computed (gravity direction only)

``t`` seconds in the camera's time base (the frames' ``t``; a constant offset is the
``--imu-offset`` option); ``ax, ay, az`` the specific force in m/s^2 as accelerometers report it
(+9.81 along the IMU's up axis at rest); ``gx, gy, gz`` angular rate in rad/s; all in the IMU's
own axes (the camera-to-IMU rotation is ``imu_rotation`` in camera.yaml, read by
:func:`read_imu_rotation`). ``tilt_x, tilt_y``
(radians) are the IMU's tilt in the trajectory convention R = Rz(heading) Rx(tilt_x) Ry(tilt_y)
(:mod:`ringdot.sim.trajectory`).

Reader rules: ``#`` lines and blank lines are ignored; the header is one of the three above
(spaces around names allowed); every row has the header's number of comma-separated finite
numbers; ``t`` strictly increasing; accelerations not all zero in a row; at least one row and at
most :data:`MAX_ROWS`; the text rules of :mod:`ringdot.formats._text` (UTF-8, no NUL bytes,
bounded lines), streamed.

camera.yaml ``imu_rotation``: three rows of three finite numbers, R_camera_from_imu (its columns
are the IMU's axes in the camera frame), orthonormal with determinant +1 within 1e-3; absent: the
IMU's axes are the camera's.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ringdot.errors import FormatError
from ringdot.fileio import write_text
from ringdot.formats._csv import read_table
from ringdot.formats._text import show
from ringdot.formats._yaml import line_of
from ringdot.formats.camera import read_camera_doc

ACCEL = ("t", "ax", "ay", "az")
GYRO = ("gx", "gy", "gz")
TILT = ("t", "tilt_x", "tilt_y")
LAYOUTS = (ACCEL, ACCEL + GYRO, TILT)
MAX_LINE = 4096
MAX_ROWS = 5_000_000  # about 7 h at 200 Hz


@dataclass(frozen=True, eq=False)
class ImuSamples:
    """The samples of one IMU CSV: ``accel`` (N, 3) with optional ``gyro`` (N, 3), or ``tilt``
    (N, 2); times ``t`` (N,) strictly increasing."""

    t: np.ndarray
    accel: np.ndarray | None = None
    gyro: np.ndarray | None = None
    tilt: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if n < 1 or (self.accel is None) == (self.tilt is None):
            raise ValueError("IMU samples: need times and either accelerations or tilts")
        if self.gyro is not None and self.accel is None:
            raise ValueError("IMU samples: a gyroscope needs the accelerometer")
        for name, cols in (("accel", 3), ("gyro", 3), ("tilt", 2)):
            a = getattr(self, name)
            if a is not None and a.shape != (n, cols):
                raise ValueError(f"IMU samples: {name} must be ({n}, {cols}), got {a.shape}")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("IMU samples: times must be strictly increasing")

    @property
    def columns(self) -> tuple[str, ...]:
        if self.tilt is not None:
            return TILT
        return ACCEL + (GYRO if self.gyro is not None else ())

    def table(self) -> np.ndarray:
        """(N, columns) array in the order of :attr:`columns`."""
        parts = [self.t[:, None]]
        parts += [a for a in (self.accel, self.gyro, self.tilt) if a is not None]
        return np.hstack(parts)


def _nonzero_force(header: tuple[str, ...], vals: list[float]) -> str | None:
    if header[1] == "ax" and not any(vals[1:4]):
        return "ax, ay, az: expected a non-zero specific force"
    return None


def read_imu(path: str | os.PathLike) -> ImuSamples:
    """Read an IMU CSV (rules in the module doc)."""
    header, data = read_table(
        path,
        LAYOUTS,
        max_line=MAX_LINE,
        max_rows=MAX_ROWS,
        row_check=_nonzero_force,
        row_name="sample",
    )
    t = data[:, 0].copy()
    if header == TILT:
        return ImuSamples(t=t, tilt=data[:, 1:3].copy())
    gyro = data[:, 4:7].copy() if len(header) == 7 else None
    return ImuSamples(t=t, accel=data[:, 1:4].copy(), gyro=gyro)


def write_imu(samples: ImuSamples, path: str | os.PathLike) -> None:
    """Write an IMU CSV atomically (the layout of the samples' columns)."""
    lines = [",".join(samples.columns)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in samples.table()]
    write_text(path, "\n".join(lines) + "\n")


def read_imu_rotation(camera_path: str | os.PathLike) -> np.ndarray | None:
    """R_camera_from_imu from camera.yaml's ``imu_rotation`` (module doc), or None without it
    (also for the calibration formats that are not camera.yaml)."""
    src = str(camera_path)
    doc = read_camera_doc(camera_path)
    if doc is None or doc.get("imu_rotation") is None:
        return None
    val = doc["imu_rotation"]

    def fail(what: str) -> FormatError:
        line = line_of(doc, "imu_rotation")
        if line is None:
            return FormatError(src, "imu_rotation", what)
        return FormatError(src, line, f"imu_rotation: {what}")

    ok = (
        isinstance(val, list)
        and len(val) == 3
        and all(
            isinstance(row, list)
            and len(row) == 3
            and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in row
            )
            for row in val
        )
    )
    if not ok:
        raise fail(f"expected 3 rows of 3 finite numbers, got {show(val)}")
    rot = np.array(val, dtype=float)
    if not (np.allclose(rot.T @ rot, np.eye(3), atol=1e-3) and np.linalg.det(rot) > 0):
        raise fail("expected a rotation (orthonormal rows, determinant +1)")
    return rot
