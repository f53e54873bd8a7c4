"""Multi-blob tracker (dissertation §1.4 "Object tracker", §4.2).

For each frame: every track predicts its position with its own constant-velocity Kalman filter; the
detected blobs are paired with the tracks by the optimal assignment
(``scipy.optimize.linear_sum_assignment``) that minimises the sum of Euclidean distances between
predicted and measured centroids, subject to every paired distance being below ``d_max``. Blobs left
over next to a paired blob (fragments of one beacon, see ``TrackerConfig.fragment_scale``) are
merged into it. Paired tracks get ``N_INVIS = 0`` and a Kalman update; unpaired tracks get ``N_INVIS
+= 1`` and are purged once ``N_INVIS > N_INVIS_MAX``; unpaired blobs start new tracks. Each track
keeps a history of centroid, area and intensity (the identifier reads the per-frame scalar from it).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringdot.errors import RingdotError
from ringdot.vision.detector import Blob
from ringdot.vision.kalman import ConstantVelocityKalman

_FORBIDDEN = 1.0e9


@dataclass(frozen=True)
class TrackerConfig:
    d_max: float = 40.0
    """Gate: largest distance (px) between a track's predicted position and the blob paired with it.
    """
    n_invis_max: int = 8
    """A track not seen for more than this many consecutive frames is purged (§4.2 N_INVIS_MAX).
    Single-LED codings hide the beacon during L symbols (at most LL, about 4 frames at SPB 3.6), so
    keep it above that."""
    process_noise: float = 5.0e4
    """Kalman white-acceleration spectral density q (px²/s³)."""
    measurement_noise: float = 0.25
    """Kalman centroid variance r (px²)."""
    history: int = 512
    """Samples kept per track."""
    fragment_scale: float = 1.5
    """A blob left over by the assignment whose centroid lies within ``fragment_scale`` times the
    radius of the largest blob a track has had (sqrt(area/π)) of the blob paired with that track is
    a fragment of the same beacon (a dim, partly exposed ring breaking up in noise) and is merged
    into it instead of starting a new track. 0 disables merging."""

    def __post_init__(self) -> None:
        if not self.d_max > 0:
            raise RingdotError("tracker d_max: expected a positive distance in pixels")
        if self.n_invis_max < 0:
            raise RingdotError("tracker n_invis_max: expected >= 0")


@dataclass
class TrackSample:
    """One frame of a track's history; ``blob`` is None when the track was not seen."""

    frame: int
    t: float
    u: float
    v: float
    blob: Blob | None

    @property
    def seen(self) -> bool:
        return self.blob is not None

    @property
    def area(self) -> float:
        return float(self.blob.area) if self.blob is not None else 0.0

    @property
    def intensity(self) -> float:
        return self.blob.intensity_sum if self.blob is not None else 0.0


@dataclass
class Track:
    """A tracked blob: Kalman state, invisibility count and history."""

    track_id: int
    kf: ConstantVelocityKalman
    first_frame: int
    n_invis: int = 0
    hits: int = 1
    max_area: int = 0
    """Largest blob area paired with the track so far (px)."""
    blob: Blob | None = None
    """Blob paired with the track in the latest frame (None when unseen)."""
    faint: bool = False
    """The latest frame found no blob but measured the track below the detection threshold
    (:data:`FaintMeasure`)."""
    history: deque[TrackSample] = field(default_factory=deque)

    @property
    def position(self) -> np.ndarray:
        return self.kf.position

    @property
    def seen(self) -> bool:
        return self.blob is not None


def merge_blobs(a: Blob, b: Blob) -> Blob:
    """One blob made of two fragments: areas and intensities add, centroids are weighted means."""
    area = a.area + b.area
    total = a.intensity_sum + b.intensity_sum
    x0, y0 = min(a.bbox[0], b.bbox[0]), min(a.bbox[1], b.bbox[1])
    x1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2])
    y1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3])
    if total > 0:
        uw = (a.u_w * a.intensity_sum + b.u_w * b.intensity_sum) / total
        vw = (a.v_w * a.intensity_sum + b.v_w * b.intensity_sum) / total
    else:
        uw, vw = (a.u * a.area + b.u * b.area) / area, (a.v * a.area + b.v * b.area) / area
    return Blob(
        u=(a.u * a.area + b.u * b.area) / area,
        v=(a.v * a.area + b.v * b.area) / area,
        area=area,
        intensity_sum=total,
        intensity_mean=total / area,
        intensity_peak=max(a.intensity_peak, b.intensity_peak),
        u_w=uw,
        v_w=vw,
        bbox=(x0, y0, x1 - x0, y1 - y0),
    )


FaintMeasure = Callable[[Track, np.ndarray], "tuple[float, float] | None"]
"""Sub-threshold measurement of a track that no blob was paired with: given the track and its
predicted position (u, v), the position the image shows it at, or None when it is not there. A
measured track counts as seen (it is not purged) and its filter is updated with that position."""


class Tracker:
    """Hungarian-assignment tracker with per-track constant-velocity Kalman filters."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self.purged: list[Track] = []
        """Tracks removed in the latest :meth:`update` (so the identifier can forget them)."""
        self._next_id = 0
        self._last_t: float | None = None

    def update(
        self, frame: int, t: float, blobs: list[Blob], faint: FaintMeasure | None = None
    ) -> list[Track]:
        """Advance to frame ``frame`` at time ``t`` (s) with this frame's blobs; returns the live
        tracks. ``faint``: measures tracks left without a blob below the detection threshold.
        """
        cfg = self.config
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        predicted = np.array([tr.kf.predict(dt) for tr in self.tracks]).reshape(-1, 2)
        measured = np.array([(b.u, b.v) for b in blobs], dtype=float).reshape(-1, 2)

        pairs: list[tuple[int, int]] = []
        if len(self.tracks) and len(blobs):
            dist = np.linalg.norm(predicted[:, None, :] - measured[None, :, :], axis=2)
            cost = np.where(dist < cfg.d_max, dist, _FORBIDDEN)
            rows, cols = linear_sum_assignment(cost)
            pairs = [
                (int(r), int(c)) for r, c in zip(rows, cols, strict=True) if dist[r, c] < cfg.d_max
            ]

        paired_tracks = {r for r, _ in pairs}
        paired_blobs = {c for _, c in pairs}
        merged = {r: blobs[c] for r, c in pairs}
        if cfg.fragment_scale > 0 and pairs:
            for j, b in enumerate(blobs):
                if j in paired_blobs:
                    continue
                best, best_d = None, math.inf
                for r, c in pairs:
                    reach = cfg.fragment_scale * math.sqrt(
                        max(self.tracks[r].max_area, blobs[c].area) / math.pi
                    )
                    d = math.hypot(b.u - blobs[c].u, b.v - blobs[c].v)
                    if d <= reach and d < best_d:
                        best, best_d = r, d
                if best is not None:
                    merged[best] = merge_blobs(merged[best], b)
                    paired_blobs.add(j)
        for r, _ in pairs:
            tr, b = self.tracks[r], merged[r]
            tr.max_area = max(tr.max_area, b.area)
            tr.kf.update(b.u, b.v)
            tr.n_invis = 0
            tr.hits += 1
            tr.blob = b
            tr.faint = False
        for i, tr in enumerate(self.tracks):
            if i not in paired_tracks:
                tr.blob = None
                seen_at = faint(tr, predicted[i]) if faint is not None else None
                tr.faint = seen_at is not None
                if seen_at is not None:
                    tr.kf.update(*seen_at)
                    tr.n_invis = 0
                else:
                    tr.n_invis += 1

        self.purged = [tr for tr in self.tracks if tr.n_invis > cfg.n_invis_max]
        live = [tr for tr in self.tracks if tr.n_invis <= cfg.n_invis_max]
        for j, b in enumerate(blobs):
            if j not in paired_blobs:
                tr = Track(
                    track_id=self._next_id,
                    kf=ConstantVelocityKalman(
                        b.u, b.v, q=cfg.process_noise, r=cfg.measurement_noise
                    ),
                    first_frame=frame,
                    blob=b,
                    max_area=b.area,
                    history=deque(maxlen=cfg.history),
                )
                self._next_id += 1
                live.append(tr)
        for tr in live:
            if tr.blob is not None:
                u, v = tr.blob.u, tr.blob.v
            else:
                u, v = (float(x) for x in tr.kf.position)
            tr.history.append(TrackSample(frame, t, u, v, tr.blob))
        self.tracks = live
        return live
