"""``ringdot sim render``: render a lossless video (or PNG frames) of the site's beacons."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ringdot.errors import ConfigError, RingdotError
from ringdot.fileio import OutputSet


def _floats(text: str, n_min: int, n_max: int, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise RingdotError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not n_min <= len(vals) <= n_max or not all(math.isfinite(v) for v in vals):
        raise RingdotError(
            f"{what}: expected {n_min}..{n_max} finite comma-separated numbers, got {text!r}"
        )
    return vals


def register(reg) -> None:
    p = reg.subcommand(
        "sim", "render", "render beacon video from a site, camera model and trajectory", run
    )
    p.add_argument("--site", required=True, help="site.yaml")
    p.add_argument(
        "--camera", required=True, help="camera.yaml, calib_results.txt or cv2.fisheye YAML"
    )
    p.add_argument(
        "--trajectory", required=True, help="trajectory CSV t,x,y,z,heading[,tilt_x,tilt_y]"
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--traces",
        metavar="DIR",
        help="folder of beacon-sim edge traces (one per beacon, keyed by id=)",
    )
    src.add_argument(
        "--encoders", action="store_true", help="drive the beacons from the Python encoders"
    )
    src.add_argument("--steady", action="store_true", help="all beacons steadily on (ring and dot)")
    p.add_argument("--duration", type=float, required=True, help="seconds of video")
    p.add_argument(
        "--out",
        required=True,
        help="output .mkv (lossless grey video) or a new folder of PNG frames; the frame times go "
        "to NAME.timestamps.txt beside the video (timestamps.txt in the folder)",
    )
    p.add_argument(
        "--codec",
        choices=("raw", "ffv1"),
        default="raw",
        help="video codec: raw grey (default, fast to decode) or FFV1 (compressed, 16 slices)",
    )
    p.add_argument(
        "--truth", help="ground-truth JSONL {frame, t, x, y, z, heading, tilt?, beacons}"
    )
    p.add_argument("--fps", type=float, help="frame rate (default: the camera model's)")
    p.add_argument("--exposure", type=float, help="exposure time s (default: the camera model's)")
    p.add_argument(
        "--gain", type=float, default=200.0, help="DN of a fully covered, fully on pixel (200)"
    )
    p.add_argument("--black-level", type=float, default=0.0, help="DN offset (0)")
    p.add_argument("--noise", type=float, default=0.0, help="read noise, DN rms (0)")
    p.add_argument(
        "--shot-noise", type=float, default=0.0, help="shot-noise variance per DN of signal (0)"
    )
    p.add_argument(
        "--bit-depth", type=int, default=8, help="bits per pixel (8; >8 needs PNG output)"
    )
    p.add_argument("--saturation", type=float, help="clip level DN (default 2^bits - 1)")
    p.add_argument("--blur", type=float, default=0.0, help="Gaussian blur sigma, pixels (0)")
    p.add_argument("--fps-error", type=float, default=0.0, help="camera frame-rate error, Hz (0)")
    p.add_argument(
        "--jitter", type=float, default=0.0, help="frame timing jitter, +- seconds, uniform (0)"
    )
    p.add_argument(
        "--drop-prob", type=float, default=0.0, help="probability of dropping a frame (0)"
    )
    p.add_argument("--clock-ppm", type=float, default=0.0, help="rms beacon clock error, ppm (0)")
    p.add_argument(
        "--phase-max",
        type=float,
        help="beacon start phases uniform in [0, this) s (one frame period)",
    )
    p.add_argument("--supersample", type=int, default=4, help="sub-pixels per pixel side (4)")
    p.add_argument(
        "--mirror",
        action="append",
        default=[],
        metavar="PX,PY,PZ,NX,NY,NZ[,R]",
        help="mirror plane point, normal, reflectance (0.3); repeatable",
    )
    p.add_argument(
        "--occluder",
        action="append",
        default=[],
        metavar="X0,Y0,X1,Y1,Z[,T0,T1]",
        help="horizontal opaque rectangle, optional time window; repeatable",
    )
    p.add_argument(
        "--hide",
        action="append",
        default=[],
        metavar="ID,T0,T1",
        help="hide a beacon from view during [T0, T1); repeatable",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")


@contextmanager
def _option_value(option: str, text: str) -> Iterator[None]:
    """Report a value the scene model rejects (a zero mirror normal, say) against its option."""
    try:
        yield
    except ValueError as exc:
        raise ConfigError(f"{option} {text}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    from ringdot.sim.frame_writer import VIDEO_SUFFIXES

    # --out is a video for a video suffix, else a new folder of PNG frames
    folders = () if Path(args.out).suffix.lower() in VIDEO_SUFFIXES else ("--out",)
    with OutputSet({"--out": args.out, "--truth": args.truth}, folders=folders):
        return _render(args)


def _render(args: argparse.Namespace) -> int:
    from ringdot.camera import load
    from ringdot.cli.main import print_json
    from ringdot.formats.site import read_site
    from ringdot.formats.trajectory import read_trajectory
    from ringdot.sim.frame_writer import render_to
    from ringdot.sim.render import Renderer, SteadySource
    from ringdot.sim.scene import Hidden, Mirror, Occluder, RenderSettings
    from ringdot.sim.sources import (
        encoder_sources,
        load_trace_sources,
        short_traces,
        trace_end_s,
    )

    if not args.duration > 0:
        raise RingdotError(
            f"--duration: expected a positive number of seconds, got {args.duration}"
        )
    site = read_site(args.site)
    camera = load(args.camera)
    trajectory = read_trajectory(args.trajectory)
    if args.traces:
        sources = load_trace_sources(args.traces, site)
    elif args.encoders:
        sources = encoder_sources(site)
    else:
        sources = {b.id: SteadySource() for b in site.beacons}

    mirrors = []
    for text in args.mirror:
        v = _floats(text, 6, 7, "--mirror")
        with _option_value("--mirror", text):
            mirrors.append(Mirror(np.array(v[0:3]), np.array(v[3:6]), v[6] if len(v) > 6 else 0.3))
    occluders = []
    for text in args.occluder:
        v = _floats(text, 5, 7, "--occluder")
        if len(v) == 6:
            raise RingdotError("--occluder: give both T0 and T1, or neither")
        window = (v[5], v[6]) if len(v) == 7 else (-math.inf, math.inf)
        with _option_value("--occluder", text):
            occluders.append(Occluder.horizontal(v[0], v[1], v[2], v[3], v[4], *window))
    hidden = []
    for text in args.hide:
        v = _floats(text, 3, 3, "--hide")
        if v[0] != int(v[0]) or int(v[0]) not in site.by_id:
            raise RingdotError(f"--hide: {text!r}: the first value must be a beacon id of the site")
        with _option_value("--hide", text):
            hidden.append(Hidden(int(v[0]), v[1], v[2]))
    try:
        settings = RenderSettings(
            gain=args.gain,
            black_level=args.black_level,
            read_noise=args.noise,
            shot_noise=args.shot_noise,
            bit_depth=args.bit_depth,
            saturation=args.saturation,
            blur_sigma=args.blur,
            supersample=args.supersample,
            fps=args.fps,
            exposure_s=args.exposure,
            fps_error_hz=args.fps_error,
            jitter_s=args.jitter,
            drop_prob=args.drop_prob,
            clock_ppm=args.clock_ppm,
            phase_max_s=args.phase_max,
            seed=args.seed,
        )
        renderer = Renderer(
            site,
            camera,
            trajectory,
            sources,
            settings,
            mirrors=mirrors,
            occluders=occluders,
            hidden=hidden,
            duration=args.duration,
        )
    except ValueError as exc:  # the settings and the scene check their own values
        raise ConfigError(f"sim render: {exc}") from None

    if args.traces and len(renderer):
        last = float(renderer.frame_time[-1]) + renderer.exposure_s
        ends = {b: renderer.clock_phase[b] + last * renderer.clock_rate[b] for b in sources}
        short = [
            b
            for b in short_traces(sources, min(ends.values()))
            if trace_end_s(sources[b]) < ends[b]
        ]
        if short:
            sys.stderr.write(
                "ringdot: warning: the traces of beacon(s) "
                f"{', '.join(map(str, short))} end before the last exposure; "
                "their last LED levels are held\n"
            )
    out = render_to(renderer, args.out, args.truth, codec=args.codec)
    summary = {
        "out": str(out),
        "frames": len(renderer),
        "dropped": int(renderer.frame_index[-1] + 1 - len(renderer)) if len(renderer) else 0,
        "fps": renderer.fps,
        "exposure_s": renderer.exposure_s,
        "width": camera.width,
        "height": camera.height,
        "beacons": len(sources),
        "truth": args.truth,
    }
    if args.json:
        print_json(summary)
    else:
        print(f"wrote {summary['frames']} frames to {out}")
    return 0
