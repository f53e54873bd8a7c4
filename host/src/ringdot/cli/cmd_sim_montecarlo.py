"""``ringdot sim montecarlo rbl|hial``: the §7.3.1 and §6.1 Monte Carlo studies."""

from __future__ import annotations

import argparse
from typing import Any

from ringdot.cli.outputs import writes
from ringdot.errors import RingdotError


def register(reg: Any) -> None:
    p = reg.subcommand(
        "sim", "montecarlo", "Monte Carlo error studies of RBL (§7.3.1) or HIAL (§6.1)", run
    )
    p.add_argument("study", choices=("rbl", "hial"), help="which study")
    p.add_argument(
        "--realisations",
        type=int,
        help="noise realisations per test point (default rbl 4, hial 10; thesis 20 and 800)",
    )
    p.add_argument(
        "--grid-half", type=int, default=11, help="rbl: test grid -N..N m (default 11: 23 x 23)"
    )
    p.add_argument("--outliers", default="0,1,3,5", help="rbl: outlier counts, comma separated")
    p.add_argument("--mex-step", type=float, default=0.02, help="rbl: MEX grid resolution (m)")
    p.add_argument("--no-mex", action="store_true", help="rbl: skip the (slow) MEX reference")
    p.add_argument(
        "--tilt-directions", type=int, default=12, help="hial: tilt directions swept round"
    )
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--plot", metavar="PNG", help="write error histograms")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


@writes("--plot")
def run(args: argparse.Namespace) -> int:
    from ringdot.sim import montecarlo as mc

    if args.realisations is not None and args.realisations < 1:
        raise RingdotError("--realisations: expected a positive integer")
    if args.study == "rbl":
        try:
            outliers = tuple(int(v) for v in args.outliers.split(",") if v.strip())
        except ValueError:
            raise RingdotError(
                f"--outliers: expected comma-separated integers, got {args.outliers!r}"
            ) from None
        if any(k < 0 or k > 9 for k in outliers) or not outliers:
            raise RingdotError("--outliers: counts must be between 0 and 9")
        if args.grid_half < 0 or args.mex_step <= 0:
            raise RingdotError("--grid-half must be >= 0 and --mex-step > 0")
        methods = ("rbl", "lsq", "oracle") if args.no_mex else ("rbl", "mex", "lsq", "oracle")
        cfg = mc.RblStudyConfig(
            grid_half=args.grid_half,
            realisations=args.realisations or 4,
            outliers=outliers,
            mex_step=args.mex_step,
            methods=methods,
            seed=args.seed,
        )
        res = mc.rbl_study(cfg)
        text = mc.rbl_table(res)
        summary = mc.summary_json(res, "rbl")
        specs = mc.rbl_histograms(res)
    else:
        if args.tilt_directions < 1:
            raise RingdotError("--tilt-directions: expected a positive integer")
        cfg = mc.HialStudyConfig(
            realisations=args.realisations or 10,
            tilt_directions=args.tilt_directions,
            seed=args.seed,
        )
        res = mc.hial_study(cfg)
        text = mc.hial_tables(res)
        summary = mc.summary_json(res, "hial")
        specs = []
        for study, levels in res.items():
            last = list(levels.keys())[-1]
            specs.append(
                mc.HistogramSpec(
                    f"{mc.TABLE_TITLES[study][0]}: {mc.TABLE_TITLES[study][1]} = {last} (2D)",
                    {m: v["2d"] for m, v in levels[last].items()},
                    unit="mm",
                    scale=1000.0,
                    bin_width=None,
                    limit=None,
                )
            )
    if args.plot:
        mc.plot_histograms(specs, args.plot)
    if args.json:
        from ringdot.cli.main import print_json

        print_json(summary)
    else:
        print(text)
    return 0
