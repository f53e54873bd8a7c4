"""``ringdot demo``: the embedded warehouse scenario end to end (firmware -> render -> decode ->
identify -> RBL -> pose filter), with a summary, poses JSONL, a map and an annotated frame."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from ringdot.errors import RingdotError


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


def _write_json(path: Path, obj: Any) -> None:
    from ringdot.cli.main import _clean
    from ringdot.demo.report import readable_mode

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(_clean(obj), fh, indent=2)
            fh.write("\n")
        readable_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_outputs(run: Any, out: Path) -> dict[str, Any]:
    """Summary, poses, detections, ground truth, the inputs (site, camera, trajectory), map and
    annotated frame, all into ``out``."""
    from ringdot.camera import save_camera
    from ringdot.demo import report
    from ringdot.position.bearings import write_jsonl_atomic, write_poses
    from ringdot.sim.trajectory import save_trajectory
    from ringdot.site import save_site
    from ringdot.vision.detections import write_detections

    sc = run.scenario
    summary = report.demo_summary(run)
    records = [r.record() for r in run.results]
    write_poses(out / "poses.jsonl", records)
    write_detections(out / "detections.jsonl", (r.detections for r in run.results))
    write_jsonl_atomic(out / "truth.jsonl", (t.to_json() for t in run.truths))
    save_site(sc.site, out / "site.yaml")
    save_camera(sc.camera, out / "camera.yaml")
    save_trajectory(sc.trajectory, out / "trajectory.csv")
    report.plot_map(
        out / "map.png",
        sc.site,
        records,
        report.truth_table(run.truths),
        sc,
        title=(
            f"{sc.name}: mean 2D error {100 * summary['mean_error_m']:.1f} cm, "
            f"p90 {100 * summary['p90_error_m']:.1f} cm, max {100 * summary['max_error_m']:.1f} cm"
        ),
    )
    if run.snapshot is not None:
        image, res, truth = run.snapshot
        report.annotated_frame(out / "frame.png", image, res, truth)
    summary["files"] = {
        "summary": str(out / "summary.json"),
        "poses": str(out / "poses.jsonl"),
        "detections": str(out / "detections.jsonl"),
        "truth": str(out / "truth.jsonl"),
        "map": str(out / "map.png"),
        "frame": str(out / "frame.png") if run.snapshot is not None else None,
        "site": str(out / "site.yaml"),
        "camera": str(out / "camera.yaml"),
        "trajectory": str(out / "trajectory.csv"),
        "traces": str(out / "traces"),
        "video": str(run.video) if run.video is not None else None,
    }
    _write_json(out / "summary.json", summary)
    return summary


def run(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.demo import report
    from ringdot.demo.run import demo_config, run_demo
    from ringdot.demo.scenario import warehouse

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RingdotError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    scenario = warehouse(short=args.short, seed=args.seed)
    demo = run_demo(
        scenario,
        out,
        demo_config(scenario),
        video=out / "demo.mkv" if args.video else None,
    )
    summary = write_outputs(demo, out)
    if args.json:
        print_json(summary)
        return 0
    sys.stdout.write(report.summary_table(summary) + "\n\n")
    sys.stdout.write(f"wrote {out}/: summary.json poses.jsonl map.png frame.png detections.jsonl ")
    sys.stdout.write("truth.jsonl site.yaml camera.yaml trajectory.csv traces/")
    sys.stdout.write(" demo.mkv\n" if demo.video is not None else "\n")
    return 0
