"""``ringdot calibrate camera``: refine a camera file (principal point, focal scale, aspect, mount
tilt) from a drive under surveyed beacons."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ringdot.cli.outputs import writes
from ringdot.errors import ConfigError

FIXABLE = {
    "principal-point": ("du", "dv"),
    "scale": ("ln_scale",),
    "aspect": ("ln_aspect",),
    "mount": ("mount_tilt_x", "mount_tilt_y"),
    "height": ("height",),
}


def register(reg: Any) -> None:
    p = reg.subcommand(
        "calibrate",
        "camera",
        "bundle adjustment of principal point, focal scale, aspect and mount tilt from a drive",
        run,
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", metavar="V", help="video of the drive (decoded and identified)")
    src.add_argument("--detections", metavar="D", help="detections JSONL of the drive")
    p.add_argument("--site", required=True, metavar="S", help="site.yaml with surveyed beacons")
    p.add_argument("--camera-model", required=True, metavar="C", help="camera file to refine")
    p.add_argument("--out", required=True, metavar="refined.yaml", help="refined camera.yaml")
    p.add_argument("--plot", metavar="PNG", help="reprojection residuals before/after")
    p.add_argument("--truth", metavar="T", help="ground-truth JSONL: pose errors before/after")
    p.add_argument("--pixel-std", type=float, default=0.3, help="centroid noise (px)")
    p.add_argument(
        "--vehicle-tilt-std-deg", type=float, default=0.2, help="the vehicle's rocking (deg)"
    )
    p.add_argument(
        "--fix",
        default="",
        metavar="LIST",
        help=f"keep these as in the input: {', '.join(FIXABLE)} (comma separated)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def _fit(text: str) -> tuple[str, ...]:
    from ringdot.calibration.camera_fit import GLOBALS

    fixed: set[str] = set()
    for name in filter(None, (v.strip() for v in text.split(","))):
        if name not in FIXABLE:
            raise ConfigError(f"--fix: expected some of {', '.join(FIXABLE)}, got {name!r}")
        fixed |= set(FIXABLE[name])
    return tuple(g for g in GLOBALS if g not in fixed)


@writes("--out", "--plot")
def run(args: argparse.Namespace) -> int:
    from ringdot.calibration import CalibrationOptions, calibrate_camera, load_drive
    from ringdot.camera import load as load_camera
    from ringdot.formats.camera import write_camera
    from ringdot.formats.site import read_site

    if not args.pixel_std > 0 or not args.vehicle_tilt_std_deg > 0:
        raise ConfigError("--pixel-std and --vehicle-tilt-std-deg must be positive")
    opts = CalibrationOptions(
        pixel_std=args.pixel_std,
        vehicle_tilt_std=math.radians(args.vehicle_tilt_std_deg),
        fit=_fit(args.fix),
    )
    site = read_site(args.site)
    camera = load_camera(args.camera_model)
    drive = load_drive(site, camera, video=args.video, detections=args.detections)
    cal = calibrate_camera(drive, site, camera, opts)
    report = cal.to_json()
    if args.truth:
        from ringdot.calibration.pose_check import compare_poses
        from ringdot.formats.truth import read_truth

        report["pose_error"] = compare_poses(
            drive, site, read_truth(args.truth), camera, cal.camera
        )
    write_camera(cal.camera, args.out)
    if args.plot:
        from ringdot.calibration.plot import plot_camera_calibration

        plot_camera_calibration(cal, args.plot)
    if args.json:
        from ringdot.cli.main import print_json

        print_json(report)
        return 0
    pp, mt = report["principal_point"], report["mount_tilt_deg"]
    rms = report["reprojection_rms_px"]
    print(
        f"{report['frames']} frames, {report['observations']} observations"
        f" ({report['rejected']} left out); reprojection RMS {rms['before']:.3f} ->"
        f" {rms['after']:.3f} px -> {args.out}"
    )
    print(
        f"  principal point ({pp['after'][0]:.2f}, {pp['after'][1]:.2f}) px"
        f" (was {pp['before'][0]:.2f}, {pp['before'][1]:.2f}); focal scale"
        f" {report['focal_scale']['value']:.5f}, aspect {report['aspect']['value']:.5f};"
        f" mount tilt ({mt['value'][0]:.3f}, {mt['value'][1]:.3f}) deg"
    )
    if "pose_error" in report:
        b, a = report["pose_error"]["before"], report["pose_error"]["after"]
        if b["mean_m"] is not None and a["mean_m"] is not None:
            print(f"  2D pose error mean {b['mean_m'] * 100:.2f} -> {a['mean_m'] * 100:.2f} cm")
    return 0
