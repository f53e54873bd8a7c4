"""``ringdot locate``: bearings (or detections + camera model) and a site file -> poses JSONL.

Every frame goes through the positioner :func:`ringdot.position.locate`: the ``--method``'s level
pose with outlier rejection, then (``--attitude auto``, the default) the full-attitude refinement
from the rays where the tilt is observable. Rays exist for detections and for bearings with
elevations; bearings without elevations give the level pose. Gravity: a frame's own ``gravity``,
else ``--imu`` at the frame's time (bearings that carry ``gravity`` are already levelled).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ringdot.cli.imu_options import add_imu_arguments, open_imu
from ringdot.cli.outputs import writes
from ringdot.errors import FormatError, RingdotError

# = ringdot.position.LEVEL_METHODS (mex and pnp: references without outlier rejection)
METHOD_NAMES = ("rbl", "pnp-ransac", "hial", "lookup", "mex", "pnp")
ATTITUDES = {"auto": "auto", "full": "full-attitude", "level": "level"}


def register(reg: Any) -> None:
    p = reg.command(
        "locate",
        "estimate camera poses from beacon bearings (RBL, PnP-RANSAC, HIAL, Lookup, MEX, PnP; "
        "full-attitude refinement)",
        run,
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
        "--attitude",
        choices=tuple(ATTITUDES),
        default="auto",
        help="auto (default): position, heading and camera tilt where the tilt is observable, "
        "else the level pose; full: always the joint solution; level: the method's level pose",
    )
    p.add_argument(
        "--filter", action="store_true", help="smooth with the constant-velocity pose filter"
    )
    add_imu_arguments(p)
    p.add_argument("--out", required=True, metavar="poses.jsonl", help="poses JSONL to write")
    p.add_argument("--plot", metavar="map.png", help="write a map of beacons and the trajectory")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument(
        "--angle-error-deg", type=float, default=0.4, help="RBL d_alpha_d (eq. 7.1), degrees"
    )
    p.add_argument(
        "--beacon-width", type=float, default=0.03, help="RBL beacon width W (eq. 7.2), metres"
    )
    p.add_argument(
        "--camera-z",
        type=float,
        help="camera height (metres): Lookup's camera plane and a prior of the full-attitude pose",
    )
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
                "rays": rays if np.all(np.isfinite(el)) else None,
                "gravity": None,
                "levelled": fr.gravity is not None,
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
                "gravity": grav,
                "levelled": False,
            }
        )
    return out


def _locate_frame(fr: dict[str, Any], site: Any, args: argparse.Namespace, gravity: Any = None):
    """The positioner on one frame; inliers/outliers index the frame's observation list."""
    from ringdot.position import locate
    from ringdot.position.error_model import AngularErrorModel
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
    m = args.method
    options: dict[str, Any] = {}
    if m == "lookup":
        if args.compass_heading_deg is not None:
            options["compass_heading"] = math.radians(args.compass_heading_deg)
        if args.camera_z is None:
            options["camera_z"] = 0.0
    elif m == "mex":
        allpos = site.positions()
        margin = 2.0
        options["bounds"] = (
            allpos[:, 0].min() - margin,
            allpos[:, 0].max() + margin,
            allpos[:, 1].min() - margin,
            allpos[:, 1].max() + margin,
        )
    model = AngularErrorModel(math.radians(args.angle_error_deg), args.beacon_width)
    common: dict[str, Any] = {
        "ids": [ids[k] for k in known],
        "method": m,
        "refine": ATTITUDES[args.attitude],
        "height_prior": args.camera_z,
        "error_model": model,
    }
    if m == "rbl" and args.refine != "lm":
        pose = _rbl_nelder_mead(fr, known, xyz, gravity, model, args)
    elif fr["rays"] is not None:
        grav = None if fr["levelled"] else (fr["gravity"] if fr["gravity"] is not None else gravity)
        pose = locate(xyz, fr["rays"][known], gravity=grav, **common, **options)
    else:
        el = fr["elevation"][known]
        pose = locate(
            xyz,
            azimuths=fr["azimuth"][known],
            elevations=el if np.any(np.isfinite(el)) else None,
            **common,
            **options,
        )
    # map indices back to the frame's observation list
    kn = np.array(known, dtype=int)
    pose.inliers = kn[np.asarray(pose.inliers, dtype=int)] if len(kn) else pose.inliers
    inl = set(pose.inliers.tolist())
    pose.outliers = np.array([k for k in range(n) if k not in inl], dtype=int)
    return pose


def _rbl_nelder_mead(fr, known, xyz, gravity, model, args):
    """RBL with the thesis' Nelder-Mead refinement (``--refine nelder-mead``), then the
    full-attitude step: ``position.locate`` has its own ``refine`` keyword, so RBL's cannot go
    through it."""
    from dataclasses import replace

    from ringdot.position import AttitudeOptions, locate_rbl, refine_full_attitude
    from ringdot.position.bearings import rays_to_bearings

    rays = fr["rays"][known] if fr["rays"] is not None else None
    grav = None if fr["levelled"] else (fr["gravity"] if fr["gravity"] is not None else gravity)
    if rays is not None:
        az, el = rays_to_bearings(rays, grav)
    else:
        az, el = fr["azimuth"][known], fr["elevation"][known]
    el_arg = el if np.any(np.isfinite(el)) else None
    level = locate_rbl(
        xyz,
        az,
        el_arg,
        delta_alpha_d=model.delta_alpha_d,
        beacon_width=model.beacon_width,
        refine="nelder-mead",
    )
    if not level.valid or args.attitude == "level":
        return replace(level, solution="level") if level.valid else level
    if rays is None:
        return replace(level, solution="level-fallback: no rays given (azimuths only)")
    opts = AttitudeOptions(error_model=model, check_observable=args.attitude == "auto")
    return refine_full_attitude(xyz, rays, level, grav, args.camera_z, opts)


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
    from ringdot.progress import progress

    if not (args.angle_error_deg >= 0 and math.isfinite(args.angle_error_deg)):
        raise RingdotError(
            f"--angle-error-deg: expected a non-negative number, got {args.angle_error_deg}"
        )
    if not (args.beacon_width >= 0 and math.isfinite(args.beacon_width)):
        raise RingdotError(
            f"--beacon-width: expected a non-negative number, got {args.beacon_width}"
        )
    if args.camera_z is not None and not math.isfinite(args.camera_z):
        raise RingdotError("--camera-z: expected a finite number")
    site = read_site(args.site)
    if args.bearings:
        frames = _frames_from_bearings(args.bearings)
    else:
        frames = _frames_from_detections(args.detections, args.camera_model)
    imu = open_imu(args, args.camera_model, vehicle_poses=False)
    filt = PoseFilter() if args.filter else None
    records, poses = [], []
    located = progress(frames, len(frames), f"locate ({args.method})", "frames")
    for k, fr in enumerate(located):
        t_frame = fr["t"] if isinstance(fr["t"], (int, float)) else None
        gravity = (
            imu.gravity_at(float(t_frame)) if imu is not None and t_frame is not None else None
        )
        pose = _locate_frame(fr, site, args, gravity)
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
