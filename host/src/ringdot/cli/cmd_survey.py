"""``ringdot survey refine``: positions of new or badly surveyed beacons from a drive, the trusted
beacons held fixed (auto-registration)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ringdot.cli.outputs import writes
from ringdot.errors import ConfigError


def register(reg: Any) -> None:
    p = reg.subcommand(
        "survey",
        "refine",
        "estimate new or badly surveyed beacons from a drive (the others held fixed)",
        run,
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", metavar="V", help="video of the drive (decoded and identified)")
    src.add_argument("--detections", metavar="D", help="detections JSONL of the drive")
    p.add_argument("--site", required=True, metavar="S", help="site.yaml to refine")
    p.add_argument("--camera-model", required=True, metavar="C", help="calibrated camera file")
    p.add_argument("--out", required=True, metavar="site_refined.yaml", help="refined site file")
    p.add_argument(
        "--beacons", default="", metavar="IDS", help="also estimate these beacons (comma separated)"
    )
    p.add_argument(
        "--no-auto",
        action="store_true",
        help="do not estimate beacons just because RBL keeps rejecting them",
    )
    p.add_argument("--pixel-std", type=float, default=0.3, help="centroid noise (px)")
    p.add_argument(
        "--survey-std",
        type=float,
        metavar="M",
        help="network adjustment: estimate every seen beacon, each with its surveyed position as"
        " a prior of this std per axis (metres; e.g. 0.012 for a +-2 cm survey); none held fixed",
    )
    p.add_argument("--plot", metavar="PNG", help="map of the moved and new beacons")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def _ids(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigError(f"--beacons: expected comma-separated beacon IDs, got {text!r}") from None


@writes("--out", "--plot")
def run(args: argparse.Namespace) -> int:
    from ringdot.calibration import SurveyOptions, load_drive, refine_survey
    from ringdot.camera import load as load_camera
    from ringdot.formats.site import read_site, write_site

    if not args.pixel_std > 0:
        raise ConfigError("--pixel-std must be positive")
    if args.survey_std is not None and not (math.isfinite(args.survey_std) and args.survey_std > 0):
        raise ConfigError("--survey-std must be a positive number of metres")
    opts = SurveyOptions(
        refine=_ids(args.beacons),
        auto=not args.no_auto,
        pixel_std=args.pixel_std,
        survey_std=args.survey_std,
    )
    site = read_site(args.site)
    camera = load_camera(args.camera_model)
    drive = load_drive(
        site, camera, video=args.video, detections=args.detections, include_unknown=True
    )
    result = refine_survey(drive, site, camera, opts)
    write_site(result.site, args.out)
    if args.plot:
        from ringdot.calibration.plot import plot_survey

        plot_survey(result, args.plot)
    report = result.to_json()
    if args.json:
        from ringdot.cli.main import print_json

        print_json(report)
        return 0
    print(
        f"{result.frames} frames, {len(result.fixed)} beacons fixed, {len(result.beacons)}"
        f" estimated -> {args.out}"
    )
    for b in result.beacons:
        x, y, z = b.position
        sx, sy, sz = b.std * 100
        moved = "new" if b.site_position is None else f"moved {b.shift * 100:.1f} cm"
        print(
            f"  {b.id}: ({x:.3f}, {y:.3f}, {z:.3f}) m +- ({sx:.2f}, {sy:.2f}, {sz:.2f}) cm,"
            f" {moved} ({b.reason})"
        )
    for i, why in result.skipped.items():
        print(f"  {i}: not estimated: {why}")
    return 0
