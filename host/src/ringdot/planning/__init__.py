"""The site planner (``ringdot plan``): beacons in view, RBL's expected error over the floor, bad
zones (too few beacons, collinear beacons, poor geometry) and suggested extra beacons; checked
against a Monte Carlo of RBL itself."""

from .monte_carlo import CellCheck, check_cells, sample_cells
from .plan import STATUS_NAMES, Coverage, Plan, PlanConfig, Suggestion, plan_site

__all__ = [
    "STATUS_NAMES",
    "CellCheck",
    "Coverage",
    "Plan",
    "PlanConfig",
    "Suggestion",
    "check_cells",
    "plan_site",
    "sample_cells",
]
