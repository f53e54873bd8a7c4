"""``ringdot run``: video (file, image folder, GStreamer) or a live camera + camera model + site
-> poses JSONL, through :func:`ringdot.localization.run_video` (decode, identify, bearings, RBL
or another --method, full-attitude refinement, filter; gravity from --imu). This module only
parses the options, builds the objects and prints the summary."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ringdot.cli.imu_options import add_imu_arguments, open_imu
from ringdot.cli.outputs import writes
from ringdot.errors import RingdotError

METHODS = ("rbl", "pnp-ransac", "hial", "lookup")  # = ringdot.localization.localizer.METHODS
ATTITUDES = {"auto": "auto", "full": "full-attitude", "level": "level"}


def register(reg: Any) -> None:
    p = reg.command(
        "run",
        "decode beacon IDs and locate the camera (RBL, full attitude, pose filter) from a video "
        "or camera",
        run,
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--video", metavar="V", help="video file, folder of images or GStreamer pipeline string"
    )
    src.add_argument("--camera", metavar="INDEX", type=int, help="camera index (V4L2 / OpenCV)")
    p.add_argument(
        "--camera-model",
        metavar="C",
        required=True,
        help="camera.yaml or OCamCalib calib_results.txt (pixels -> rays)",
    )
    p.add_argument("--site", metavar="S", required=True, help="site.yaml with the beacon positions")
    p.add_argument(
        "--out",
        metavar="poses.jsonl",
        help="poses JSONL, one line per frame as it is computed ('-': standard output, the "
        "summary then goes to stderr)",
    )
    p.add_argument(
        "--mqtt",
        metavar="mqtt://HOST:PORT/TOPIC",
        help="also publish every pose to this MQTT broker under TOPIC/VEHICLE/pose, with a "
        "retained TOPIC/VEHICLE/status",
    )
    p.add_argument("--vehicle", metavar="NAME", help="vehicle name for --mqtt (default: host name)")
    p.add_argument(
        "--mqtt-queue",
        type=int,
        default=300,
        metavar="N",
        help="poses kept while the broker is unreachable (default 300; newer ones are dropped)",
    )
    p.add_argument(
        "--mcap",
        metavar="run.mcap",
        help="also record poses, beacons and observations as MCAP (Foxglove schemas)",
    )
    p.add_argument(
        "--mcap-images", action="store_true", help="with --mcap: add the annotated frames (JPEG)"
    )
    p.add_argument("--annotate", metavar="out.mkv", help="also write an annotated video")
    p.add_argument("--plot", metavar="map.png", help="also write a map of beacons and poses")
    p.add_argument("--detections", metavar="D.jsonl", help="also write the detections JSONL")
    p.add_argument("--bearings", metavar="B.jsonl", help="also write the bearings JSONL")
    p.add_argument(
        "--truth",
        metavar="GT.jsonl",
        help="ground truth {frame, x, y, heading} (e.g. from `ringdot sim render --truth`): "
        "adds the pose errors to the summary and the true path to the plot",
    )
    p.add_argument("--fps", type=float, help="frame rate when the source does not report one")
    p.add_argument("--max-frames", type=int, help="stop after this many frames")
    p.add_argument("--no-filter", action="store_true", help="write raw single-frame poses")
    p.add_argument(
        "--method",
        choices=METHODS,
        default="rbl",
        help="level method with outlier rejection before the full-attitude refinement "
        "(default rbl; pnp-ransac uses the RBL inlier tolerance at 5 m as its threshold)",
    )
    p.add_argument(
        "--attitude",
        choices=tuple(ATTITUDES),
        default="auto",
        help="auto (default): position, heading and camera tilt where the tilt is observable, "
        "else the level pose; full: always the joint solution; level: the level method's pose",
    )
    p.add_argument(
        "--camera-height",
        type=float,
        metavar="M",
        help="known camera height (metres), a prior of the full-attitude pose",
    )
    add_imu_arguments(p)
    p.add_argument(
        "--angle-error-deg", type=float, default=0.4, help="RBL d_alpha_d (eq. 7.1), degrees"
    )
    p.add_argument(
        "--threshold",
        type=float,
        help="fixed binarisation level Q (LSB); default: adapted to each frame's noise floor",
    )
    p.add_argument(
        "--min-prefix-bits",
        type=int,
        help="bits of a unique ID prefix for a provisional identification (default: "
        "derived from the site, 2^k >= 4 * number of IDs)",
    )
    p.add_argument(
        "--min-beacons",
        type=int,
        default=3,
        help="named beacons needed for a fix (default 3; 4 leaves RBL one to reject)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def _read_truth(path: str) -> tuple[dict[int, tuple[float, float, float]], dict[int, Any] | None]:
    """The truth poses and, when the file lists them, the beacon views (for the wrong-ID check)."""
    from ringdot.formats.truth import read_truth, truth_views
    from ringdot.localization import truth_table

    records = read_truth(path)
    return truth_table(records), truth_views(records) or None


def _config(args: argparse.Namespace) -> Any:
    import dataclasses
    import math

    from ringdot.localization import LocalizerConfig
    from ringdot.vision.detector import DetectorConfig
    from ringdot.vision.identifier import IdentifierConfig

    if not (args.angle_error_deg > 0 and math.isfinite(args.angle_error_deg)):
        raise RingdotError("--angle-error-deg: expected a positive number of degrees")
    if args.min_beacons < 3:
        raise RingdotError(f"--min-beacons: expected at least 3, got {args.min_beacons}")
    if args.camera_height is not None and not math.isfinite(args.camera_height):
        raise RingdotError("--camera-height: expected a finite height in metres")
    config = LocalizerConfig(
        method=args.method,
        refine=ATTITUDES[args.attitude],
        height_prior=args.camera_height,
        angle_error_deg=args.angle_error_deg,
        min_beacons=args.min_beacons,
    )
    if args.threshold is not None:
        if not (args.threshold >= 0 and math.isfinite(args.threshold)):
            raise RingdotError("--threshold: expected a non-negative level (LSB)")
        config = dataclasses.replace(config, detector=DetectorConfig(threshold=args.threshold))
    if args.min_prefix_bits is not None:
        if args.min_prefix_bits < 1:
            raise RingdotError("--min-prefix-bits: expected a positive number of bits")
        ident = IdentifierConfig(min_prefix_bits=args.min_prefix_bits)
        config = dataclasses.replace(config, identifier=ident)
    if args.no_filter:
        config = dataclasses.replace(config, filter=None)
    return config


def _live_sinks(args: argparse.Namespace, site: Any, fps: Any) -> list[Any]:
    """Openers of the options of live use (--out streamed, --mqtt, --mcap, --annotate); ``fps()``
    is the frame rate of the source (known once it is open)."""
    from ringdot.localization.annotate_sink import AnnotatedVideoSink
    from ringdot.localization.mcap_sink import McapSink
    from ringdot.localization.stream import PoseStreamSink

    openers: list[Any] = []
    if args.out is not None:
        openers.append(lambda: PoseStreamSink(args.out))
    if args.mqtt is not None:
        from ringdot.fleet.topics import check_vehicle, default_vehicle, parse_broker_url
        from ringdot.localization.mqtt_sink import MqttPoseSink

        url = parse_broker_url(args.mqtt)
        vehicle = check_vehicle(args.vehicle) if args.vehicle else default_vehicle()
        if args.mqtt_queue < 1:
            raise RingdotError("--mqtt-queue: expected a positive count")
        openers.append(lambda: MqttPoseSink(url, vehicle, queue=args.mqtt_queue))
    elif args.vehicle is not None:
        raise RingdotError("--vehicle: only with --mqtt")
    if args.mcap is not None:
        openers.append(lambda: McapSink(args.mcap, site, images=args.mcap_images))
    elif args.mcap_images:
        raise RingdotError("--mcap-images: only with --mcap")
    if args.annotate is not None:
        openers.append(lambda: AnnotatedVideoSink(args.annotate, fps()))
    return openers


def _check_live_outputs(args: argparse.Namespace) -> None:
    """--out streams outside the command's output set: it must not be another output too."""
    import os

    from ringdot.fileio import check_output

    if args.out is None and args.mqtt is None and args.mcap is None:
        raise RingdotError("give --out, --mqtt or --mcap (where the poses go)")
    if args.out is None:
        return
    check_output(args.out, "--out")  # now, like the other outputs, not when the first frame comes
    for option in ("--plot", "--detections", "--bearings", "--mcap", "--annotate"):
        other = getattr(args, option[2:])
        if other is None:
            continue
        same = other == args.out or (
            args.out != "-"
            and other != "-"
            and os.path.realpath(other) == os.path.realpath(args.out)
        )
        if same:
            raise RingdotError(f"--out {args.out}: same destination as {option}")


@writes("--plot", "--detections", "--bearings", "--mcap", "--annotate")
def run(args: argparse.Namespace) -> int:
    from ringdot.camera import load as load_camera
    from ringdot.cli.main import print_json
    from ringdot.formats.site import read_site
    from ringdot.localization import (
        DetectionsFileSink,
        MapPlotSink,
        bearings_file,
        open_sinks,
        run_video,
    )
    from ringdot.vision.sources import open_source

    if args.max_frames is not None and args.max_frames < 1:
        raise RingdotError("--max-frames: expected a positive count")
    _check_live_outputs(args)
    config = _config(args)
    site = read_site(args.site)
    camera = load_camera(args.camera_model)
    imu = open_imu(args, args.camera_model, vehicle_poses=True)
    truth, truth_frames = _read_truth(args.truth) if args.truth else (None, None)
    openers = _live_sinks(args, site, lambda: source.fps)
    source = open_source(
        video=args.video, camera=args.camera, fps=args.fps or camera.fps, camera_model=camera
    )
    if source.fps is None:
        source.fps = camera.fps
    if args.detections:
        openers.append(lambda: DetectionsFileSink(args.detections))
    if args.bearings:
        openers.append(lambda: bearings_file(args.bearings))
    if args.plot:
        openers.append(lambda: MapPlotSink(args.plot, site, truth))
    try:
        sinks = open_sinks(openers)
    except BaseException:
        source.close()
        raise
    summary = run_video(
        source,
        site,
        camera,
        config,
        sinks=sinks,
        truth=truth,
        truth_frames=truth_frames,
        max_frames=args.max_frames,
        imu=imu,
        keep_on_interrupt=True,
        name=args.video if args.video is not None else f"camera {args.camera}",
    )
    result = {**summary.to_json(), "out": args.out}
    out = sys.stderr if args.out == "-" else sys.stdout  # stdout carries the poses
    if args.json:
        if args.out == "-":
            from ringdot.jsonable import jsonable

            out.write(json.dumps(jsonable(result), separators=(",", ":")) + "\n")
        else:
            print_json(result)
        return 0
    where = [w for w in (args.out, args.mqtt, args.mcap) if w is not None]
    out.write(
        f"{summary.frames_located}/{summary.frames} frames located ({summary.method}), "
        f"{summary.identified}/{summary.beacons} beacons identified, "
        f"{summary.fps or 0.0:.1f} frames/s -> {', '.join(where)}\n"
    )
    if summary.no_pose_reason is not None:
        out.write(f"no frame located: {summary.no_pose_reason}\n")
    for warning in (summary.spb or {}).get("warnings", []):
        sys.stderr.write(f"ringdot: warning: {warning}\n")  # SPB drift (eq. 5.14)
    err = summary.errors
    if err is not None and err["poses"]:
        out.write(
            f"2D error mean {100 * err['mean_error_m']:.1f} cm, "
            f"p90 {100 * err['p90_error_m']:.1f} cm, "
            f"max {100 * err['max_error_m']:.1f} cm; "
            f"heading error mean {err['heading_error_deg']:.2f} deg"
            + ("" if summary.wrong_ids is None else f"; wrong IDs {summary.wrong_ids}")
            + "\n"
        )
    return 0
