"""Per-track samples for ``protocol decode``: each track's per-frame signal (the summed blob
intensity, or the blob area for codings that read the area) collected over a decode run and
written as one samples file per track (``ringdot decode --samples-out DIR``).

A track's file runs from its first to its last visible frame; frames in between where the track
had no blob are written as 0 (a dark beacon) and counted in the header (``missing=``), since a
samples file has no gap marker. Tracks seen in fewer than ``min_frames`` frames are left out
(glints, reflections).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ringdot.formats.samples import write_samples
from ringdot.protocol.registry import get_coding
from ringdot.site import Site
from ringdot.vision.detections import FrameDetections


@dataclass
class _Track:
    values: dict[int, tuple[float, float]] = field(default_factory=dict)
    """frame -> (intensity, area) of the visible frames."""
    ids: dict[int, int] = field(default_factory=dict)
    """ID -> frames it was shown on this track."""


class TrackSamples:
    """Collects :class:`FrameDetections` frame by frame; :meth:`write` fills a folder."""

    def __init__(self, site: Site, fps: float | None, min_frames: int = 10) -> None:
        self.site = site
        self.fps = fps
        self.min_frames = min_frames
        self._tracks: dict[int, _Track] = {}

    def add(self, fd: FrameDetections) -> None:
        for r in fd.tracks:
            if not r.visible:
                continue
            tr = self._tracks.setdefault(r.track, _Track())
            tr.values[fd.frame] = (float(r.intensity), float(r.area))
            if r.id is not None:
                tr.ids[r.id] = tr.ids.get(r.id, 0) + 1

    def _coding(self, beacon_id: int | None) -> str:
        if beacon_id is not None and beacon_id in self.site.by_id:
            return self.site.coding_of(beacon_id)
        return self.site.protocol.coding

    def write(self, folder: str | Path) -> list[Path]:
        """One file per track (``id-23-track-7.txt``, or ``track-7.txt`` when unidentified)."""
        folder = Path(folder)
        written = []
        for number, tr in sorted(self._tracks.items()):
            if len(tr.values) < self.min_frames:
                continue
            beacon_id = max(tr.ids, key=tr.ids.__getitem__) if tr.ids else None
            coding = self._coding(beacon_id)
            column = 1 if get_coding(coding).signal == "area" else 0
            first, last = min(tr.values), max(tr.values)
            values = np.zeros(last - first + 1)
            for frame, pair in tr.values.items():
                values[frame - first] = pair[column]
            name = (
                f"track-{number}.txt" if beacon_id is None else f"id-{beacon_id}-track-{number}.txt"
            )
            notes: dict[str, object] = {"track": number, "first_frame": first, "coding": coding}
            if beacon_id is not None:
                notes["id"] = beacon_id
            notes["signal"] = "area" if column else "intensity"
            notes["missing"] = len(values) - len(tr.values)
            write_samples(folder / name, values, self.fps, notes)
            written.append(folder / name)
        return written
