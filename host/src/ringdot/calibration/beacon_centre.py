"""Beacon-centre compensation: where the imaged LED centre lies, not where the fixture centre
projects.

The detector reports the centroid of a beacon's blob. A fixture's dot disc and ring annulus
(:class:`ringdot.site.Geometry`, facing ``normal``) seen off axis through a fisheye is a distorted,
foreshortened shape whose centroid is not the image of the fixture's centre; the offset grows
with the fixture's size in the image (close, large, off-axis beacons), as the dissertation notes
for its real measurements (§6.3, §7.4), where it was left uncompensated. Here the offset is
computed from the fixture geometry: points spread over the lit area (dot and ring, equal radiance,
so the image is uniformly bright) are projected, each weighted by the image area of its surface
element (the determinant of the surface-to-image Jacobian, by central differences), and the
weighted mean pixel minus the centre's pixel is the offset to add to a prediction.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.site import Geometry

from .projection import project

_RADII = 4  # sample rings per lit area
_ANGLES = 12
_STEP = 1e-4  # metres, finite difference on the fixture plane


def _plane(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _samples(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(S, 2) points on the fixture plane (dot disc and ring annulus) and their areas."""
    pts, area = [], []
    for r0, r1 in (
        (0.0, geometry.dot_diameter / 2),
        (geometry.ring_inner / 2, geometry.ring_outer / 2),
    ):
        if r1 <= r0:
            continue
        edges = np.linspace(r0, r1, _RADII + 1)
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            r = 0.5 * (a + b)
            ang = (np.arange(_ANGLES) + 0.5) * 2 * np.pi / _ANGLES
            pts.append(np.column_stack([r * np.cos(ang), r * np.sin(ang)]))
            area.append(np.full(_ANGLES, np.pi * (b * b - a * a) / _ANGLES))
    return np.concatenate(pts), np.concatenate(area)


def centre_offsets(
    camera: CameraModel,
    rot: np.ndarray,
    centre: np.ndarray,
    frame: np.ndarray,
    points: np.ndarray,
    geometries: Sequence[Geometry],
) -> np.ndarray:
    """(K, 2) pixel offsets imaged centroid - projected centre of each observation (arguments as
    :func:`.projection.project`; ``geometries[k]`` the fixture of observation k). Zero where a
    sample falls outside the field of view."""
    k = len(points)
    out = np.zeros((k, 2))
    if k == 0:
        return out
    centre_px = project(camera, rot, centre, frame, points)
    groups: dict[tuple, list[int]] = {}
    for i, g in enumerate(geometries):
        key = (g.dot_diameter, g.ring_inner, g.ring_outer, *np.round(g.normal, 12))
        groups.setdefault(key, []).append(i)
    for rows in groups.values():
        g = geometries[rows[0]]
        local, area = _samples(g)
        e1, e2 = _plane(np.asarray(g.normal, dtype=float))
        rows = np.array(rows)
        s = len(local)
        base = points[rows][:, None, :] + local[:, :1] * e1 + local[:, 1:] * e2  # (R, S, 3)
        h1, h2 = _STEP * e1, _STEP * e2
        stacked = np.concatenate([base, base + h1, base - h1, base + h2, base - h2], axis=1)
        fr = np.repeat(frame[rows], 5 * s)
        uv = project(camera, rot, centre, fr, stacked.reshape(-1, 3)).reshape(len(rows), 5, s, 2)
        d1 = uv[:, 1] - uv[:, 2]  # central differences
        d2 = uv[:, 3] - uv[:, 4]
        w = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) * area  # image area
        ok = np.all(np.isfinite(uv), axis=(1, 3)) & np.isfinite(w)
        w = np.where(ok, w, 0.0)
        total = w.sum(axis=1)
        good = (total > 0) & ok.all(axis=1)
        mean = (
            np.einsum("rs,rsc->rc", w, np.nan_to_num(uv[:, 0])) / np.where(good, total, 1)[:, None]
        )
        out[rows[good]] = mean[good] - centre_px[rows[good]]
    return np.where(np.isfinite(out), out, 0.0)
