"""``ringdot sim per-map``: RUPSOOK PER over SPB × threshold (Figure 5.5)."""

from __future__ import annotations

import argparse

from ringdot.cli.main import print_json
from ringdot.cli.outputs import writes


def register(reg) -> None:
    p = reg.subcommand(
        "sim", "per-map", "simulate the RUPSOOK packet error rate over SPB x threshold", _run
    )
    p.add_argument("--coding", default="rupsook", choices=("rupsook",))
    p.add_argument("--bits", type=int, required=True)
    p.add_argument("--header", choices=("long", "short"), default="long")
    p.add_argument(
        "--id",
        type=int,
        default=None,
        dest="beacon_id",
        help="transmitted ID (default alternating)",
    )
    p.add_argument("--fps", type=float, required=True)
    p.add_argument("--exposure", type=float, required=True, help="exposure time S (s)")
    p.add_argument("--low", type=float, required=True, help="low amplitude A_L")
    p.add_argument("--high", type=float, required=True, help="high amplitude A_H")
    p.add_argument("--noise", type=float, default=0.0, help="noise standard deviation")
    p.add_argument("--jitter", type=float, default=0.0, help="uniform frame jitter +- (s)")
    p.add_argument(
        "--cam-freq-error",
        type=float,
        default=0.0,
        help="camera frequency error (Hz, real - nominal)",
    )
    p.add_argument("--saturation", type=float, default=None, help="saturation level")
    p.add_argument("--bit-depth", type=int, default=None, help="quantize to this many bits")
    p.add_argument("--spb", required=True, help="SPB range a:b:step")
    p.add_argument("--thresholds", required=True, help="threshold range a:b:step")
    p.add_argument("--packets", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--plot", metavar="FILE.png", default=None)
    p.add_argument("--json", action="store_true")


@writes("--plot")
def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from ringdot.sim.permap import parse_range, per_map, plot_per_map

    res = per_map(
        coding=args.coding,
        bits=args.bits,
        header=args.header,
        beacon_id=args.beacon_id,
        fps=args.fps,
        exposure_s=args.exposure,
        low=args.low,
        high=args.high,
        spb_values=parse_range(args.spb, "spb"),
        thresholds=parse_range(args.thresholds, "thresholds"),
        packets=args.packets,
        noise_sigma=args.noise,
        jitter_s=args.jitter,
        cam_freq_error_hz=args.cam_freq_error,
        saturation=args.saturation,
        bit_depth=args.bit_depth,
        seed=args.seed,
    )
    if args.plot:
        plot_per_map(res, args.plot)
    if args.json:
        print_json(res)
    else:
        per = np.asarray(res["per"])
        ok = [s for s, row in zip(res["spb"], per, strict=False) if np.any(row == 0)]
        print(
            f"{len(res['spb'])} SPB x {len(res['threshold'])} thresholds, "
            f"{args.packets} packets each"
        )
        if ok:
            print(f"error-free cells exist for SPB {min(ok):.3f} .. {max(ok):.3f}")
        else:
            print("no error-free cell")
    return 0
