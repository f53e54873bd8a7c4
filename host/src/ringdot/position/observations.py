"""Input checking shared by the positioning methods.

Every ``locate_*`` function takes beacon positions (N, 3), azimuths (N,) and optional elevations
(N,) plus optional beacon IDs. :func:`prepare` validates shapes, drops observations whose azimuth
(or position) is not finite (they are reported as outliers), and refuses duplicate IDs, so the
methods themselves only ever see clean arrays. It never raises on bad *values*: it returns the
reason instead, which the caller turns into an invalid :class:`~ringdot.position.pose.Pose`.
Wrong *shapes* are programming errors and raise ``ValueError``.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class Observations:
    """Clean observations: row ``k`` of the arrays is the caller's observation ``keep[k]``."""

    xyz: np.ndarray  # (M, 3)
    azimuth: np.ndarray  # (M,)
    elevation: np.ndarray | None  # (M,) or None; may hold NaN for rays without elevation
    keep: np.ndarray  # (M,) int indices into the caller's arrays
    dropped: np.ndarray  # indices of observations dropped as unusable
    n_total: int

    def to_caller(self, rows: np.ndarray) -> np.ndarray:
        """Translate row indices of the clean arrays back to the caller's indices."""
        return self.keep[np.asarray(rows, dtype=int)]

    def outliers_of(self, inlier_rows: np.ndarray) -> np.ndarray:
        """Caller indices of everything that is not an inlier (including dropped observations)."""
        mask = np.ones(self.n_total, dtype=bool)
        mask[self.to_caller(inlier_rows)] = False
        return np.flatnonzero(mask)


def prepare(
    beacons_xyz: Any,
    azimuths: Any,
    elevations: Any = None,
    ids: Sequence[Any] | None = None,
    min_count: int = 3,
) -> tuple[Observations | None, str]:
    """Validate and clean one frame's observations; return ``(obs, "")`` or ``(None, reason)``."""
    xyz = np.asarray(beacons_xyz, dtype=float)
    az = np.asarray(azimuths, dtype=float).reshape(-1)
    if xyz.ndim != 2 or xyz.shape[1] not in (2, 3) or xyz.shape[0] != az.shape[0]:
        raise ValueError(
            f"beacons_xyz must be (N, 3) matching azimuths (N,), got {xyz.shape} and {az.shape}"
        )
    if xyz.shape[1] == 2:
        xyz = np.column_stack([xyz, np.zeros(len(xyz))])
    el = None
    if elevations is not None:
        el = np.asarray(elevations, dtype=float).reshape(-1)
        if el.shape != az.shape:
            raise ValueError(f"elevations must be (N,) like azimuths, got {el.shape}")
    n = az.shape[0]
    if ids is not None:
        ids = list(ids)
        if len(ids) != n:
            raise ValueError(f"ids must have {n} entries, got {len(ids)}")
        seen: set[Any] = set()
        for i in ids:
            if i in seen:
                return None, f"duplicate beacon id {i!r} in one frame"
            seen.add(i)
    finite = np.isfinite(az) & np.all(np.isfinite(xyz[:, :2]), axis=1)
    keep = np.flatnonzero(finite)
    dropped = np.flatnonzero(~finite)
    if keep.size < min_count:
        extra = (
            f" ({dropped.size} with non-finite angle or position dropped)" if dropped.size else ""
        )
        return None, f"{keep.size} usable beacon observation(s), at least {min_count} needed{extra}"
    obs = Observations(
        xyz=xyz[keep],
        azimuth=az[keep],
        elevation=None if el is None else el[keep],
        keep=keep,
        dropped=dropped,
        n_total=n,
    )
    return obs, ""


def height_from_elevations(
    xyz: np.ndarray, elevation: np.ndarray | None, cx: float, cy: float, rows: np.ndarray
) -> float | None:
    """Camera height from the elevations of beacons ``rows`` seen from (cx, cy) (§6, last step).

    A beacon at horizontal distance D seen at elevation e is ``D tan e`` above the camera, so the
    camera is at ``z_j - D_j tan e_j``; the median over beacons with a finite elevation is returned
    (None when there is none).
    """
    if elevation is None:
        return None
    limit = math.radians(89.9)
    heights = []
    for k in np.asarray(rows, dtype=int).tolist():
        e = float(elevation[k])
        if math.isfinite(e) and abs(e) < limit:
            px, py, pz = xyz[k].tolist()
            heights.append(pz - math.hypot(px - cx, py - cy) * math.tan(e))
    if not heights:
        return None
    return float(statistics.median(heights))
