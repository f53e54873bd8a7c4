"""``ringdot demo``: the embedded warehouse scenarios end to end (firmware -> render -> decode ->
identify -> RBL -> full-attitude pose -> pose filter), each with a summary, poses JSONL, a map and
an annotated frame: ``ideal`` (level camera, exact lens and survey) and ``field`` (vehicle tilt,
lens and survey errors, more mirrors and noise, dropped frames, 2 m/s; also with a simulated IMU),
each in its own folder ``DIR/<scenario>/``; ``DIR/summary.json`` has both summaries."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ringdot.fileio import check_output


def register(reg: Any) -> None:
    p = reg.command(
        "demo",
        "run the embedded warehouse demo, ideal and field scenarios: real firmware traces, "
        "rendered 185 deg camera, decode, RBL + full-attitude positioning (field: vehicle tilt, "
        "lens and survey errors, also with a simulated IMU); writes poses, summary, map and an "
        "annotated frame per scenario",
        run,
    )
    p.add_argument(
        "--out", metavar="DIR", default="demo-out", help="output folder (default demo-out)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--short",
        action="store_true",
        help="reduced run (first 9 s of ideal, 8 s of field, same code path; used by CI)",
    )
    p.add_argument("--seed", type=int, default=0, help="noise and clock-phase seed (default 0)")
    p.add_argument(
        "--scenario",
        choices=("ideal", "field", "both"),
        default="both",
        help="which scenario to run (default both)",
    )
    p.add_argument(
        "--video", action="store_true", help="also write the rendered frames to DIR/demo.mkv"
    )


def run(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.demo import report
    from ringdot.demo.run import demo_config, run_demo
    from ringdot.demo.scenario import SCENARIOS

    out = Path(args.out)
    if out.is_dir():  # a folder of an earlier run: its files are replaced one by one
        check_output(out / "summary.json", "--out")
    else:
        check_output(out, "--out", folder=True)
        out.mkdir()
    names = ("ideal", "field") if args.scenario == "both" else (args.scenario,)
    summaries: dict[str, Any] = {}
    videos: dict[str, bool] = {}
    for name in names:
        folder = out / name
        folder.mkdir(exist_ok=True)
        scenario = SCENARIOS[name](short=args.short, seed=args.seed)
        demo = run_demo(
            scenario,
            folder,
            demo_config(scenario),
            video=folder / "demo.mkv" if args.video else None,
        )
        summaries[name] = report.write_report(demo, folder)
        videos[name] = demo.video is not None
    report.write_json(out / "summary.json", summaries)
    if args.json:
        print_json(summaries)
        return 0
    for name in names:
        sys.stdout.write(f"[{name}] " + report.summary_table(summaries[name]) + "\n\n")
    files = "summary.json poses.jsonl map.png frame.png detections.jsonl truth.jsonl site.yaml "
    files += "camera.yaml trajectory.csv traces/"
    for name in names:
        extra = " poses-imu.jsonl imu.csv" if "with_imu" in summaries[name] else ""
        if "commissioned" in summaries[name]:
            extra += " site-commissioned.yaml camera-commissioned.yaml"
        extra += " demo.mkv" if videos[name] else ""
        sys.stdout.write(f"wrote {out}/{name}/: {files}{extra}\n")
    sys.stdout.write(f"wrote {out}/summary.json (both summaries)\n")
    return 0
