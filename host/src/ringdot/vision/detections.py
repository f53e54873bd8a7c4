"""The vision pipeline's per-frame output: tracks with their centroid, size, brightness and ID.

These are the records of the detections JSONL contract, which :mod:`ringdot.formats.detections`
reads and writes.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TrackRecord:
    """One track in one frame; ``u, v`` centroid (px, u = column), ``area`` pixels, ``intensity``
    summed raw pixel values (LSB); ``visible`` False for a track shown at its predicted position
    while unseen; ``spb`` the track's measured samples per bit (RUPSOOK, rate-adaptive decoder)."""

    track: int
    u: float
    v: float
    area: float
    intensity: float
    id: int | None = None
    confirmed: bool = False
    visible: bool = True
    spb: float | None = None  # samples per bit its decoder measures (eq. 5.21), when locked


@dataclass
class FrameDetections:
    frame: int
    t: float
    tracks: list[TrackRecord] = field(default_factory=list)
    dropped_before: int = 0
    gravity: tuple[float, float, float] | None = None  # camera frame, when an IMU recorded it

    def ids(self) -> dict[int, int]:
        """Track -> ID for the identified tracks of this frame."""
        return {r.track: r.id for r in self.tracks if r.id is not None}
