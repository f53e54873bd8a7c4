"""``ringdot decode``: video frames -> tracked, identified beacons (detections JSONL)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ringdot.cli.imu_options import add_imu_arguments, open_imu
from ringdot.cli.outputs import writes
from ringdot.errors import RingdotError


def register(reg: Any) -> None:
    p = reg.command(
        "decode", "decode beacon IDs from a video or camera into detections JSONL", _run
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--video", metavar="V", help="video file, folder of images or GStreamer pipeline string"
    )
    src.add_argument("--camera", metavar="INDEX", type=int, help="camera index (V4L2 / OpenCV)")
    p.add_argument("--camera-model", metavar="C", help="camera.yaml or OCamCalib calib_results.txt")
    p.add_argument("--site", metavar="S", required=True, help="site.yaml (beacon IDs and codings)")
    p.add_argument(
        "--out", metavar="detections.jsonl", required=True, help="output detections JSONL"
    )
    p.add_argument("--annotate", metavar="out.mkv", help="also write an annotated video")
    p.add_argument(
        "--samples-out",
        metavar="DIR",
        help="also write one samples file per track into this new folder (for protocol decode)",
    )
    p.add_argument("--fps", type=float, help="frame rate when the source does not report one")
    p.add_argument(
        "--threshold",
        type=float,
        help="fixed binarisation level Q (LSB); default: adapted to each frame's noise floor",
    )
    p.add_argument("--d-max", type=float, help="tracker gate (px), default 40")
    p.add_argument("--confirm", type=int, help="packets that confirm an ID (k), default 2")
    p.add_argument("--no-prefix", action="store_true", help="identify only from full packets")
    p.add_argument(
        "--include-hidden",
        action="store_true",
        help="also list tracks not seen in a frame, at their predicted position (visible: false)",
    )
    p.add_argument("--max-frames", type=int, help="stop after this many frames")
    add_imu_arguments(p)  # each frame's gravity goes into the detections
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


@writes("--out", "--annotate", "--samples-out", folders=("--samples-out",))
def _run(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.formats.detections import DetectionsWriter
    from ringdot.formats.site import read_site
    from ringdot.progress import bar
    from ringdot.vision.annotate import AnnotatedVideoWriter
    from ringdot.vision.detector import DetectorConfig
    from ringdot.vision.identifier import IdentifierConfig
    from ringdot.vision.pipeline import Pipeline
    from ringdot.vision.sources import open_source
    from ringdot.vision.track_samples import TrackSamples
    from ringdot.vision.tracker import TrackerConfig

    site = read_site(args.site)
    camera = None
    if args.camera_model:
        from ringdot.camera import load as load_camera

        camera = load_camera(args.camera_model)
    fps = args.fps or (camera.fps if camera is not None else None)
    source = open_source(video=args.video, camera=args.camera, fps=fps, camera_model=camera)
    if source.fps is None:
        source.fps = site.protocol.fps_nominal
    if args.max_frames is not None and args.max_frames < 1:
        raise RingdotError("--max-frames: expected a positive count")

    det_kw: dict[str, Any] = {}
    if args.threshold is not None:
        det_kw["threshold"] = args.threshold
    trk_kw: dict[str, Any] = {}
    if args.d_max is not None:
        trk_kw["d_max"] = args.d_max
    id_kw: dict[str, Any] = {"use_prefix": not args.no_prefix}
    if args.confirm is not None:
        id_kw["confirm_packets"] = args.confirm
    pipe = Pipeline(
        site,
        camera,
        detector=DetectorConfig(**det_kw),
        tracker=TrackerConfig(**trk_kw),
        identifier=IdentifierConfig(**id_kw),
        include_hidden=args.include_hidden,
    )
    imu = open_imu(args, args.camera_model, vehicle_poses=False)
    writer = DetectionsWriter(args.out)
    samples = TrackSamples(site, source.fps) if args.samples_out else None
    video = AnnotatedVideoWriter(args.annotate, source.fps or 30.0) if args.annotate else None
    total = source.length
    if args.max_frames is not None:
        total = min(total, args.max_frames) if total else args.max_frames
    progress = bar(total, desc="decode", unit="frames")
    try:
        n = 0
        for frame in source:
            fd = pipe.process(frame.index, frame.t, frame.image, frame.dropped_before)
            if imu is not None:
                gravity = imu.gravity_at(float(frame.t))
                fd.gravity = None if gravity is None else tuple(float(g) for g in gravity)
            writer.write(fd)
            if samples is not None:
                samples.add(fd)
            if video is not None:
                video.write(frame.image, fd)
            progress.update(1)
            n += 1
            if args.max_frames is not None and n >= args.max_frames:
                break
    except BaseException:
        writer.abort()
        if video is not None:
            video.abort()
        raise
    finally:
        progress.close()
        source.close()
    if pipe.frames == 0:
        writer.abort()
        if video is not None:
            video.abort()
        raise RingdotError(
            f"{args.video if args.video is not None else args.camera}: no frames could be read"
        )
    writer.close()
    if video is not None:
        video.close()
    if samples is not None:
        _write_samples(samples, args.samples_out)

    summary = pipe.summary()
    summary["out"] = str(args.out)
    if args.json:
        print_json(summary)
        return 0
    out = sys.stdout
    out.write(
        f"frames {summary['frames']}, dropped {summary['dropped']}, tracks {summary['tracks']}\n"
    )
    ids = summary["identified"]
    if ids:
        out.write("identified IDs (first frame, time):\n")
        for bid, info in ids.items():
            out.write(f"  {bid:>6}  frame {info['first_frame']:>6}  t {info['first_t']:.3f} s\n")
    else:
        out.write("no beacon identified\n")
    ev = summary["events"]
    if ev["conflict"] or ev["duplicate"] or ev["unknown_id"]:
        out.write(
            f"conflicts {ev['conflict']}, duplicate IDs {ev['duplicate']}, "
            f"IDs not in the site {ev['unknown_id']}\n"
        )
    out.write(
        f"wrote {args.out}" + (f" and {args.samples_out}/" if args.samples_out else "") + "\n"
    )
    return 0


def _write_samples(samples: Any, folder: str) -> None:
    """The per-track files into a temporary folder that becomes ``folder`` when the command ends."""
    import tempfile
    from pathlib import Path

    from ringdot.fileio import commit, discard

    parent = Path(folder).absolute().parent
    tmp = Path(tempfile.mkdtemp(prefix=f".{Path(folder).name}-", dir=parent))
    try:
        samples.write(tmp)
        commit(tmp, folder)
    except BaseException:
        discard(tmp)
        raise
