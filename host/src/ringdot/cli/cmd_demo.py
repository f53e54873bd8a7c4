"""``ringdot demo``: the embedded warehouse scenario end to end (firmware -> render -> decode ->
identify -> RBL -> pose filter), with a summary, poses JSONL, a map and an annotated frame."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ringdot.fileio import check_output


def register(reg: Any) -> None:
    p = reg.command(
        "demo",
        "run the embedded warehouse demo: real firmware traces, rendered 185 deg camera, "
        "decode, RBL positioning; writes poses, summary, map and an annotated frame",
        run,
    )
    p.add_argument(
        "--out", metavar="DIR", default="demo-out", help="output folder (default demo-out)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--short",
        action="store_true",
        help="reduced run (first 9 s of the same scenario, same code path; used by CI)",
    )
    p.add_argument("--seed", type=int, default=0, help="noise and clock-phase seed (default 0)")
    p.add_argument(
        "--video", action="store_true", help="also write the rendered frames to DIR/demo.mkv"
    )


def run(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.demo import report
    from ringdot.demo.run import demo_config, run_demo
    from ringdot.demo.scenario import warehouse

    out = Path(args.out)
    if out.is_dir():  # a folder of an earlier run: its files are replaced one by one
        check_output(out / "summary.json", "--out")
    else:
        check_output(out, "--out", folder=True)
        out.mkdir()
    scenario = warehouse(short=args.short, seed=args.seed)
    demo = run_demo(
        scenario,
        out,
        demo_config(scenario),
        video=out / "demo.mkv" if args.video else None,
    )
    summary = report.write_report(demo, out)
    if args.json:
        print_json(summary)
        return 0
    sys.stdout.write(report.summary_table(summary) + "\n\n")
    sys.stdout.write(f"wrote {out}/: summary.json poses.jsonl map.png frame.png detections.jsonl ")
    sys.stdout.write("truth.jsonl site.yaml camera.yaml trajectory.csv traces/")
    sys.stdout.write(" demo.mkv\n" if demo.video is not None else "\n")
    return 0
