"""``ringdot spb measure|calibrate``: the samples-per-bit bench of dissertation §5.3.3."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ringdot.analysis import spb
from ringdot.cli.outputs import writes
from ringdot.errors import RingdotError
from ringdot.fileio import save_figure

MEASURE_EPILOG = """\
output (--json keys):
  spb_count, spb_count_uncertainty   counter of eq. 5.24: N_f/N_b +- 1/N_b on the HLHL pattern
  spb_fit, spb_fit_uncertainty       equivalent-time phase-line fit: the exact interval of pattern
                                     SPB values consistent with every thresholded sample
                                     (its width shrinks like 1/frames^2)
  spb_pattern, uncertainty, method   the narrower of the two
  spb_protocol(_uncertainty), c      with --bits/--header: the SPB a RUPSOOK packet of M symbols
                                     sees (even M: the same; odd M: the pattern is sampled with
                                     step (1 - c) T_B, so c = 1 - 2/spb_pattern and SPB = 2/c)
  frames_to_0.01                     frames each estimator needed to reach +-0.01 on this record
"""


def register(reg: Any) -> None:
    p = reg.subcommand(
        "spb",
        "measure",
        "measure samples per bit on the alternating HLHL pattern (counter of eq. 5.24 and phase "
        "fit)",
        _cmd_measure,
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", help="video file (or OpenCV/GStreamer source string)")
    src.add_argument("--camera", type=int, help="camera index (OpenCV VideoCapture)")
    src.add_argument("--samples", help="samples file: one value per line, optional '# fps=F'")
    p.add_argument(
        "--roi", help="x,y,w,h pixel box around the beacon (default: the brightest blob)"
    )
    p.add_argument("--bits", type=int, help="ID bits B of the RUPSOOK program (for spb_protocol)")
    p.add_argument(
        "--header", choices=["long", "short"], default="long", help="RUPSOOK header (default long)"
    )
    p.add_argument(
        "--fps", type=float, help="camera frame rate (informative; default from the source)"
    )
    p.add_argument(
        "--frames", type=int, default=900, help="frames to read from a camera (default 900)"
    )
    p.add_argument(
        "--threshold", type=float, help="H/L threshold (default: mid-range of the record)"
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument(
        "--plot", help="write a PNG: samples, equivalent-time view, both estimators vs frames"
    )
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = MEASURE_EPILOG

    p = reg.subcommand(
        "spb",
        "calibrate",
        "closed loop: spb pattern, measure, correct symbol_period until on target, restore "
        "coding, save",
        _cmd_calibrate,
    )
    p.add_argument("--port", required=True, help="serial port of the RS-485 adapter")
    p.add_argument("--baud", type=int, default=19200)
    p.add_argument("--parity", choices=["E", "O", "N"], default="E")
    p.add_argument(
        "--address", type=int, default=1, help="Modbus address of the beacon (default 1)"
    )
    cam = p.add_mutually_exclusive_group(required=True)
    cam.add_argument("--camera", type=int, help="camera index (OpenCV VideoCapture)")
    cam.add_argument(
        "--video-cmd", help="recording command with {out} (video file) and {frames} placeholders"
    )
    cam.add_argument(
        "--sim-camera",
        help="simulated camera: fps=29.97,exposure=1e-4,noise=1,low=40,high=160[,trace=FILE] "
        "(trace: the file a real-time simulator writes; without it the program read back over "
        "Modbus)",
    )
    p.add_argument("--roi", help="x,y,w,h pixel box around the beacon (camera / video)")
    p.add_argument("--target", type=float, required=True, help="wanted protocol SPB (e.g. 3.6)")
    p.add_argument(
        "--tolerance", type=float, default=0.02, help="accepted |SPB - target| (default 0.02)"
    )
    p.add_argument("--max-steps", type=int, default=6, help="correction steps at most (default 6)")
    p.add_argument(
        "--max-frames", type=int, default=900, help="frames per measurement at most (default 900)"
    )
    p.add_argument(
        "--restore-coding", help="coding to set afterwards (default: the beacon's coding before)"
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")


# --------------------------------------------------------------------------------------------
# measure


def _measure_source(args: argparse.Namespace) -> Any:
    from ringdot.device.spb_sources import ArraySource, VideoSource, parse_roi

    roi = parse_roi(args.roi)
    if args.samples is not None:
        return ArraySource.from_file(args.samples, fps=args.fps)
    if args.video is not None:
        return VideoSource(args.video, roi=roi)
    return VideoSource(args.camera, roi=roi, live=True)


@writes("--plot")
def _cmd_measure(args: argparse.Namespace) -> int:
    from ringdot.progress import status
    from ringdot.protocol.packet import check_bits
    from ringdot.protocol.rupsook import packet_length

    m = packet_length(check_bits(args.bits), args.header) if args.bits is not None else None
    if args.frames < 8:
        raise RingdotError(f"--frames: expected at least 8, got {args.frames}")
    if args.fps is not None and not args.fps > 0:
        raise RingdotError(f"--fps: expected a positive frame rate, got {args.fps}")
    with _measure_source(args) as source, status("spb measure: reading frames"):
        source.start()
        n = args.frames if args.camera is not None else 10**9
        x = source.read(n)
        fps = args.fps or source.fps
    if x.size < 8:
        raise RingdotError(f"only {x.size} frames; the measurement needs at least 8")
    with status(f"spb measure: estimating SPB from {x.size} frames"):
        result = spb.measure(x, m_symbols=m, fps=fps, threshold=args.threshold)
    doc = result.as_dict()
    levels = spb.binarize(x, result.threshold)
    with status("spb measure: frames needed for +-0.01"):
        doc["frames_to_0.01"] = {
            "count": spb.frames_to_reach(levels, 0.01, "count"),
            "phase_fit": spb.frames_to_reach(levels, 0.01, "phase_fit", **result.params),
        }
    if args.plot:
        _plot(args.plot, x, result)
        doc["plot"] = args.plot
    if args.json:
        from ringdot.cli.main import print_json

        print_json(doc)
        return 0
    c, f = result.count, result.fit
    print(f"frames: {x.size}" + (f" at {fps:g} fps ({x.size / fps:.1f} s)" if fps else ""))
    print(
        f"spb_count   {c.spb:.4f} ± {c.uncertainty:.4f}  (eq. 5.24: "
        f"{c.detail['n_frames_counted']} frames / "
        f"{c.detail['n_bits']} bits)"
    )
    print(
        f"spb_fit     {f.spb:.5f} ± {f.uncertainty:.5f}  (phase-line fit over {f.detail['runs']} "
        "runs)"
    )
    print(f"spb_pattern {result.spb_pattern:.5f} ± {result.best.uncertainty:.5f}")
    if m is not None:
        print(
            f"spb_protocol {doc['spb_protocol']:.5f} ± {doc['spb_protocol_uncertainty']:.5f} "
            f"(M = {m}, "
            f"{'odd: step (1 - c) T_B converted' if m % 2 else 'even: same as the pattern'}; "
            f"c = {doc['c']:.5f})"
        )
    reach = doc["frames_to_0.01"]
    print(
        f"frames to ±0.01: count {reach['count'] or '> ' + str(x.size)}, phase fit "
        f"{reach['phase_fit'] or '> ' + str(x.size)}"
    )
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def _plot(path: str, x: np.ndarray, result: spb.SpbMeasurement) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = spb.binarize(x, result.threshold)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9))
    ax = axes[0]
    k = np.arange(x.size)
    show = min(x.size, 120)
    ax.plot(k[:show], x[:show], ".-", lw=0.6)
    ax.axhline(result.threshold, color="r", lw=0.8, label="threshold")
    ax.set_xlabel("frame")
    ax.set_ylabel("sample")
    ax.set_title("samples of the HLHL pattern (first frames)")
    ax.legend(loc="upper right")

    ax = axes[1]
    u = 1.0 / result.fit.spb
    phase = np.mod(k * u, 1.0)
    ax.plot(phase, x, ".", ms=3)
    ax.set_xlabel("equivalent-time phase (pattern periods 2 T_B)")
    ax.set_ylabel("sample")
    ax.set_title(f"equivalent-time view, step {u:.5f} periods/frame")

    ax = axes[2]
    run = spb.running_estimates(levels, **result.params)
    for name, color in (("count", "tab:orange"), ("phase_fit", "tab:blue")):
        if not run[name]:
            continue
        a = np.asarray(run[name])
        ax.plot(a[:, 0], a[:, 1], color=color, label=name)
        ax.fill_between(a[:, 0], a[:, 1] - a[:, 2], a[:, 1] + a[:, 2], color=color, alpha=0.2)
    ax.axhspan(
        result.spb_pattern - 0.01, result.spb_pattern + 0.01, color="g", alpha=0.15, label="±0.01"
    )
    ax.set_xscale("log")
    ax.set_xlabel("frames used")
    ax.set_ylabel("pattern SPB")
    lo = result.spb_pattern - 0.3
    ax.set_ylim(lo, result.spb_pattern + 0.3)
    ax.legend(loc="upper right")
    ax.set_title("estimate ± stated uncertainty vs record length")
    fig.tight_layout()
    try:
        save_figure(fig, path, dpi=90)
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------------------------
# calibrate


def _calibrate_source(args: argparse.Namespace, client: Any) -> Any:
    from ringdot.device import spb_sources as ss
    from ringdot.sim import spb_camera

    roi = ss.parse_roi(args.roi)
    if args.camera is not None:
        return ss.VideoSource(args.camera, roi=roi, live=True)
    if args.video_cmd is not None:
        return ss.VideoCommandSource(args.video_cmd, roi=roi)
    cam, trace = spb_camera.CameraSettings.parse(args.sim_camera)
    if trace is not None:
        return spb_camera.trace_file_camera(trace, cam)
    return spb_camera.config_camera(client, cam)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from ringdot.device.modbus_client import BeaconClient
    from ringdot.device.spb import CalibrationStep, calibrate
    from ringdot.errors import DeviceError

    if args.max_steps < 1:
        raise RingdotError(f"--max-steps: expected at least 1, got {args.max_steps}")
    lines: list[str] = []

    def show(step: CalibrationStep) -> None:
        text = (
            f"step {step.step}: symbol_period {step.symbol_period} "
            f"({(step.symbol_period_s or 0) * 1e3:.6f} ms)  "
            f"SPB {step.spb_protocol:.4f} ± {step.uncertainty:.4f} (pattern "
            f"{step.spb_pattern:.4f}, "
            f"{step.frames} frames, camera {step.camera_fps or 0:.4f} fps)  error {step.error:+.4f}"
        )
        if step.new_symbol_period is not None:
            text += f"  -> {step.new_symbol_period}"
        else:
            text += "  within tolerance"
        if args.json:
            lines.append(text)
        else:
            print(text, flush=True)

    with BeaconClient(
        args.port, baud=args.baud, parity=args.parity, address=args.address
    ) as client:
        source = _calibrate_source(args, client)
        try:
            result = calibrate(
                client,
                source,
                target=args.target,
                tolerance=args.tolerance,
                max_steps=args.max_steps,
                max_frames=args.max_frames,
                restore_coding=args.restore_coding,
                on_step=show,
            )
        finally:
            source.close()
    if args.json:
        from ringdot.cli.main import print_json

        print_json(result.as_dict())
    else:
        state = "saved" if result.saved else "NOT saved"
        print(f"coding {result.restored_coding} restored, applied, {state}")
    if not result.converged:
        raise DeviceError(
            f"SPB not within ±{args.tolerance:g} of {args.target:g} after {args.max_steps} "
            "step(s); "
            "the beacon's coding was restored and nothing was saved"
        )
    return 0
