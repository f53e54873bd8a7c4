"""``ringdot locate``: bearings (or detections + camera model) and a site file -> poses JSONL."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ringdot.cli.outputs import writes
from ringdot.errors import FormatError, RingdotError

METHOD_NAMES = ("rbl", "hial", "lookup", "mex", "pnp")


def register(reg: Any) -> None:
    p = reg.command(
        "locate", "estimate camera poses from beacon bearings (RBL, HIAL, Lookup, MEX, PnP)", run
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--bearings",
        metavar="B.jsonl",
        help="bearings JSONL {frame, t, obs: [{id, azimuth, elevation?}]}",
    )
    src.add_argument(
        "--detections", metavar="D.jsonl", help="detections JSONL (needs --camera-model)"
    )
    p.add_argument(
        "--camera-model", metavar="C", help="camera.yaml for --detections (pixels -> rays)"
    )
    p.add_argument("--site", required=True, metavar="S", help="site.yaml with the beacon positions")
    p.add_argument(
        "--method", choices=METHOD_NAMES, default="rbl", help="positioning method (default rbl)"
    )
    p.add_argument(
        "--filter", action="store_true", help="smooth with the constant-velocity pose filter"
    )
    p.add_argument("--out", required=True, metavar="poses.jsonl", help="poses JSONL to write")
    p.add_argument("--plot", metavar="map.png", help="write a map of beacons and the trajectory")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument(
        "--angle-error-deg", type=float, default=0.4, help="RBL d_alpha_d (eq. 7.1), degrees"
    )
    p.add_argument(
        "--beacon-width", type=float, default=0.03, help="RBL beacon width W (eq. 7.2), metres"
    )
    p.add_argument("--camera-z", type=float, default=0.0, help="Lookup: camera height (metres)")
    p.add_argument(
        "--compass-heading-deg", type=float, help="Lookup 1-beacon case: compass heading, degrees"
    )
    p.add_argument("--refine", choices=("lm", "nelder-mead"), default="lm", help="RBL refinement")


def _frames_from_bearings(path: str) -> list[dict[str, Any]]:
    from ringdot.formats.bearings import read_bearings
    from ringdot.position.backproject import bearings_to_rays

    out = []
    for fr in read_bearings(path):
        el = fr.elevation
        rays = bearings_to_rays(fr.azimuth, np.where(np.isfinite(el), el, np.nan))
        out.append(
            {
                "frame": fr.frame,
                "t": fr.t,
                "ids": fr.ids,
                "azimuth": fr.azimuth,
                "elevation": el,
                "rays": rays,
            }
        )
    return out


def _frames_from_detections(path: str, camera_path: str | None) -> list[dict[str, Any]]:
    from ringdot.camera import load as load_camera
    from ringdot.formats.detections import iter_detections
    from ringdot.position.bearings import rays_to_bearings

    if not camera_path:
        raise RingdotError("--detections needs --camera-model C (camera.yaml)")
    cam = load_camera(camera_path).on_vehicle()  # poses of the vehicle (mount_tilt)
    out = []
    for lineno, det in iter_detections(path):
        # tracks not identified yet are not usable for positioning
        known = [r for r in det.tracks if r.id is not None]
        for r in known:
            if not (np.isfinite(r.u) and np.isfinite(r.v)):
                raise FormatError(path, lineno, f"track {r.track}: expected u and v (not null)")
        uv_a = np.array([[r.u, r.v] for r in known], dtype=float).reshape(-1, 2)
        grav = None if det.gravity is None else np.array(det.gravity, dtype=float)
        rays = cam.pixel_to_ray(uv_a) if len(uv_a) else np.zeros((0, 3))
        az, el = rays_to_bearings(rays, grav) if len(uv_a) else (np.zeros(0), np.zeros(0))
        out.append(
            {
                "frame": det.frame,
                "t": det.t,
                "ids": [r.id for r in known],
                "azimuth": az,
                "elevation": el,
                "rays": rays,
            }
        )
    return out


def _locate_frame(fr: dict[str, Any], site: Any, args: argparse.Namespace):
    from ringdot.position import locate_hial, locate_lookup, locate_mex, locate_pnp, locate_rbl
    from ringdot.position.pose import Pose

    table = site.by_id
    ids = fr["ids"]
    known = [k for k, i in enumerate(ids) if _key(i) in table]
    n = len(ids)
    if len(set(map(_key, ids))) < n:
        dup = next(i for i in ids if sum(_key(j) == _key(i) for j in ids) > 1)
        return Pose.invalid(f"duplicate beacon id {dup!r} in one frame", args.method, n)
    if not known:
        return Pose.invalid("no identified beacon of this site in the frame", args.method, n)
    xyz = np.array([table[_key(ids[k])].position for k in known], dtype=float).reshape(-1, 3)
    az = fr["azimuth"][known]
    el = fr["elevation"][known]
    el_arg = el if np.any(np.isfinite(el)) else None
    m = args.method
    if m == "rbl":
        pose = locate_rbl(
            xyz,
            az,
            el_arg,
            delta_alpha_d=math.radians(args.angle_error_deg),
            beacon_width=args.beacon_width,
            refine=args.refine,
        )
    elif m == "hial":
        pose = locate_hial(xyz, az, el_arg)
    elif m == "lookup":
        ch = None if args.compass_heading_deg is None else math.radians(args.compass_heading_deg)
        pose = locate_lookup(xyz, az, el_arg, compass_heading=ch, camera_z=args.camera_z)
    elif m == "mex":
        allpos = site.positions()
        margin = 2.0
        bounds = (
            allpos[:, 0].min() - margin,
            allpos[:, 0].max() + margin,
            allpos[:, 1].min() - margin,
            allpos[:, 1].max() + margin,
        )
        pose = locate_mex(xyz, az, el_arg, bounds=bounds)
    else:
        pose = locate_pnp(xyz, rays=fr["rays"][known])
    # map indices back to the frame's observation list
    kn = np.array(known, dtype=int)
    pose.inliers = kn[np.asarray(pose.inliers, dtype=int)] if len(kn) else pose.inliers
    inl = set(pose.inliers.tolist())
    pose.outliers = np.array([k for k in range(n) if k not in inl], dtype=int)
    return pose


def _key(i: Any) -> Any:
    try:
        return int(i)
    except (TypeError, ValueError):
        return i


def _plot(path: str, site: Any, poses: list[Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ringdot.position.plot import save_figure_atomic

    b = site.positions()
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.scatter(b[:, 0], b[:, 1], marker="x", color="k", label="beacons")
    for beacon in site.beacons:
        ax.annotate(str(beacon.id), beacon.position[:2], fontsize=7)
    xy = np.array([[p.x, p.y] for p in poses if p.valid]).reshape(-1, 2)
    if len(xy):
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1, label="trajectory")
        ax.plot(xy[:, 0], xy[:, 1], ".", color="tab:blue", ms=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    save_figure_atomic(fig, path)
    plt.close(fig)


@writes("--out", "--plot")
def run(args: argparse.Namespace) -> int:
    from ringdot.formats.poses import write_poses
    from ringdot.formats.site import read_site
    from ringdot.position.filter import PoseFilter

    if not (args.angle_error_deg >= 0 and math.isfinite(args.angle_error_deg)):
        raise RingdotError(
            f"--angle-error-deg: expected a non-negative number, got {args.angle_error_deg}"
        )
    if not (args.beacon_width >= 0 and math.isfinite(args.beacon_width)):
        raise RingdotError(
            f"--beacon-width: expected a non-negative number, got {args.beacon_width}"
        )
    if not math.isfinite(args.camera_z):
        raise RingdotError("--camera-z: expected a finite number")
    site = read_site(args.site)
    if args.bearings:
        frames = _frames_from_bearings(args.bearings)
    else:
        frames = _frames_from_detections(args.detections, args.camera_model)
    filt = PoseFilter() if args.filter else None
    records, poses = [], []
    for k, fr in enumerate(frames):
        pose = _locate_frame(fr, site, args)
        if filt is not None:
            t = fr["t"] if isinstance(fr["t"], (int, float)) else float(k) / 30.0
            pose = filt.update(float(t), pose)
        poses.append(pose)
        records.append(pose.to_record(fr["ids"], frame=fr["frame"], t=fr["t"]))
    write_poses(args.out, records)
    if args.plot:
        _plot(args.plot, site, poses)
    valid = [p for p in poses if p.valid]
    summary = {
        "frames": len(poses),
        "valid": len(valid),
        "method": args.method + ("+filter" if args.filter else ""),
        "out": args.out,
        "mean_residual_rms": float(
            np.mean([p.residual_rms for p in valid if math.isfinite(p.residual_rms)])
        )
        if any(math.isfinite(p.residual_rms) for p in valid)
        else None,
    }
    if args.json:
        from ringdot.cli.main import print_json

        print_json(summary)
    else:
        print(
            f"{summary['valid']}/{summary['frames']} frames located with {summary['method']}"
            f" -> {args.out}"
        )
    return 0
