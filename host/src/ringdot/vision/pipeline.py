"""Frames -> detections: detector, tracker and identifier in one object (§1.4, Figure 1.7).

In-process use (the demo, ``ringdot run``)::

    pipe = Pipeline(site)
    for fd in pipe.run(IteratorSource(renderer.frames(), fps=site.protocol.fps_nominal)):
        ...  # FrameDetections {frame, t, tracks: [TrackRecord(track, u, v, area, intensity, id)]}
    pipe.summary()  # frames, dropped, tracks, identified IDs with their first frame

or frame by frame: ``pipe.process(index, t, image, dropped_before=0)``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from ringdot.errors import RingdotError
from ringdot.protocol.registry import get_coding
from ringdot.vision.aperture import aperture_radius, aperture_sum, faint_centroid
from ringdot.vision.detections import FrameDetections, TrackRecord
from ringdot.vision.detector import Detector, DetectorConfig
from ringdot.vision.identifier import CodingGroup, DecoderFactory, Identifier, IdentifierConfig
from ringdot.vision.sources import Frame, FrameSource, GapDetector, IteratorSource
from ringdot.vision.tracker import Tracker, TrackerConfig


def _field(obj: Any, name: str, default: Any = None) -> Any:
    if obj is None:
        return default
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def groups_from_site(site: Any) -> list[CodingGroup]:
    """Coding groups (coding, bits, header, led_keys) of a site's beacons with their IDs.

    A beacon's ``coding`` may be absent (the site's ``protocol`` defaults apply), a coding name, or
    a mapping / object with any of ``coding`` (or ``name``), ``bits``, ``header``, ``led_keys``; a
    beacon's own ``led_keys`` overrides ``protocol.led_keys``. Without either, RUPSOOK and TUPSOOK
    use ``ring_dot`` (the trackable ring/dot beacon), the other codings ``both``.
    """
    proto = _field(site, "protocol")
    d_coding = str(_field(proto, "coding", "rupsook")).lower()
    d_bits = _field(proto, "bits")
    d_header = _field(proto, "header", "long")
    d_keys = _field(proto, "led_keys")
    groups: dict[tuple, set[int]] = {}
    timing: dict[tuple, tuple[float | None, float | None, float | None]] = {}
    beacons = _field(site, "beacons", []) or []
    for i, b in enumerate(beacons):
        c = _field(b, "coding")
        if c is None or isinstance(c, str):
            coding = (c or d_coding).lower()
            bits, header = d_bits, d_header
            keys = _field(b, "led_keys") or d_keys
        else:
            coding = str(_field(c, "coding", _field(c, "name", d_coding))).lower()
            bits = _field(c, "bits", d_bits)
            header = _field(c, "header", d_header)
            keys = _field(c, "led_keys", _field(b, "led_keys") or d_keys)
        if bits is None:
            raise RingdotError(
                f"site beacons[{i}]: no 'bits' for coding {coding} (set protocol.bits)"
            )
        c = get_coding(coding)
        keys = c.effective_led_keys(None if keys is None else str(keys).lower())
        key = (coding, int(bits), str(header), keys)
        groups.setdefault(key, set()).add(int(_field(b, "id")))
        if key not in timing:
            timing[key] = _nominal_timing(site, int(_field(b, "id")))
    if not groups:
        raise RingdotError("site: no beacons to identify")
    return [
        CodingGroup(k[0], k[1], k[2], k[3], frozenset(v), *timing[k])
        for k, v in sorted(groups.items())
    ]


def _nominal_timing(site: Any, beacon_id: int) -> tuple[float | None, float | None, float | None]:
    """(fps_nominal, symbol period, HF header period) in s of a beacon's program, when the site
    can say (a parsed :class:`~ringdot.site.Site`); Nones otherwise."""
    program_of = getattr(site, "program_of", None)
    if program_of is None:
        return None, None, None
    fps = float(site.protocol.fps_nominal)
    timing = program_of(beacon_id).timing
    hf = 2.0 * timing.hf_half_period / timing.clock_hz
    return fps, float(timing.symbol_period_s), hf


def dark_frames_bound(groups: Iterable[CodingGroup], base: int = 8) -> int:
    """N_INVIS_MAX for a site: single-LED codings leave the beacon dark in some frames, and a track
    must survive the longest dark run, the coding's ``dark_frames(B)`` (RUPSOOK: at most LL, about
    4 frames at SPB 3.6, within ``base``). Ring/dot beacons are never dark."""
    n = base
    for g in groups:
        if not g.always_visible:
            n = max(n, get_coding(g.coding).dark_frames(g.bits))
    return n


class Pipeline:
    """Detector + tracker + identifier for one camera."""

    def __init__(
        self,
        site: Any = None,
        camera: Any = None,
        *,
        groups: Iterable[CodingGroup] | None = None,
        detector: DetectorConfig | None = None,
        tracker: TrackerConfig | None = None,
        identifier: IdentifierConfig | None = None,
        decoder_factory: DecoderFactory | None = None,
        include_hidden: bool = False,
        follow_faint: bool = True,
    ) -> None:
        self.site = site
        self.camera = camera
        self.groups = list(groups) if groups is not None else groups_from_site(site)
        exposure = getattr(camera, "exposure_s", None)
        if exposure:
            self.groups = [replace(g, exposure_s=float(exposure)) for g in self.groups]
        self.detector = Detector(detector)
        self.tracker = Tracker(tracker or TrackerConfig(n_invis_max=dark_frames_bound(self.groups)))
        self.identifier = Identifier(self.groups, identifier, decoder_factory)
        self.include_hidden = include_hidden
        self.follow_faint = follow_faint
        """Identified tracks are followed below the detection threshold
        (:func:`ringdot.vision.aperture.faint_centroid` around the tracker's prediction), so a
        beacon that dims under Q stays tracked, identified and decoded."""
        self.frames = 0
        self.dropped = 0
        self.dropped_events: list[tuple[int, int]] = []

    def process(
        self, index: int, t: float, image: np.ndarray, dropped_before: int = 0
    ) -> FrameDetections:
        """Run one frame; ``dropped_before`` = frames missing since the previous call."""
        if dropped_before:
            self.dropped += dropped_before
            self.dropped_events.append((index, dropped_before))
            self.identifier.reset_decoders()
        self.frames += 1
        blobs = self.detector.detect(image)
        raw = image if image.ndim == 2 else image[..., 0]
        floor, sigma = self.detector.last_floor, self.detector.last_sigma

        def faint(tr, predicted):
            if self.identifier.id_of(tr.track_id) is None:
                return None  # only a known beacon is followed: noise has no ID to keep
            r = aperture_radius(tr.max_area)
            return faint_centroid(raw, float(predicted[0]), float(predicted[1]), r, floor, sigma)

        tracks = self.tracker.update(index, t, blobs, faint if self.follow_faint else None)
        self.identifier.forget(self.tracker.purged)
        signals = noise = None
        if self.identifier.config.aperture_signal:
            signals, noise = {}, {}
            for tr in tracks:
                u, v = (tr.blob.u, tr.blob.v) if tr.blob is not None else tr.position
                r = aperture_radius(tr.max_area)
                signals[tr.track_id] = aperture_sum(raw, float(u), float(v), r, floor)
                noise[tr.track_id] = self.detector.last_sigma * (2 * r + 1)
        self.identifier.update(index, t, tracks, signals, noise)
        records = []
        for tr in tracks:
            bid = self.identifier.id_of(tr.track_id)
            if tr.blob is not None:
                b = tr.blob
                records.append(
                    TrackRecord(
                        tr.track_id,
                        b.u,
                        b.v,
                        b.area,
                        b.intensity_sum,
                        bid,
                        self.identifier.confirmed(tr.track_id),
                        spb=self.identifier.measured_spb(tr.track_id) if bid is not None else None,
                    )
                )
            elif tr.faint:  # measured below the detection threshold (no blob: area 0)
                u, v = (float(x) for x in tr.position)
                records.append(
                    TrackRecord(
                        tr.track_id,
                        u,
                        v,
                        0,
                        signals.get(tr.track_id, 0.0) if signals else 0.0,
                        bid,
                        self.identifier.confirmed(tr.track_id),
                    )
                )
            elif self.include_hidden:
                u, v = (float(x) for x in tr.position)
                records.append(
                    TrackRecord(
                        tr.track_id,
                        u,
                        v,
                        0,
                        0.0,
                        bid,
                        self.identifier.confirmed(tr.track_id),
                        visible=False,
                    )
                )
        return FrameDetections(index, t, records, dropped_before)

    def run(
        self, source: FrameSource | Iterable, fps: float | None = None
    ) -> Iterator[FrameDetections]:
        """Process every frame of a source (a :class:`FrameSource`, or an iterable of ``(index, t,
        image)``).
        """
        if not isinstance(source, FrameSource):
            source = IteratorSource(
                source, fps=fps or _field(_field(self.site, "protocol"), "fps_nominal")
            )
        for frame in source:
            assert isinstance(frame, Frame)
            yield self.process(frame.index, frame.t, frame.image, frame.dropped_before)

    def summary(self) -> dict[str, Any]:
        """Frames, dropped frames, tracks and identified IDs with the frame/time of their first
        identification.
        """
        ident = self.identifier
        return {
            "frames": self.frames,
            "dropped": self.dropped,
            "dropped_events": [list(e) for e in self.dropped_events],
            "tracks": self.tracker._next_id,
            "identified": {
                str(i): {"first_frame": f, "first_t": t}
                for i, (f, t) in sorted(ident.first_identified.items())
            },
            "events": ident.counts(),
            "conflicts": [
                {"frame": e.frame, "track": e.track, "id": e.id, "other": e.other}
                for e in ident.events
                if e.kind in ("conflict", "duplicate")
            ],
        }


__all__ = ["Pipeline", "groups_from_site", "GapDetector"]
