"""``ringdot plan``: coverage and expected accuracy of a site layout, bad zones, beacons to add."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ringdot.cli.outputs import writes
from ringdot.errors import ConfigError


def register(reg: Any) -> None:
    p = reg.command(
        "plan",
        "site planner: beacons in view, expected RBL error over the floor, zones with too few or"
        " collinear beacons, suggested extra beacons",
        run,
    )
    p.add_argument("--site", required=True, metavar="S", help="site.yaml with the beacons")
    p.add_argument("--camera-model", required=True, metavar="C", help="camera.yaml (field of view)")
    p.add_argument("--camera-height", type=float, default=1.0, help="camera above the floor (m)")
    p.add_argument(
        "--ceiling-obstacles", metavar="F", help="YAML boxes that block sight and mounting"
    )
    p.add_argument(
        "--area", metavar="X0,Y0,X1,Y1", help="floor rectangle (default: the beacons' extent)"
    )
    p.add_argument("--grid-step", type=float, default=0.5, help="floor cell size (m)")
    p.add_argument(
        "--min-elevation-deg", type=float, default=10.0, help="lowest usable beacon elevation"
    )
    p.add_argument(
        "--max-error", type=float, default=0.10, help="2D RMS error (m) above which a cell is poor"
    )
    p.add_argument(
        "--collinear-spread",
        type=float,
        default=0.10,
        help="beacons in view closer than this (m) to one line are collinear",
    )
    p.add_argument("--angle-error-deg", type=float, default=0.4, help="d_alpha_d (eq. 7.1)")
    p.add_argument("--beacon-width", type=float, default=0.03, help="W of eq. 7.2 (m)")
    p.add_argument("--suggest", type=int, default=10, help="at most this many extra beacons")
    p.add_argument("--candidate-step", type=float, default=1.0, help="candidate spacing (m)")
    p.add_argument("--ceiling-height", type=float, help="height of new beacons (default median)")
    p.add_argument(
        "--monte-carlo",
        type=int,
        default=0,
        metavar="N",
        help="check the prediction with RBL on N good cells",
    )
    p.add_argument("--trials", type=int, default=200, help="Monte Carlo trials per cell")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--plot", metavar="plan.png", help="write the map")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")


def _area(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"--area: expected X0,Y0,X1,Y1 (4 numbers), got {text!r}")
    return vals[0], vals[1], vals[2], vals[3]


@writes("--plot")
def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ringdot.camera import load as load_camera
    from ringdot.formats.obstacles import read_obstacles
    from ringdot.formats.site import read_site
    from ringdot.planning import PlanConfig, check_cells, plan_site, sample_cells
    from ringdot.position.error_model import AngularErrorModel

    if args.angle_error_deg < 0 or args.beacon_width < 0:
        raise ConfigError("--angle-error-deg and --beacon-width must not be negative")
    if args.monte_carlo < 0 or args.trials < 1:
        raise ConfigError("--monte-carlo must be >= 0 and --trials >= 1")
    config = PlanConfig(
        camera_height=args.camera_height,
        grid_step=args.grid_step,
        area=_area(args.area),
        min_elevation=math.radians(args.min_elevation_deg),
        max_error=args.max_error,
        collinear_spread=args.collinear_spread,
        error_model=AngularErrorModel(math.radians(args.angle_error_deg), args.beacon_width),
        candidate_step=args.candidate_step,
        ceiling_height=args.ceiling_height,
        max_suggestions=args.suggest,
    )
    config.check()
    site = read_site(args.site)
    camera = load_camera(args.camera_model)
    obstacles = read_obstacles(args.ceiling_obstacles) if args.ceiling_obstacles else []
    plan = plan_site(site.positions(), camera, config, obstacles, ids=site.ids)
    out = plan.to_json()
    if args.monte_carlo:
        cells = sample_cells(plan, args.monte_carlo, np.random.default_rng(args.seed))
        checks = check_cells(plan, cells, args.trials, args.seed)
        out["monte_carlo"] = [c.to_json() for c in checks]
    if args.plot:
        from ringdot.planning.plot import plot_plan

        plot_plan(plan, args.plot)
    if args.json:
        from ringdot.cli.main import print_json

        print_json(out)
        return 0
    cov, after = out["coverage"], out["after_suggestions"]
    print(
        f"{cov['bad_cells']}/{cov['cells']} floor cells bad ({cov['bad_area_m2']:.1f} m²:"
        + ", ".join(f" {n} {k}" for k, n in cov["by_reason"].items())
        + f"); {len(plan.suggestions)} suggested beacon(s) leave {after['bad_cells']} bad"
    )
    for k, s in enumerate(out["suggestions"], 1):
        x, y, z = s["position"]
        print(f"  +{k}: ({x:.2f}, {y:.2f}, {z:.2f}) fixes {s['fixes']} cells")
    for c in out.get("monte_carlo", []):
        print(
            f"  cell {c['cell']}: predicted {c['predicted_2d'] * 100:.2f} cm,"
            f" RBL Monte Carlo {c['measured_2d'] * 100:.2f} cm (x{c['ratio']:.2f})"
        )
    return 0
