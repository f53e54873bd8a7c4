"""A drive's identified beacon pixels, the input of camera calibration and survey refinement.

Read from a detections file (every visible, identified track with a finite centroid) or made by
running the localisation pipeline on a video (the observations it hands to the positioner,
back-projected names included). Frames with fewer than ``min_beacons`` are left out.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ringdot.camera.model import CameraModel
from ringdot.errors import RingdotError
from ringdot.site import Site


@dataclass(frozen=True)
class DriveObservations:
    """Observation k: beacon ``ids[k]`` at pixel ``uv[k]`` in frame row ``frame[k]``;
    ``frames`` / ``times`` are the frame numbers and times of the frame rows."""

    frames: np.ndarray  # (F,) int
    times: np.ndarray  # (F,)
    frame: np.ndarray  # (K,) int, row into frames
    ids: np.ndarray  # (K,) int
    uv: np.ndarray  # (K, 2)

    def __len__(self) -> int:
        return len(self.ids)

    def rows_of(self, f: int) -> np.ndarray:
        return np.flatnonzero(self.frame == f)

    def select(self, keep: np.ndarray) -> DriveObservations:
        """The observations ``keep`` (bool or indices); frame rows left without any are dropped."""
        keep = np.asarray(keep)
        frame, ids, uv = self.frame[keep], self.ids[keep], self.uv[keep]
        used, new = np.unique(frame, return_inverse=True)
        return DriveObservations(self.frames[used], self.times[used], new, ids, uv)


def _build(rows: Iterable[tuple[int, float, list[int], np.ndarray]], min_beacons: int, what: str):
    frames, times, frame, ids, uv = [], [], [], [], []
    for number, t, fids, fuv in rows:
        if len(fids) < min_beacons:
            continue
        f = len(frames)
        frames.append(number)
        times.append(t)
        frame += [f] * len(fids)
        ids += list(fids)
        uv.append(np.asarray(fuv, dtype=float).reshape(-1, 2))
    if not frames:
        raise RingdotError(f"{what}: no frame with {min_beacons} or more identified beacons")
    return DriveObservations(
        np.array(frames, dtype=int),
        np.array(times, dtype=float),
        np.array(frame, dtype=int),
        np.array(ids, dtype=int),
        np.concatenate(uv),
    )


def from_detections(
    path: str | os.PathLike, site: Site | None = None, min_beacons: int = 3
) -> DriveObservations:
    """Identified tracks of a detections file (IDs of ``site`` only, when given)."""
    from ringdot.formats.detections import iter_detections

    known = None if site is None else set(site.ids)

    def rows():
        for _, det in iter_detections(path):
            seen: dict[int, tuple[float, float]] = {}
            for r in det.tracks:
                if r.id is None or not r.visible or not (np.isfinite(r.u) and np.isfinite(r.v)):
                    continue
                if known is not None and r.id not in known:
                    continue
                if r.id in seen:  # one ID on two tracks: not trustworthy in this frame
                    seen[r.id] = (np.nan, np.nan)
                else:
                    seen[r.id] = (r.u, r.v)
            ids = [i for i, p in seen.items() if np.isfinite(p[0])]
            yield det.frame, det.t, ids, np.array([seen[i] for i in ids]).reshape(-1, 2)

    return _build(rows(), min_beacons, str(path))


def from_video(
    video: str,
    site: Site,
    camera: CameraModel,
    min_beacons: int = 3,
    include_unknown: bool = False,
) -> DriveObservations:
    """Run the localisation pipeline (decode, identify, back-project) over ``video``; with
    ``include_unknown`` also the decoded tracks of IDs the site does not list."""
    from ringdot.localization import LocalizerConfig, ResultList, run_video
    from ringdot.vision.sources import open_source

    results = ResultList()
    run_video(
        open_source(video=video),
        site,
        camera,
        LocalizerConfig(filter=None),
        sinks=[results],
        name=video,
        progress=None,
    )
    return from_results(results, site, min_beacons, include_unknown, what=video)


def from_results(
    results: Iterable[Any],
    site: Site,
    min_beacons: int = 3,
    include_unknown: bool = False,
    what: str = "the run",
) -> DriveObservations:
    """The observations a localiser handed to its positioner, frame by frame
    (:class:`ringdot.localization.FrameResult`); with ``include_unknown`` also the decoded
    tracks of IDs the site does not list."""

    def rows():
        for r in results:
            ids, uv = list(r.ids), [tuple(p) for p in np.asarray(r.uv).reshape(-1, 2)]
            if include_unknown:  # decoded IDs the site does not list (new beacons)
                for t in r.detections.tracks:
                    if t.id is not None and t.visible and t.id not in site.by_id:
                        if np.isfinite(t.u) and np.isfinite(t.v) and t.id not in ids:
                            ids.append(t.id)
                            uv.append((t.u, t.v))
            yield r.frame, r.t, ids, np.array(uv, dtype=float).reshape(-1, 2)

    return _build(rows(), min_beacons, what)
