"""Centring and scaling of beacon coordinates, so RBL thresholds do not depend on the site size."""

from __future__ import annotations

import math

import numpy as np


class Normaliser:
    """xy -> (xy - c) / s with c the centroid and s the RMS distance from it (1 if all coincide)."""

    def __init__(self, xy: np.ndarray) -> None:
        xy = np.asarray(xy, dtype=float)
        if len(xy) <= 64:  # plain floats: cheaper than numpy for the single-frame path
            px, py = xy[:, 0].tolist(), xy[:, 1].tolist()
            n = len(px)
            cx, cy = sum(px) / n, sum(py) / n
            s = math.sqrt(
                sum((u - cx) ** 2 + (v - cy) ** 2 for u, v in zip(px, py, strict=True)) / n
            )
            self.c = np.array([cx, cy])
        else:
            self.c = xy.mean(axis=0)
            s = float(np.sqrt(np.mean(np.sum((xy - self.c) ** 2, axis=1))))
        self.s = s if s > 0 else 1.0

    def fwd(self, xy: np.ndarray) -> np.ndarray:
        return (np.asarray(xy, dtype=float) - self.c) / self.s

    def back_x(self, x):
        return x * self.s + self.c[0]

    def back_y(self, y):
        return y * self.s + self.c[1]
