"""Results of a localisation run against ground truth: numbers, files and pictures.

- :func:`pose_errors` / :func:`error_stats`: 2D position and heading error of poses (poses JSONL
  objects) against ground truth (renderer ground-truth JSONL objects), matched by frame number.
- :func:`identification`: per beacon, when it first came into view (direct image on the sensor,
  not occluded), when a track on it first showed its ID, and the latency; tracks showing an ID that
  is not the light they sit on (wrong IDs); mirror images showing their beacon's ID.
- :func:`demo_summary`: everything as one dict (``summary.json``, ``ringdot demo --json``);
  :func:`summary_table`: the same for a terminal.
- :func:`plot_map`: bay, racks, glossy wall, beacons, true path, estimated path coloured by error.
- :func:`annotated_frame`: one frame with blobs, track numbers, decoded IDs, RBL outliers, the
  mirror images and the hidden beacon marked.
- :func:`write_report`: all of it into the output folder (plus detections, ground truth and the
  scenario's inputs), returning the summary.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ringdot.demo.localizer import FrameResult
from ringdot.fileio import atomic_output, write_text
from ringdot.jsonable import jsonable
from ringdot.sim.render import FrameTruth

MATCH_PX = 15.0
"""A track belongs to the nearest projected light centre within this many pixels."""


# ----------------------------------------------------------------------------------- pose errors
def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def truth_table(truths: Iterable[Any]) -> dict[int, tuple[float, float, float]]:
    """frame -> (x, y, heading) from :class:`FrameTruth` objects or ground-truth JSONL dicts."""
    out: dict[int, tuple[float, float, float]] = {}
    for tr in truths:
        if isinstance(tr, FrameTruth):
            p = tr.pose
            out[int(tr.frame)] = (float(p.position[0]), float(p.position[1]), float(p.heading))
        else:
            out[int(tr["frame"])] = (float(tr["x"]), float(tr["y"]), float(tr["heading"]))
    return out


def pose_errors(
    records: Iterable[Mapping[str, Any]], truth: Mapping[int, tuple[float, float, float]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frames, 2D errors m, absolute heading errors rad) of the poses that have x, y, heading and
    a ground-truth frame."""
    frames, e2d, eh = [], [], []
    for rec in records:
        x, y, h = rec.get("x"), rec.get("y"), rec.get("heading")
        f = rec.get("frame")
        if x is None or y is None or h is None or f not in truth:
            continue
        tx, ty, th = truth[f]
        frames.append(int(f))
        e2d.append(math.hypot(float(x) - tx, float(y) - ty))
        eh.append(abs(_wrap(float(h) - th)))
    return np.array(frames, dtype=int), np.array(e2d), np.array(eh)


def error_stats(e2d: np.ndarray, eh: np.ndarray, frames_total: int) -> dict[str, Any]:
    """Mean / p90 / max of the 2D error (m) and heading error (deg), and the share of frames with a
    pose."""
    if len(e2d) == 0:
        nan = float("nan")
        return {
            "mean_error_m": nan,
            "p90_error_m": nan,
            "max_error_m": nan,
            "heading_error_deg": nan,
            "p90_heading_error_deg": nan,
            "max_heading_error_deg": nan,
            "poses": 0,
            "pose_fraction": 0.0,
        }
    hd = np.degrees(eh)
    return {
        "mean_error_m": float(np.mean(e2d)),
        "p90_error_m": float(np.percentile(e2d, 90)),
        "max_error_m": float(np.max(e2d)),
        "heading_error_deg": float(np.mean(hd)),
        "p90_heading_error_deg": float(np.percentile(hd, 90)),
        "max_heading_error_deg": float(np.max(hd)),
        "poses": int(len(e2d)),
        "pose_fraction": float(len(e2d) / frames_total) if frames_total else 0.0,
    }


# -------------------------------------------------------------------------------- identification
def _views(truth: FrameTruth) -> list:
    return [v for v in truth.views if v.in_image and v.kind in ("beacon", "reflection")]


def match_tracks(result: FrameResult, truth: FrameTruth) -> list[tuple[Any, Any]]:
    """(track record, nearest truth view or None) for every visible track of a frame."""
    views = _views(truth)
    pts = np.array([(v.u, v.v) for v in views], dtype=float).reshape(-1, 2)
    out = []
    for r in result.detections.tracks:
        if not r.visible or not (math.isfinite(r.u) and math.isfinite(r.v)):
            continue
        if len(pts) == 0:
            out.append((r, None))
            continue
        d = np.hypot(pts[:, 0] - r.u, pts[:, 1] - r.v)
        j = int(np.argmin(d))
        out.append((r, views[j] if d[j] <= MATCH_PX else None))
    return out


def identification(
    results: Sequence[FrameResult], truths: Sequence[FrameTruth], beacon_ids: Sequence[int]
) -> dict[str, Any]:
    """Per-beacon first view / first identification / latency, wrong IDs, mirror images with IDs."""
    first_seen: dict[int, float] = {}
    first_id: dict[int, float] = {}
    frames_seen: dict[int, int] = {i: 0 for i in beacon_ids}
    frames_inlier: dict[int, int] = {i: 0 for i in beacon_ids}
    wrong_pairs: set[tuple[int, int]] = set()
    wrong_frames = 0
    reflection_frames = 0
    reflection_used = 0
    for res, truth in zip(results, truths, strict=True):
        for v in truth.views:
            if v.kind == "beacon" and v.in_image and not v.occluded and v.id in frames_seen:
                frames_seen[v.id] += 1
                first_seen.setdefault(int(v.id), truth.t)
        for i in res.record().get("inliers") or []:
            if int(i) in frames_inlier:
                frames_inlier[int(i)] += 1
        for r, view in match_tracks(res, truth):
            if r.id is None:
                continue
            if view is None or view.id != r.id:
                wrong_pairs.add((r.track, int(r.id)))
                wrong_frames += 1
                continue
            if view.kind == "reflection":
                reflection_frames += 1
                if r.track in res.tracks:
                    # the mirror image (not the beacon) was the observation handed to RBL
                    reflection_used += 1
                continue
            first_id.setdefault(int(r.id), truth.t)
    per_beacon = []
    for i in beacon_ids:
        seen = first_seen.get(i)
        ident = first_id.get(i)
        per_beacon.append(
            {
                "id": int(i),
                "first_in_view_s": seen,
                "identified_s": ident,
                "latency_s": None if seen is None or ident is None else max(0.0, ident - seen),
                "frames_in_view": frames_seen[i],
                "frames_inlier": frames_inlier[i],
            }
        )
    lat = [b["latency_s"] for b in per_beacon if b["latency_s"] is not None]
    return {
        "per_beacon": per_beacon,
        "identified_ids": sorted(first_id),
        "in_view_ids": sorted(first_seen),
        "wrong_ids": len(wrong_pairs),
        "wrong_id_frames": wrong_frames,
        "wrong_id_tracks": [{"track": t, "id": i} for t, i in sorted(wrong_pairs)],
        "reflection_id_frames": reflection_frames,
        "reflection_observations_used": reflection_used,
        "mean_latency_s": float(np.mean(lat)) if lat else None,
        "max_latency_s": float(np.max(lat)) if lat else None,
    }


# ------------------------------------------------------------------------------------ summaries
def outlier_counts(results: Sequence[FrameResult]) -> dict[str, int]:
    """Observations handed to RBL and how many it rejected as outliers (raw, per-frame poses)."""
    obs = sum(len(r.ids) for r in results)
    rejected = sum(len(r.raw.outliers) for r in results if r.raw.valid)
    named = sum(len(r.backprojected) for r in results)
    return {
        "observations": int(obs),
        "outliers_rejected": int(rejected),
        "backprojected_observations": int(named),
    }


def demo_summary(run: Any) -> dict[str, Any]:
    """The whole result of a :class:`ringdot.demo.run.DemoRun` as one JSON-ready dict."""
    sc = run.scenario
    results, truths = run.results, run.truths
    table = truth_table(truths)
    n = len(results)
    _, e2d, eh = pose_errors((r.record() for r in results), table)
    raw_records = [r.raw.to_record(r.ids, frame=r.frame, t=r.t) for r in results]
    _, re2d, reh = pose_errors(raw_records, table)
    ident = identification(results, truths, sc.site.ids)
    sec = run.seconds
    busy = sec.get("render", 0.0) + sec.get("localize", 0.0)
    first_fix = next((r.t for r in results if r.pose.valid), None)
    summary: dict[str, Any] = {
        "scenario": sc.name,
        "duration_s": float(sc.duration),
        "frames": n,
        "beacons": len(sc.site.beacons),
        "identified": len(ident["identified_ids"]),
        "beacons_in_view": len(ident["in_view_ids"]),
        **error_stats(e2d, eh, n),
        "wrong_ids": ident["wrong_ids"],
        "wrong_id_frames": ident["wrong_id_frames"],
        "reflection_id_frames": ident["reflection_id_frames"],
        "reflection_observations_used": ident["reflection_observations_used"],
        "mean_latency_s": ident["mean_latency_s"],
        "max_latency_s": ident["max_latency_s"],
        "first_fix_s": first_fix,
        "fps": float(n / busy) if busy > 0 else None,
        "render_fps": float(n / sec["render"]) if sec.get("render") else None,
        "localize_fps": float(n / sec["localize"]) if sec.get("localize") else None,
        "seconds": {k: round(float(v), 3) for k, v in sec.items()},
        "raw_rbl": {
            k: v
            for k, v in error_stats(re2d, reh, n).items()
            if k in ("mean_error_m", "p90_error_m", "max_error_m", "heading_error_deg", "poses")
        },
        **outlier_counts(results),
        "method": next((r.pose.method for r in results if r.pose.method), "rbl"),
        "per_beacon": ident["per_beacon"],
        "wrong_id_tracks": ident["wrong_id_tracks"],
        "identifier_events": run.pipeline_summary.get("events", {}),
        "dropped_frames": run.pipeline_summary.get("dropped", 0),
        "hidden": sc.notes.get("hidden"),
        "seed": sc.notes.get("seed"),
    }
    return summary


def _cm(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f} cm"


def _s(v: float | None) -> str:
    return "-" if v is None else f"{round(v, 2) + 0.0:.2f} s"


def summary_table(s: Mapping[str, Any]) -> str:
    """Human-readable summary of :func:`demo_summary`."""
    raw = s.get("raw_rbl", {})
    lines = [
        f"ringdot demo: {s['scenario']}, {s['duration_s']:.1f} s, {s['frames']} frames, "
        f"{s['beacons']} beacons",
        f"  2D error ({s['method']}): mean {_cm(s['mean_error_m'])}, p90 {_cm(s['p90_error_m'])}, "
        f"max {_cm(s['max_error_m'])}   (single-frame RBL: mean {_cm(raw.get('mean_error_m'))}, "
        f"p90 {_cm(raw.get('p90_error_m'))}, max {_cm(raw.get('max_error_m'))})",
        f"  heading error: mean {s['heading_error_deg']:.3f} deg, "
        f"p90 {s['p90_heading_error_deg']:.3f} deg, max {s['max_heading_error_deg']:.3f} deg",
        f"  poses: {s['poses']}/{s['frames']} frames ({100 * s['pose_fraction']:.1f} %), "
        f"first fix at {_s(s['first_fix_s'])}",
        f"  identified {s['identified']}/{s['beacons']} beacons "
        f"({s['beacons_in_view']} came into view), wrong IDs {s['wrong_ids']}, "
        f"mirror-image frames with an ID {s['reflection_id_frames']} "
        f"(used for positioning {s['reflection_observations_used']}), "
        f"RBL outliers rejected {s['outliers_rejected']}/{s['observations']}, "
        f"named by back-projection {s['backprojected_observations']}",
        f"  speed: {s['fps']:.1f} frames/s end to end (render {s['render_fps']:.1f}, "
        f"decode+locate {s['localize_fps']:.1f}); firmware traces "
        f"{s['seconds'].get('firmware', 0):.2f} s",
        "",
        "    id  in view at  decoded at   latency   frames in view  RBL inlier",
    ]
    for b in s["per_beacon"]:
        lines.append(
            f"  {b['id']:>4}  {_s(b['first_in_view_s']):>10}  {_s(b['identified_s']):>10}  "
            f"{_s(b['latency_s']):>8}  {b['frames_in_view']:>15}  {b['frames_inlier']:>10}"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------- pictures
def write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON atomically."""
    write_text(path, json.dumps(jsonable(obj), indent=2) + "\n")


def _atomic_png(path: Path, write) -> None:
    with atomic_output(path, ".png") as tmp:
        write(str(tmp))


def plot_map(
    path: Path,
    site: Any,
    records: Sequence[Mapping[str, Any]],
    truth: Mapping[int, tuple[float, float, float]] | None = None,
    scenario: Any = None,
    title: str = "",
) -> None:
    """Map PNG: beacons (IDs), the true path, the estimated poses coloured by their 2D error (or
    plain when there is no truth); with a scenario also the bay, racks, glossy wall, mirror images
    and the hidden beacon."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(10, 7.2))
    hidden_ids: set[int] = set()
    if scenario is not None:
        x0, y0, x1, y1 = scenario.bay
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=2, color="0.3"))
        for k, (rx0, ry0, rx1, ry1, rz) in enumerate(scenario.racks):
            ax.add_patch(
                Rectangle(
                    (rx0, ry0),
                    rx1 - rx0,
                    ry1 - ry0,
                    color="0.75",
                    label=f"racks ({rz:g} m high)" if k == 0 else None,
                )
            )
        if scenario.glossy_wall_y is not None:
            gy = scenario.glossy_wall_y
            ax.plot([x0, x1], [gy, gy], color="tab:cyan", lw=5, alpha=0.7, label="glossy wall")
            pos = site.positions()
            my = 2 * gy - pos[:, 1]
            near = np.abs(pos[:, 1] - gy) < 5.0
            ax.scatter(
                pos[near, 0],
                my[near],
                marker="^",
                facecolors="none",
                edgecolors="tab:cyan",
                label="mirror images",
            )
        hidden_ids = {h.id for h in scenario.hidden}
    pos = site.positions()
    colors = ["tab:red" if b.id in hidden_ids else "k" for b in site.beacons]
    ax.scatter(pos[:, 0], pos[:, 1], marker="^", c=colors, s=60, label="beacons", zorder=3)
    for b in site.beacons:
        label = f"{b.id}\n{b.position[2]:.1f} m"
        if scenario is not None:
            for h in scenario.hidden:
                if h.id == b.id:
                    label += f" (hidden {h.t_start:.1f}-{h.t_end:.1f} s)"
        ax.annotate(label, b.position[:2], xytext=(5, 4), textcoords="offset points", fontsize=7)
    if truth:
        tt = np.array([truth[f] for f in sorted(truth)])
        ax.plot(tt[:, 0], tt[:, 1], "-", color="k", lw=1.2, label="true path", zorder=2)
        ax.plot(*tt[0, :2], "o", color="tab:green", ms=7, zorder=5, label="start")
        ax.plot(*tt[-1, :2], "s", color="tab:red", ms=6, zorder=5, label="end")
    est = [(r["frame"], r["x"], r["y"]) for r in records if r.get("x") is not None and r.get("y")]
    if est:
        e = np.array(est, dtype=float)
        if truth:
            err = np.array(
                [
                    math.hypot(x - truth[int(f)][0], y - truth[int(f)][1])
                    if int(f) in truth
                    else np.nan
                    for f, x, y in est
                ]
            )
            finite = err[np.isfinite(err)]
            top = max(1.0, 100 * float(np.percentile(finite, 99))) if len(finite) else 1.0
            sc = ax.scatter(
                e[:, 1],
                e[:, 2],
                c=100 * err,
                cmap="viridis",
                vmin=0.0,
                vmax=top,
                s=6,
                zorder=4,
                label="estimate",
            )
            cb = fig.colorbar(sc, ax=ax, shrink=0.6, location="bottom", pad=0.08, extend="max")
            cb.set_label("2D error [cm] (colour scale to the 99th percentile)")
        else:
            ax.plot(e[:, 1], e[:, 2], ".", ms=3, color="tab:blue", label="estimate", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.8)
    fig.tight_layout()
    _atomic_png(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def annotated_frame(
    path: Path, image: np.ndarray, result: FrameResult, truth: FrameTruth | None = None
) -> None:
    """PNG of one frame: tracks with numbers and IDs (green: confirmed), RBL outliers (red ring),
    and from the ground truth the mirror images (cyan) and hidden beacons (red X)."""
    import cv2

    from ringdot.vision.annotate import draw_annotations

    img = image if image.dtype == np.uint8 else cv2.convertScaleAbs(image)
    lut = np.clip(255.0 * (np.arange(256) / 255.0) ** 0.45, 0, 255).astype(np.uint8)
    out = draw_annotations(cv2.LUT(img, lut), result.detections)
    rec = result.record()
    outliers = {int(i) for i in rec.get("outliers") or []}
    for r in result.detections.tracks:
        if r.id is not None and int(r.id) in outliers and math.isfinite(r.u):
            cv2.circle(out, (int(round(r.u)), int(round(r.v))), 14, (0, 0, 255), 2, cv2.LINE_AA)
    if truth is not None:
        for v in truth.views:
            if not v.in_image:
                continue
            c = (int(round(v.u)), int(round(v.v)))
            if v.kind == "reflection":
                cv2.drawMarker(out, c, (255, 255, 0), cv2.MARKER_DIAMOND, 18, 1, cv2.LINE_AA)
                cv2.putText(
                    out,
                    f"mirror {v.id}",
                    (c[0] - 30, c[1] + 22),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.4,
                    (255, 255, 0),
                    1,
                    cv2.LINE_AA,
                )
            elif v.kind == "beacon" and v.occluded:
                cv2.drawMarker(out, c, (0, 0, 255), cv2.MARKER_TILTED_CROSS, 16, 2, cv2.LINE_AA)
                cv2.putText(
                    out,
                    f"{v.id} occluded",
                    (c[0] - 30, c[1] - 14),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.4,
                    (0, 0, 255),
                    1,
                    cv2.LINE_AA,
                )
    p = result.pose
    text = f"t {result.t:.2f} s  ids {len(result.ids)}"
    if p.valid:
        text += f"  pose x {p.x:.3f} y {p.y:.3f} m  heading {math.degrees(p.heading):.1f} deg"
        if truth is not None:
            e = math.hypot(p.x - truth.pose.position[0], p.y - truth.pose.position[1])
            text += f"  error {100 * e:.1f} cm"
    cv2.putText(out, text, (5, 34), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (230, 230, 230), 1, cv2.LINE_AA)

    def write(tmp: str) -> None:
        if not cv2.imwrite(tmp, out, [cv2.IMWRITE_PNG_COMPRESSION, 6]):
            raise OSError(f"{path}: cannot write PNG")

    _atomic_png(Path(path), write)


# ---------------------------------------------------------------------------------- all files
def write_report(run: Any, out: Path) -> dict[str, Any]:
    """Summary, poses, detections, ground truth, the inputs (site, camera, trajectory), map and
    annotated frame, all into ``out``."""
    from ringdot.camera import save_camera
    from ringdot.position.bearings import write_jsonl_atomic, write_poses
    from ringdot.sim.trajectory import save_trajectory
    from ringdot.site import save_site
    from ringdot.vision.detections import write_detections

    sc = run.scenario
    summary = demo_summary(run)
    records = [r.record() for r in run.results]
    write_poses(out / "poses.jsonl", records)
    write_detections(out / "detections.jsonl", (r.detections for r in run.results))
    write_jsonl_atomic(out / "truth.jsonl", (t.to_json() for t in run.truths))
    save_site(sc.site, out / "site.yaml")
    save_camera(sc.camera, out / "camera.yaml")
    save_trajectory(sc.trajectory, out / "trajectory.csv")
    plot_map(
        out / "map.png",
        sc.site,
        records,
        truth_table(run.truths),
        sc,
        title=(
            f"{sc.name}: mean 2D error {100 * summary['mean_error_m']:.1f} cm, "
            f"p90 {100 * summary['p90_error_m']:.1f} cm, max {100 * summary['max_error_m']:.1f} cm"
        ),
    )
    if run.snapshot is not None:
        image, res, truth = run.snapshot
        annotated_frame(out / "frame.png", image, res, truth)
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
    write_json(out / "summary.json", summary)
    return summary
