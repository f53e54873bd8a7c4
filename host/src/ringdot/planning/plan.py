"""The site planner: where on the floor a layout positions well, and where to add beacons.

Over a grid of floor cells the planner finds the beacons a level camera sees
(:mod:`.visibility`), RBL's expected 2D and heading error there (:mod:`.accuracy`) and marks the
bad cells: fewer than 3 beacons in view, beacons in view on one line (minor-axis spread below
``collinear_spread``), or an expected 2D error above ``max_error`` (which includes a pose that is
not determined at all). Suggestions are greedy: among candidate ceiling points (a grid at the
beacons' ceiling height, not under an obstacle, not on an existing beacon) the one that turns the
most bad cells good is added, and the search repeats until no bad cell is left, no candidate helps
or ``max_suggestions`` are placed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.errors import ConfigError
from ringdot.formats.obstacles import Obstacle
from ringdot.position.error_model import AngularErrorModel

from .accuracy import Accuracy, GeometrySums, accuracy, geometry_sums
from .visibility import view_limit, visible

OK, TOO_FEW, COLLINEAR, POOR = 0, 1, 2, 3
STATUS_NAMES = {OK: "ok", TOO_FEW: "fewer than 3 beacons", COLLINEAR: "collinear", POOR: "poor"}


@dataclass(frozen=True)
class PlanConfig:
    """Planner settings (metres, radians)."""

    camera_height: float = 1.0
    grid_step: float = 0.5
    area: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax
    min_elevation: float = math.radians(10.0)
    max_error: float = 0.10  # expected 2D RMS error (m) above which a cell is poor
    collinear_spread: float = 0.10  # minor-axis std (m) of the beacons in view
    error_model: AngularErrorModel = field(default_factory=AngularErrorModel)
    candidate_step: float = 1.0
    ceiling_height: float | None = None  # of suggested beacons; default the beacons' median
    max_suggestions: int = 10
    min_beacon_distance: float = 0.5  # a suggestion keeps this far from every beacon

    def check(self) -> None:
        if not self.grid_step > 0 or not self.candidate_step > 0:
            raise ConfigError("grid and candidate steps must be positive")
        if not self.max_error > 0:
            raise ConfigError("the maximum error must be positive")
        if self.collinear_spread < 0 or self.max_suggestions < 0:
            raise ConfigError("collinear spread and suggestion count must not be negative")
        if self.area is not None and not (
            self.area[0] < self.area[2] and self.area[1] < self.area[3]
        ):
            raise ConfigError(f"area: expected xmin < xmax and ymin < ymax, got {self.area}")


@dataclass
class Coverage:
    """Per floor cell: beacons in view, the accuracy and the status code (OK, TOO_FEW, ...)."""

    in_view: np.ndarray
    accuracy: Accuracy
    status: np.ndarray

    @property
    def bad(self) -> np.ndarray:
        return self.status != OK

    def summary(self, cell_area: float) -> dict[str, Any]:
        ok = ~self.bad
        finite = self.accuracy.error_2d[ok]
        return {
            "cells": int(self.status.size),
            "bad_cells": int(self.bad.sum()),
            "bad_area_m2": float(self.bad.sum() * cell_area),
            "by_reason": {
                STATUS_NAMES[k]: int((self.status == k).sum()) for k in (TOO_FEW, COLLINEAR, POOR)
            },
            "error_2d_mean": float(finite.mean()) if finite.size else None,
            "error_2d_p90": float(np.percentile(finite, 90)) if finite.size else None,
            "heading_error_deg_mean": float(np.degrees(self.accuracy.heading_error[ok]).mean())
            if finite.size
            else None,
            "beacons_in_view_mean": float(self.in_view.mean()),
        }


@dataclass(frozen=True)
class Suggestion:
    position: np.ndarray
    fixes: int  # bad cells this beacon turns good (given the earlier suggestions)


@dataclass
class Plan:
    config: PlanConfig
    beacons: np.ndarray
    ids: list[Any]
    xs: np.ndarray
    ys: np.ndarray
    cells: np.ndarray  # (G, 3) camera positions, G = len(ys) * len(xs), row-major in y
    off_axis_limit: float
    coverage: Coverage
    suggestions: list[Suggestion]
    after: Coverage  # with every suggestion added
    obstacles: Sequence[Obstacle] = ()

    @property
    def cell_area(self) -> float:
        return self.config.grid_step**2

    def grid(self, values: np.ndarray) -> np.ndarray:
        """Per-cell values as an image (len(ys), len(xs))."""
        return np.asarray(values).reshape(len(self.ys), len(self.xs))

    def to_json(self) -> dict[str, Any]:
        return {
            "beacons": len(self.beacons),
            "grid_step": self.config.grid_step,
            "area": [float(self.xs[0]), float(self.ys[0]), float(self.xs[-1]), float(self.ys[-1])],
            "camera_height": self.config.camera_height,
            "view_limit_deg": math.degrees(self.off_axis_limit),
            "coverage": self.coverage.summary(self.cell_area),
            "suggestions": [
                {"position": [float(v) for v in s.position], "fixes": s.fixes}
                for s in self.suggestions
            ],
            "after_suggestions": self.after.summary(self.cell_area),
        }


def _status(sums: GeometrySums, acc: Accuracy, cfg: PlanConfig) -> np.ndarray:
    status = np.full(len(sums.count), OK, dtype=int)
    status[~(acc.error_2d <= cfg.max_error)] = POOR
    status[(sums.count >= 3) & (acc.spread < cfg.collinear_spread)] = COLLINEAR
    status[sums.count < 3] = TOO_FEW
    return status


def _coverage(sums: GeometrySums, height: np.ndarray, cfg: PlanConfig) -> Coverage:
    acc = accuracy(sums, height)
    return Coverage(sums.count.astype(int), acc, _status(sums, acc, cfg))


def _floor(beacons: np.ndarray, cfg: PlanConfig) -> tuple[np.ndarray, np.ndarray]:
    if cfg.area is not None:
        x0, y0, x1, y1 = cfg.area
    else:
        x0, y0 = beacons[:, :2].min(axis=0)
        x1, y1 = beacons[:, :2].max(axis=0)
    xs = np.arange(x0, x1 + 1e-9, cfg.grid_step)
    ys = np.arange(y0, y1 + 1e-9, cfg.grid_step)
    return xs, ys


def _candidates(
    beacons: np.ndarray, xs: np.ndarray, ys: np.ndarray, cfg: PlanConfig, obstacles
) -> np.ndarray:
    z = cfg.ceiling_height if cfg.ceiling_height is not None else float(np.median(beacons[:, 2]))
    cx = np.arange(xs[0], xs[-1] + 1e-9, cfg.candidate_step)
    cy = np.arange(ys[0], ys[-1] + 1e-9, cfg.candidate_step)
    gx, gy = np.meshgrid(cx, cy)
    cand = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    keep = np.ones(len(cand), dtype=bool)
    for box in obstacles:
        keep &= ~(
            (cand[:, 0] >= box.lo[0])
            & (cand[:, 0] <= box.hi[0])
            & (cand[:, 1] >= box.lo[1])
            & (cand[:, 1] <= box.hi[1])
        )
    if len(beacons):
        near = np.hypot(
            cand[:, None, 0] - beacons[None, :, 0], cand[:, None, 1] - beacons[None, :, 1]
        )
        keep &= near.min(axis=1) >= cfg.min_beacon_distance
    return cand[keep]


def plan_site(
    beacons: np.ndarray,
    camera: CameraModel,
    config: PlanConfig | None = None,
    obstacles: Sequence[Obstacle] = (),
    ids: Sequence[Any] | None = None,
) -> Plan:
    """Coverage of the layout ``beacons`` (N, 3) and the suggested additional beacons."""
    cfg = config or PlanConfig()
    cfg.check()
    b = np.asarray(beacons, dtype=float).reshape(-1, 3)
    if len(b) == 0:
        raise ConfigError("the site has no beacons to plan with")
    xs, ys = _floor(b, cfg)
    gx, gy = np.meshgrid(xs, ys)
    cells = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, cfg.camera_height)])
    limit = view_limit(camera)
    ceiling = cfg.ceiling_height if cfg.ceiling_height is not None else float(np.median(b[:, 2]))
    height = np.full(len(cells), max(ceiling - cfg.camera_height, 1e-3))
    if not ceiling > cfg.camera_height:
        raise ConfigError(
            f"camera height {cfg.camera_height} m: expected below the ceiling ({ceiling:.3g} m)"
        )

    def sums_of(points_b: np.ndarray, rows: np.ndarray | None = None) -> GeometrySums:
        pts = cells if rows is None else cells[rows]
        vis = visible(pts, points_b, limit, cfg.min_elevation, obstacles)
        return geometry_sums(pts, points_b, vis, cfg.error_model)

    sums = sums_of(b)
    coverage = _coverage(sums, height, cfg)
    suggestions: list[Suggestion] = []
    current, status = sums, coverage.status.copy()
    candidates = _candidates(b, xs, ys, cfg, obstacles)
    seen = visible(cells, candidates, limit, cfg.min_elevation, obstacles)  # (G, K)
    alive = np.ones(len(candidates), dtype=bool)
    while len(suggestions) < cfg.max_suggestions and (status != OK).any() and alive.any():
        best, best_fix = -1, 0
        for k in np.flatnonzero(alive):
            c = candidates[k]
            rows = np.flatnonzero(seen[:, k] & (status != OK))
            if rows.size <= best_fix:
                continue  # cannot beat the best even if it fixed every bad cell it sees
            trial = current.take(rows) + geometry_sums(
                cells[rows], c[None, :], np.ones((rows.size, 1), bool), cfg.error_model
            )
            fixed = int((_status(trial, accuracy(trial, height[rows]), cfg) == OK).sum())
            if fixed > best_fix:
                best, best_fix = k, fixed
        if best < 0:
            break
        c = candidates[best]
        current = current + geometry_sums(cells, c[None, :], seen[:, [best]], cfg.error_model)
        status = _status(current, accuracy(current, height), cfg)
        suggestions.append(Suggestion(c.copy(), best_fix))
        alive &= (
            np.hypot(candidates[:, 0] - c[0], candidates[:, 1] - c[1]) >= cfg.min_beacon_distance
        )
    after = _coverage(current, height, cfg) if suggestions else coverage
    return Plan(
        cfg,
        b,
        list(ids) if ids is not None else list(range(len(b))),
        xs,
        ys,
        cells,
        limit,
        coverage,
        suggestions,
        after,
        obstacles,
    )
