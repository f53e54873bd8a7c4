"""The planner's prediction checked against the estimator itself: RBL on simulated azimuths.

At each sample cell the camera takes random headings; the azimuths of the beacons in view get
the eq. 7.3 errors (uniform +-delta_alpha_d plus uniform +-atan2(W/2, D_i), as in the §7.3.1
study, :func:`ringdot.sim.montecarlo.rbl_measurements`) and :func:`ringdot.position.locate_rbl`
estimates the pose. The RMS of its 2D error is compared with the planner's expected 2D error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ringdot.position.rbl import locate_rbl
from ringdot.sim.montecarlo import RblStudyConfig, rbl_measurements

from .plan import OK, Plan
from .visibility import visible


@dataclass(frozen=True)
class CellCheck:
    cell: int
    predicted_2d: float
    measured_2d: float  # RMS over the valid poses
    predicted_heading: float
    measured_heading: float
    invalid: int  # trials where RBL gave no pose

    @property
    def ratio(self) -> float:
        return self.measured_2d / self.predicted_2d

    def to_json(self) -> dict[str, Any]:
        return {
            "cell": self.cell,
            "predicted_2d": self.predicted_2d,
            "measured_2d": self.measured_2d,
            "ratio": self.ratio,
            "predicted_heading_deg": math.degrees(self.predicted_heading),
            "measured_heading_deg": math.degrees(self.measured_heading),
            "invalid": self.invalid,
        }


def sample_cells(plan: Plan, count: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``count`` distinct cells the planner rates good."""
    good = np.flatnonzero(plan.coverage.status == OK)
    return np.sort(rng.choice(good, min(count, good.size), replace=False))


def check_cells(plan: Plan, cells: np.ndarray, trials: int = 200, seed: int = 1) -> list[CellCheck]:
    """Monte Carlo of RBL at the given cell indices of ``plan`` (see the module doc)."""
    rng = np.random.default_rng(seed)
    model = plan.config.error_model
    study = RblStudyConfig(
        delta_alpha_d_deg=math.degrees(model.delta_alpha_d), beacon_width=model.beacon_width
    )
    out = []
    for g in np.asarray(cells, dtype=int):
        cam = plan.cells[g]
        vis = visible(
            cam[None, :],
            plan.beacons,
            plan.off_axis_limit,
            plan.config.min_elevation,
            plan.obstacles,
        )[0]
        xyz = plan.beacons[vis]
        err2, head2, invalid = [], [], 0
        for _ in range(trials):
            heading = rng.uniform(-math.pi, math.pi)
            az = rbl_measurements(xyz, cam, heading, 0, study, rng)
            pose = locate_rbl(
                xyz, az, delta_alpha_d=model.delta_alpha_d, beacon_width=model.beacon_width
            )
            if not pose.valid:
                invalid += 1
                continue
            err2.append((pose.x - cam[0]) ** 2 + (pose.y - cam[1]) ** 2)
            head2.append(((pose.heading - heading + math.pi) % (2 * math.pi) - math.pi) ** 2)
        acc = plan.coverage.accuracy
        out.append(
            CellCheck(
                int(g),
                float(acc.error_2d[g]),
                float(math.sqrt(np.mean(err2))) if err2 else math.inf,
                float(acc.heading_error[g]),
                float(math.sqrt(np.mean(head2))) if head2 else math.inf,
                invalid,
            )
        )
    return out
