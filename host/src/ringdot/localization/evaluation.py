"""A localisation run against ground truth: pose errors and beacon identification.

Ground truth comes in two shapes, both without importing the simulator:

- poses: ground-truth JSONL objects ``{frame, x, y, heading, ...}`` (docs/formats.md; written by
  ``ringdot sim render --truth`` and ``ringdot demo``), turned into a frame -> (x, y, heading)
  table by :func:`truth_table` and matched to estimated poses by frame number;
- beacon views: per frame, where every light (beacon or mirror image) projects and whether it is
  hidden (:class:`TruthFrame`, which the renderer's ``FrameTruth`` satisfies); a track belongs to
  the nearest projected centre within :data:`MATCH_PX`, which tells a wrong ID from a right one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ringdot.localization.localizer import FrameResult
from ringdot.position.angles import wrap
from ringdot.vision.detections import TrackRecord

MATCH_PX = 15.0
"""A track belongs to the nearest projected light centre within this many pixels."""

TruthPoses = Mapping[int, tuple[float, float, float]]
"""frame -> true (x, y, heading)."""


class TruthView(Protocol):
    """Where one light projects in one frame."""

    id: int
    u: float
    v: float
    kind: str
    """``beacon`` (the direct image) or ``reflection`` (a mirror image)."""
    in_image: bool
    occluded: bool


class TruthFrame(Protocol):
    """Ground truth of one frame's beacon views."""

    frame: int
    t: float
    views: Sequence[TruthView]


# ----------------------------------------------------------------------------------- pose errors
def truth_table(records: Iterable[Mapping[str, Any]]) -> dict[int, tuple[float, float, float]]:
    """frame -> (x, y, heading) from ground-truth JSONL objects."""
    return {int(r["frame"]): (float(r["x"]), float(r["y"]), float(r["heading"])) for r in records}


def pose_errors(
    records: Iterable[Mapping[str, Any]], truth: TruthPoses
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frames, 2D errors m, absolute heading errors rad) of the poses (poses JSONL objects) that
    have x, y, heading and a ground-truth frame."""
    frames, e2d, eh = [], [], []
    for rec in records:
        x, y, h = rec.get("x"), rec.get("y"), rec.get("heading")
        f = rec.get("frame")
        if x is None or y is None or h is None or f not in truth:
            continue
        tx, ty, th = truth[f]
        frames.append(int(f))
        e2d.append(math.hypot(float(x) - tx, float(y) - ty))
        eh.append(abs(float(wrap(float(h) - th))))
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


def run_errors(records: Sequence[Mapping[str, Any]], truth: TruthPoses) -> dict[str, Any]:
    """:func:`error_stats` of poses JSONL objects against a truth table."""
    _, e2d, eh = pose_errors(records, truth)
    return error_stats(e2d, eh, len(records))


# -------------------------------------------------------------------------------- identification
def match_tracks(
    result: FrameResult, truth: TruthFrame
) -> list[tuple[TrackRecord, TruthView | None]]:
    """(track record, nearest truth view or None) for every visible track of a frame."""
    views = [v for v in truth.views if v.in_image and v.kind in ("beacon", "reflection")]
    pts = np.array([(v.u, v.v) for v in views], dtype=float).reshape(-1, 2)
    out: list[tuple[TrackRecord, TruthView | None]] = []
    for r in result.detections.tracks:
        if not r.visible or not (math.isfinite(r.u) and math.isfinite(r.v)):
            continue
        if len(pts) == 0:
            out.append((r, None))
            continue
        d = np.hypot(pts[:, 0] - r.u, pts[:, 1] - r.v)
        j = int(np.argmin(d))
        if r.id is not None:
            # Two lights closer than the match radius (e.g. neighbouring mirror images) make the
            # nearest one an arbitrary pick: a light with the track's ID within reach counts.
            same = [k for k in np.flatnonzero(d <= MATCH_PX) if views[k].id == r.id]
            if same:
                j = min(same, key=lambda k: d[k])
        out.append((r, views[j] if d[j] <= MATCH_PX else None))
    return out


class IdentificationTally:
    """Per-beacon first view / first identification / latency, wrong IDs, mirror images with IDs,
    fed one frame at a time (:meth:`add`) so that a run need not keep its frames.

    A beacon is in view when its direct image is on the sensor and not occluded; it is identified
    when a track on that direct image first shows its ID. A track showing an ID that is not the
    light it sits on is a wrong ID; a mirror image showing its beacon's ID is counted apart (and
    whether RBL was handed it).
    """

    def __init__(self, beacon_ids: Sequence[int]) -> None:
        self.beacon_ids = [int(i) for i in beacon_ids]
        self.first_seen: dict[int, float] = {}
        self.first_id: dict[int, float] = {}
        self.frames_seen: dict[int, int] = {i: 0 for i in self.beacon_ids}
        self.frames_inlier: dict[int, int] = {i: 0 for i in self.beacon_ids}
        self.wrong_pairs: set[tuple[int, int]] = set()
        self.wrong_frames = 0
        self.reflection_frames = 0
        self.reflection_used = 0

    def add(self, res: FrameResult, truth: TruthFrame) -> None:
        for v in truth.views:
            if v.kind == "beacon" and v.in_image and not v.occluded and v.id in self.frames_seen:
                self.frames_seen[v.id] += 1
                self.first_seen.setdefault(int(v.id), truth.t)
        for i in res.record().get("inliers") or []:
            if int(i) in self.frames_inlier:
                self.frames_inlier[int(i)] += 1
        for r, view in match_tracks(res, truth):
            if r.id is None:
                continue
            if view is None or view.id != r.id:
                self.wrong_pairs.add((r.track, int(r.id)))
                self.wrong_frames += 1
                continue
            if view.kind == "reflection":
                self.reflection_frames += 1
                if r.track in res.tracks:
                    # the mirror image (not the beacon) was the observation handed to RBL
                    self.reflection_used += 1
                continue
            self.first_id.setdefault(int(r.id), truth.t)

    @property
    def wrong_ids(self) -> int:
        """Distinct (track, ID) pairs where a track showed an ID not its own."""
        return len(self.wrong_pairs)

    def to_json(self) -> dict[str, Any]:
        per_beacon = []
        for i in self.beacon_ids:
            seen = self.first_seen.get(i)
            ident = self.first_id.get(i)
            per_beacon.append(
                {
                    "id": i,
                    "first_in_view_s": seen,
                    "identified_s": ident,
                    "latency_s": None if seen is None or ident is None else max(0.0, ident - seen),
                    "frames_in_view": self.frames_seen[i],
                    "frames_inlier": self.frames_inlier[i],
                }
            )
        lat = [b["latency_s"] for b in per_beacon if b["latency_s"] is not None]
        return {
            "per_beacon": per_beacon,
            "identified_ids": sorted(self.first_id),
            "in_view_ids": sorted(self.first_seen),
            "wrong_ids": self.wrong_ids,
            "wrong_id_frames": self.wrong_frames,
            "wrong_id_tracks": [{"track": t, "id": i} for t, i in sorted(self.wrong_pairs)],
            "reflection_id_frames": self.reflection_frames,
            "reflection_observations_used": self.reflection_used,
            "mean_latency_s": float(np.mean(lat)) if lat else None,
            "max_latency_s": float(np.max(lat)) if lat else None,
        }


def identification(
    results: Sequence[FrameResult], truths: Sequence[TruthFrame], beacon_ids: Sequence[int]
) -> dict[str, Any]:
    """:class:`IdentificationTally` over a whole run (results and truths frame by frame)."""
    tally = IdentificationTally(beacon_ids)
    for res, truth in zip(results, truths, strict=True):
        tally.add(res, truth)
    return tally.to_json()
