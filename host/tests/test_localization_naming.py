"""Naming tracks with beacon IDs (:mod:`ringdot.localization.naming`): decoded IDs, and the
back-projection rule that corrects and completes them from a predicted pose."""

from __future__ import annotations

import numpy as np
from ringdot.camera.kannala_brandt import equidistant
from ringdot.localization.naming import backproject_names, identified_observations
from ringdot.position import predict_pixels
from ringdot.vision.detections import TrackRecord


def _rec(track: int, u: float, v: float, bid: int | None, intensity: float = 100.0):
    return TrackRecord(track, u, v, 20, intensity, bid)


def test_identified_observations_keep_site_ids_and_the_brighter_duplicate():
    recs = [
        _rec(1, 10, 10, 5, 50.0),
        _rec(2, 90, 90, 5, 500.0),  # same id, brighter: kept
        _rec(3, 40, 40, 999),  # not a site beacon
        _rec(4, 60, 60, None),
    ]
    named = identified_observations(recs, {5, 7})
    assert list(named) == [5] and named[5].track == 2


def test_backprojection_moves_an_id_from_a_mirror_image_to_the_track_on_the_prediction():
    mirror = _rec(1, 300, 100, 57)  # decoded 57, far from where 57 should be
    direct = _rec(2, 101, 99, None)  # undecoded, on the prediction of 57
    other = _rec(3, 500, 500, 88)
    named = identified_observations([mirror, direct, other], {57, 88})
    out, renamed = backproject_names(
        named,
        [mirror, direct, other],
        {57: np.array([100.0, 100.0]), 88: np.array([500.0, 502.0])},
        12.0,
    )
    assert renamed == [57]
    assert out[57].track == 2 and out[88].track == 3


def test_backprojection_never_overrides_a_decoded_track_near_its_prediction():
    decoded = _rec(1, 100, 100, 57)
    near = _rec(2, 104, 100, None)
    named = identified_observations([decoded, near], {57})
    out, renamed = backproject_names(named, [decoded, near], {57: np.array([102.0, 100.0])}, 12.0)
    assert renamed == [] and out[57].track == 1


def test_backprojection_names_only_unambiguous_blobs():
    a, b = _rec(1, 100, 100, None), _rec(2, 108, 100, None)
    out, renamed = backproject_names({}, [a, b], {9: np.array([104.0, 100.0])}, 12.0)
    assert renamed == [] and out == {}
    out, renamed = backproject_names({}, [a], {9: np.array([104.0, 100.0])}, 12.0)
    assert renamed == [9] and out[9].track == 1
    out, renamed = backproject_names({}, [a], {9: np.array([150.0, 100.0])}, 12.0)
    assert renamed == []


def test_backprojection_skips_a_blob_two_predictions_could_claim():
    a = _rec(1, 100, 100, None)
    pred = {9: np.array([95.0, 100.0]), 10: np.array([106.0, 100.0])}
    out, renamed = backproject_names({}, [a], pred, 12.0)
    assert renamed == [] and out == {}


def test_predicted_pixels_name_the_undecoded_blobs_of_a_frame():
    # four beacons projected from a pose; the tracks lie slightly off their projections, in another
    # order, plus one stray blob: each undecoded track gets the beacon whose prediction it sits on
    cam = equidistant(640, 480)
    xyz = np.array([[1.0, 1.0, 3.0], [-2.0, 1.5, 3.0], [0.5, -3.0, 3.2], [3.0, -1.0, 3.0]])
    uv = predict_pixels(cam, xyz, 0.2, 0.1, 0.0, 0.7)
    assert np.all(cam.contains(uv))
    ids = [11, 12, 13, 14]
    order = [2, 0, 3, 1]
    tracks = [_rec(k + 1, uv[j, 0] + 0.8, uv[j, 1] + 0.8, None) for k, j in enumerate(order)]
    tracks.append(_rec(9, 5.0, 5.0, None))
    predicted = {ids[j]: uv[j] for j in range(4)}
    named, renamed = backproject_names({}, tracks, predicted, gate_px=3.0)
    assert sorted(renamed) == ids
    assert {bid: r.track for bid, r in named.items()} == {13: 1, 11: 2, 14: 3, 12: 4}
