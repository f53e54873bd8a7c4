"""The result every positioning method returns: :class:`Pose`.

A pose is the camera position (x, y and, when it can be had, z) in the site's world frame and the
camera heading: the rotation of the camera's x axis from the world x axis, counter-clockwise seen
from above (z up), in [-pi, pi). ``inliers``/``outliers`` are indices into the observation arrays
the method was given; :meth:`Pose.to_record` turns them into beacon IDs for the poses JSONL.

A method that cannot produce a trustworthy pose returns an *invalid* pose (``valid=False``) whose
``reason`` says why; its numeric fields are NaN and are written as ``null``.

``solution`` says which model produced the pose: ``"level"`` (azimuths of a level or
gravity-compensated camera: x, y, heading), ``"full-attitude"`` (x, y, z, heading and the camera
tilt from the rays) or ``"level-fallback: <reason>"`` (full attitude was asked for but the tilt
was not observable). ``tilt`` = (tilt_x, tilt_y) in the trajectory convention
R_world_from_camera = Rz(heading) Rx(tilt_x) Ry(tilt_y), when estimated. ``covariance`` is over
:attr:`Pose.covariance_axes`: (x, y, heading) and, with a tilt, (tilt_x, tilt_y).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

AXES = ("x", "y", "heading", "tilt_x", "tilt_y")


@dataclass
class Pose:
    """Camera pose estimate in world coordinates (metres, radians)."""

    x: float
    y: float
    z: float | None
    heading: float
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    outliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    residual_rms: float = math.nan
    valid: bool = True
    reason: str = ""
    method: str = ""
    solution: str = ""
    tilt: tuple[float, float] | None = None
    covariance: np.ndarray | None = None

    @property
    def covariance_axes(self) -> tuple[str, ...]:
        """Names of the rows/columns of :attr:`covariance`."""
        if self.covariance is None:
            return ()
        return AXES[: len(self.covariance)]

    @classmethod
    def invalid(cls, reason: str, method: str = "", n: int = 0) -> Pose:
        """A pose that could not be had, with the reason; all ``n`` observations are outliers."""
        return cls(
            x=math.nan,
            y=math.nan,
            z=None,
            heading=math.nan,
            inliers=np.zeros(0, dtype=int),
            outliers=np.arange(n, dtype=int),
            residual_rms=math.nan,
            valid=False,
            reason=reason,
            method=method,
        )

    @property
    def xy(self) -> np.ndarray:
        """Horizontal position as an array (2,)."""
        return np.array([self.x, self.y], dtype=float)

    def to_record(
        self, ids: Sequence[Any], frame: int | None = None, t: float | None = None
    ) -> dict[str, Any]:
        """The poses JSONL object ``{frame, t, x, y, z?, heading, method, inliers, outliers, ...}``.

        ``ids[i]`` is the beacon ID of observation ``i``; fields that cannot be had are ``None``.
        Also ``solution``, ``tilt`` ([tilt_x, tilt_y] or None) and ``covariance``
        (``{axes: [...], matrix: [[...]]}`` or None).
        """

        def num(v: float | None) -> float | None:
            if v is None or not math.isfinite(v) or not self.valid:
                return None
            return float(v)

        rec: dict[str, Any] = {"frame": frame, "t": t}
        rec["x"] = num(self.x)
        rec["y"] = num(self.y)
        rec["z"] = num(self.z)
        rec["heading"] = num(self.heading)
        rec["method"] = self.method
        rec["inliers"] = [_plain(ids[i]) for i in np.asarray(self.inliers, dtype=int)]
        rec["outliers"] = [_plain(ids[i]) for i in np.asarray(self.outliers, dtype=int)]
        rec["residual_rms"] = num(self.residual_rms)
        rec["solution"] = self.solution
        tilt = None if self.tilt is None else [num(v) for v in self.tilt]
        rec["tilt"] = tilt if tilt is not None and None not in tilt else None
        cov = self.covariance
        if self.valid and cov is not None and np.all(np.isfinite(cov)):
            rec["covariance"] = {
                "axes": list(self.covariance_axes),
                "matrix": [[float(v) for v in row] for row in np.asarray(cov)],
            }
        else:
            rec["covariance"] = None
        if not self.valid:
            rec["reason"] = self.reason
        return rec


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v
