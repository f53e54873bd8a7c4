"""Pipeline: frames in, FrameDetections out; hidden tracks; summary; the iterator adapter."""

from __future__ import annotations

import cv2
import numpy as np
from ringdot.vision.detector import DetectorConfig
from ringdot.vision.identifier import CodingGroup, IdentifierConfig
from ringdot.vision.pipeline import Pipeline


class NullDecoder:
    def __init__(self, *a, **k) -> None:
        pass

    def push(self, x: float) -> list:
        return []

    def partial_bits(self) -> None:
        return None

    def reset(self) -> None:
        pass


def frames(n: int, blink: bool):
    for k in range(n):
        img = np.zeros((120, 160), np.uint8)
        if not blink or k % 3 != 2:
            cv2.circle(img, (30 + 2 * k, 60), 5, 200, -1)
        cv2.circle(img, (120, 30), 4, 180, -1)
        yield k, k / 30.0, img


def make(include_hidden: bool) -> Pipeline:
    g = CodingGroup("rupsook", 4, "long", "ring", frozenset({1, 2}))
    return Pipeline(
        groups=[g],
        decoder_factory=NullDecoder,
        identifier=IdentifierConfig(),
        detector=DetectorConfig(threshold=50),
        include_hidden=include_hidden,
    )


def test_pipeline_reports_visible_tracks_with_blob_values() -> None:
    pipe = make(False)
    out = list(pipe.run(frames(12, blink=True), fps=30.0))
    assert [fd.frame for fd in out] == list(range(12))
    # The blinking blob is absent every third frame; its track stays (N_INVIS), not listed.
    counts = [len(fd.tracks) for fd in out]
    assert counts == [2, 2, 1] * 4
    tids = {r.track for fd in out for r in fd.tracks}
    assert len(tids) == 2
    r = next(r for r in out[3].tracks if r.u < 100)
    assert abs(r.u - 36.0) < 1e-9 and abs(r.v - 60.0) < 1e-9 and r.area > 60
    disc = np.count_nonzero(cv2.circle(np.zeros((20, 20), np.uint8), (10, 10), 5, 1, -1))
    assert r.area > disc  # the mask was dilated; the intensity sums the raw disc
    assert r.intensity == 200.0 * disc and r.id is None
    s = pipe.summary()
    assert s["frames"] == 12 and s["dropped"] == 0 and s["tracks"] == 2


def test_hidden_tracks_are_listed_at_their_prediction_when_asked() -> None:
    out = list(make(True).run(frames(12, blink=True), fps=30.0))
    hidden = [r for fd in out for r in fd.tracks if not r.visible]
    assert len(hidden) == 4
    # Predicted where the constant-velocity motion puts it (2 px per frame).
    fd = out[8]
    (h,) = [r for r in fd.tracks if not r.visible]
    assert abs(h.u - (30 + 2 * 8)) < 1.0 and abs(h.v - 60) < 0.5 and h.area == 0


def test_dropped_frames_from_index_gaps_are_counted() -> None:
    pipe = make(False)
    items = [f for f in frames(10, blink=False) if f[0] not in (4, 5)]
    out = list(pipe.run(items, fps=30.0))
    assert [fd.dropped_before for fd in out] == [0, 0, 0, 0, 2, 0, 0, 0]
    assert pipe.summary()["dropped"] == 2 and pipe.summary()["dropped_events"] == [[6, 2]]


def test_track_survives_the_longest_dark_run_of_the_coding() -> None:
    from ringdot.vision.pipeline import dark_frames_bound

    def g(coding: str, keys: str, bits: int = 6) -> CodingGroup:
        return CodingGroup(coding, bits, "long", keys, frozenset({1}))

    assert dark_frames_bound([g("rupsook", "ring_dot")]) == 8
    assert dark_frames_bound([g("rupsook", "ring")]) == 8
    assert dark_frames_bound([g("upsook", "both", 9)]) == 12
    assert dark_frames_bound([g("ufsook", "both", 9), g("rupsook", "ring")]) == 21
    pipe = Pipeline(groups=[g("ufsook", "both", 9)], decoder_factory=NullDecoder)
    assert pipe.tracker.config.n_invis_max == 21


def test_annotation_draws_tracks_and_ids_on_a_colour_copy() -> None:
    from ringdot.vision.annotate import draw_annotations
    from ringdot.vision.detections import FrameDetections, TrackRecord

    img = np.zeros((100, 140), np.uint16)
    fd = FrameDetections(
        3,
        0.1,
        [TrackRecord(0, 40.0, 50.0, 30, 900.0, 7, True), TrackRecord(1, 100.0, 20.0, 10, 5.0)],
    )
    out = draw_annotations(img, fd)
    assert out.shape == (100, 140, 3) and out.dtype == np.uint8
    assert img.max() == 0  # the input is not touched
    green = (out[:, :, 1] > 200) & (out[:, :, 0] < 50) & (out[:, :, 2] < 50)
    assert green[40:60, 30:50].any()  # confirmed ID: green circle around (40, 50)
    orange = (out[:, :, 2] > 200) & (out[:, :, 0] < 50)
    assert orange[10:30, 90:110].any()  # unidentified track
