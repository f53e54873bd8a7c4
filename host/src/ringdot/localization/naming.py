"""Naming tracks with beacon IDs: the decoded IDs, then the one back-projection rule.

A track carries a beacon ID when the identifier decoded it. Once a pose exists, every site beacon
is also projected into the image from the pose predicted for this frame (the back-projection
identifier of the dissertation's §1.4), and :func:`backproject_names` corrects and completes the
decoded names:

- a decoded track near its beacon's prediction keeps its ID, always;
- a decoded track far from its prediction while an undecoded track sits on it (a mirror image that
  kept the ID of a beacon hidden for a while) loses the ID to the track on the prediction;
- a beacon without a decoded track is named by the only undecoded track within the gate, provided
  no other beacon's prediction is within the gate of that track (a beacon coming back from an
  occlusion is used at once, before its next packet).

Ambiguity is never resolved by assignment (two blobs in one gate, or one blob in two gates, names
nothing): a wrong name costs more than a missing one, since RBL can spare an observation but a
wrong one it must first recognise as an outlier.
"""

from __future__ import annotations

import math

import numpy as np

from ringdot.vision.detections import TrackRecord


def identified_observations(records: list[TrackRecord], known: set[int]) -> dict[int, TrackRecord]:
    """ID -> track for the visible, identified tracks whose ID is a site beacon.

    The identifier already shows an ID on one track only; should two tracks still carry one ID,
    the brighter one is kept (a mirror image is dimmer than its beacon).
    """
    best: dict[int, TrackRecord] = {}
    for r in records:
        if r.id is None or not r.visible or int(r.id) not in known:
            continue
        if not (math.isfinite(r.u) and math.isfinite(r.v)):
            continue
        prev = best.get(int(r.id))
        if prev is None or r.intensity > prev.intensity:
            best[int(r.id)] = r
    return best


def backproject_names(
    named: dict[int, TrackRecord],
    records: list[TrackRecord],
    predicted: dict[int, np.ndarray],
    gate_px: float,
) -> tuple[dict[int, TrackRecord], list[int]]:
    """Apply the back-projection rule of the module docstring.

    ``predicted``: beacon ID -> predicted pixel (u, v) (only beacons inside the image).
    Returns the new ID -> track map and the IDs that were (re)named.
    """
    free = [
        r
        for r in records
        if r.id is None and r.visible and math.isfinite(r.u) and math.isfinite(r.v)
    ]
    if not free:
        return named, []
    free_uv = np.array([[r.u, r.v] for r in free])
    pred_ids = list(predicted)
    pred_uv = np.array([predicted[i] for i in pred_ids], dtype=float).reshape(-1, 2)
    # how many predictions lie within the gate of each free track
    claims = (
        np.hypot(
            free_uv[:, None, 0] - pred_uv[None, :, 0], free_uv[:, None, 1] - pred_uv[None, :, 1]
        )
        <= gate_px
    ).sum(axis=1)
    out = dict(named)
    renamed: list[int] = []
    for bid, p in zip(pred_ids, pred_uv, strict=True):
        cur = out.get(bid)
        if cur is not None and math.hypot(cur.u - p[0], cur.v - p[1]) <= gate_px:
            continue  # the decoded track is where the beacon should be
        d = np.hypot(free_uv[:, 0] - p[0], free_uv[:, 1] - p[1])
        near = np.flatnonzero(d <= gate_px)
        if len(near) != 1 or claims[int(near[0])] != 1:
            continue  # nothing there, or ambiguous (two blobs, or two beacons' predictions)
        out[bid] = free[int(near[0])]
        renamed.append(bid)
    return out, renamed
