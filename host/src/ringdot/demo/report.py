"""The demo's own results: its summary, its map and annotated frame, and all its files.

The numbers come from :mod:`ringdot.localization.evaluation` (pose errors, identification against
the renderer's ground truth); what is specific to the demo is here:

- :func:`demo_summary`: everything as one dict (``summary.json``, ``ringdot demo --json``);
  :func:`summary_table`: the same for a terminal;
- :func:`plot_demo_map`: the run's map with the scenario drawn in (bay, racks, glossy wall,
  mirror images, the hidden beacon);
- :func:`annotated_frame`: one frame with blobs, track numbers, decoded IDs, RBL outliers, the
  mirror images and the hidden beacon marked;
- :func:`write_report`: all of it into the output folder (plus detections, ground truth and the
  scenario's inputs), returning the summary.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ringdot.demo.scenario import Scenario
from ringdot.fileio import atomic_output, write_text
from ringdot.jsonable import jsonable
from ringdot.localization import FrameResult, error_stats, identification, plot_map, pose_errors
from ringdot.localization import truth_table as _truth_table
from ringdot.sim.render import FrameTruth


def truth_table(truths: Sequence[FrameTruth]) -> dict[int, tuple[float, float, float]]:
    """frame -> true (x, y, heading) of the renderer's ground truth."""
    return _truth_table(t.to_json() for t in truths)


# ------------------------------------------------------------------------------------ summaries
def demo_summary(run: Any) -> dict[str, Any]:
    """The whole result of a :class:`ringdot.demo.run.DemoRun` as one JSON-ready dict."""
    sc = run.scenario
    results, truths = run.results, run.truths
    loc = run.summary
    table = truth_table(truths)
    n = len(results)
    _, e2d, eh = pose_errors((r.record() for r in results), table)
    _, re2d, reh = pose_errors((r.raw_record() for r in results), table)
    ident = identification(results, truths, sc.site.ids)
    sec = run.seconds
    busy = sec.get("render", 0.0) + sec.get("localize", 0.0)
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
        "first_fix_s": loc.first_fix_s,
        "fps": float(n / busy) if busy > 0 else None,
        "render_fps": float(n / sec["render"]) if sec.get("render") else None,
        "localize_fps": float(n / sec["localize"]) if sec.get("localize") else None,
        "seconds": {k: round(float(v), 3) for k, v in sec.items()},
        "raw_rbl": {
            k: v
            for k, v in error_stats(re2d, reh, n).items()
            if k in ("mean_error_m", "p90_error_m", "max_error_m", "heading_error_deg", "poses")
        },
        "observations": loc.observations,
        "outliers_rejected": loc.outliers_rejected,
        "backprojected_observations": loc.backprojected_observations,
        "method": loc.method,
        "per_beacon": ident["per_beacon"],
        "wrong_id_tracks": ident["wrong_id_tracks"],
        "identifier_events": loc.identifier_events,
        "dropped_frames": loc.dropped_frames,
        "hidden": sc.notes.get("hidden"),
        "seed": sc.notes.get("seed"),
        "solutions": _solutions(results),
        "conditions": {k: v for k, v in sc.notes.items() if k not in ("hidden", "seed")},
    }
    if run.imu is not None:
        summary["with_imu"] = variant_summary(run.imu, table, truths, sc.site.ids)
    if run.commissioned is not None:
        summary["commissioned"] = commissioned_summary(run.commissioned, table, truths, sc)
    return summary


def commissioned_summary(
    com: Any, table: Mapping[int, tuple[float, float, float]], truths: Sequence[FrameTruth], sc: Any
) -> dict[str, Any]:
    """Errors after commissioning from the drive (:func:`ringdot.demo.run.commission`), and how
    far the refined lens and survey are from the rendered truth."""
    out = variant_summary(com.plain, table, truths, sc.site.ids)
    if com.imu is not None:
        out["with_imu"] = variant_summary(com.imu, table, truths, sc.site.ids)
    true_site, true_cam = sc.render_site, sc.render_camera
    cam = com.scenario.camera
    out["principal_point_error_px"] = {
        "before": [float(sc.camera.cx - true_cam.cx), float(sc.camera.cy - true_cam.cy)],
        "after": [float(cam.cx - true_cam.cx), float(cam.cy - true_cam.cy)],
    }
    survey = {}
    for name, site in (("before", sc.site), ("after", com.scenario.site)):
        d = np.array(
            [
                np.subtract(site.by_id[i].position, true_site.by_id[i].position)
                for i in true_site.ids
            ]
        )
        survey[name] = {
            "rms_m": float(np.sqrt(np.mean(d**2))),
            "datum_m": [float(v) for v in d.mean(axis=0)],  # the mean error: where the map is
            "relative_rms_m": float(np.sqrt(np.mean((d - d.mean(axis=0)) ** 2))),
        }
    out["survey_error"] = survey
    out["rounds"] = int(com.rounds)
    out["seconds"] = round(float(com.seconds), 3)
    return out


def _solutions(results: Sequence[FrameResult]) -> dict[str, int]:
    """How many single-frame poses each solution kind gave (full-attitude, level fallbacks)."""
    counts: dict[str, int] = {}
    for r in results:
        if r.raw.valid:
            kind = r.raw.solution or "level"
            counts[kind] = counts.get(kind, 0) + 1
    return dict(sorted(counts.items()))


def variant_summary(
    variant: Any,
    table: Mapping[int, tuple[float, float, float]],
    truths: Sequence[FrameTruth],
    ids: Sequence[int],
) -> dict[str, Any]:
    """Errors and identification of a second localisation of the same frames (with an IMU)."""
    results = variant.results
    n = len(results)
    _, e2d, eh = pose_errors((r.record() for r in results), table)
    ident = identification(results, truths, ids)
    return {
        **error_stats(e2d, eh, n),
        "wrong_ids": ident["wrong_ids"],
        "identified": len(ident["identified_ids"]),
        "method": variant.method,
        "solutions": _solutions(results),
    }


def _cm(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f} cm"


def _s(v: float | None) -> str:
    return "-" if v is None else f"{round(v, 2) + 0.0:.2f} s"


def summary_table(s: Mapping[str, Any]) -> str:
    """Human-readable summary of :func:`demo_summary`."""
    raw = s.get("raw_rbl", {})
    imu = s.get("with_imu")
    imu_lines = []
    if imu is not None:
        imu_lines = [
            f"  with the simulated IMU: 2D error mean {_cm(imu['mean_error_m'])}, "
            f"p90 {_cm(imu['p90_error_m'])}, max {_cm(imu['max_error_m'])}; heading "
            f"{imu['heading_error_deg']:.3f} deg; wrong IDs {imu['wrong_ids']}"
        ]
    com = s.get("commissioned")
    if com is not None:
        after = com["survey_error"]["after"]
        imu_text = ""
        if com.get("with_imu") is not None:
            imu_text = f", with the IMU {_cm(com['with_imu']['mean_error_m'])}"
        imu_lines.append(
            f"  commissioned from this drive (calibrate camera, survey refine --survey-std; "
            f"{com['rounds']} rounds): "
            f"2D error mean {_cm(com['mean_error_m'])}, p90 {_cm(com['p90_error_m'])}{imu_text}; "
            f"survey {_cm(com['survey_error']['before']['relative_rms_m'])} -> "
            f"{_cm(after['relative_rms_m'])} rms relative, datum "
            f"{_cm(float(np.hypot(after['datum_m'][0], after['datum_m'][1])))} (unobservable)"
        )
    lines = [
        f"ringdot demo: {s['scenario']}, {s['duration_s']:.1f} s, {s['frames']} frames, "
        f"{s['beacons']} beacons",
        f"  2D error ({s['method']}): mean {_cm(s['mean_error_m'])}, p90 {_cm(s['p90_error_m'])}, "
        f"max {_cm(s['max_error_m'])}   (single-frame: mean {_cm(raw.get('mean_error_m'))}, "
        f"p90 {_cm(raw.get('p90_error_m'))}, max {_cm(raw.get('max_error_m'))})",
        f"  heading error: mean {s['heading_error_deg']:.3f} deg, "
        f"p90 {s['p90_heading_error_deg']:.3f} deg, max {s['max_heading_error_deg']:.3f} deg",
        *imu_lines,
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


def draw_scenario(ax: Any, scenario: Scenario) -> None:
    """The bay, the racks, the glossy wall and the beacons' mirror images in it."""
    from matplotlib.patches import Rectangle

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
        pos = scenario.site.positions()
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


def plot_demo_map(
    path: Path,
    scenario: Scenario,
    records: Sequence[Mapping[str, Any]],
    truth: Mapping[int, tuple[float, float, float]],
    title: str = "",
) -> None:
    """The run's map (:func:`ringdot.localization.plot_map`) with the scenario drawn in and the
    hidden beacon in red, labelled with its hidden interval."""
    notes: dict[int, list[str]] = {}
    for h in scenario.hidden:
        notes.setdefault(h.id, []).append(f"hidden {h.t_start:.1f}-{h.t_end:.1f} s")
    plot_map(
        path,
        scenario.site,
        records,
        truth,
        title=title,
        draw_scene=lambda ax: draw_scenario(ax, scenario),
        highlight_ids={h.id for h in scenario.hidden},
        beacon_notes={i: ", ".join(n) for i, n in notes.items()},
    )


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
    from ringdot.formats.camera import write_camera
    from ringdot.formats.detections import write_detections
    from ringdot.formats.jsonl import write_jsonl
    from ringdot.formats.poses import write_poses
    from ringdot.formats.site import write_site
    from ringdot.formats.trajectory import write_trajectory

    sc = run.scenario
    summary = demo_summary(run)
    records = [r.record() for r in run.results]
    write_poses(out / "poses.jsonl", records)
    write_detections(out / "detections.jsonl", (r.detections for r in run.results))
    write_jsonl(out / "truth.jsonl", (t.to_json() for t in run.truths))
    if run.imu is not None:
        from ringdot.formats.imu import write_imu

        write_poses(out / "poses-imu.jsonl", [r.record() for r in run.imu.results])
        if run.imu.samples is not None:
            write_imu(run.imu.samples, out / "imu.csv")
    write_site(sc.site, out / "site.yaml")
    write_camera(sc.camera, out / "camera.yaml")
    if run.commissioned is not None:
        write_site(run.commissioned.scenario.site, out / "site-commissioned.yaml")
        write_camera(run.commissioned.scenario.camera, out / "camera-commissioned.yaml")
    write_trajectory(sc.trajectory, out / "trajectory.csv")
    plot_demo_map(
        out / "map.png",
        sc,
        records,
        truth_table(run.truths),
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
        "poses_imu": str(out / "poses-imu.jsonl") if run.imu is not None else None,
        "imu": str(out / "imu.csv") if run.imu is not None else None,
        "site_commissioned": str(out / "site-commissioned.yaml") if run.commissioned else None,
        "camera_commissioned": str(out / "camera-commissioned.yaml") if run.commissioned else None,
    }
    write_json(out / "summary.json", summary)
    return summary
