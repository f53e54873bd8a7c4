"""Tracker: optimal assignment, gating, purge after N_INVIS, Kalman prediction across gaps."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.vision.detector import Blob
from ringdot.vision.kalman import ConstantVelocityKalman
from ringdot.vision.tracker import Tracker, TrackerConfig


def blob(u: float, v: float, area: int = 50, inten: float = 1000.0) -> Blob:
    return Blob(u, v, area, inten, inten / area, 255.0, u, v, (int(u) - 3, int(v) - 3, 7, 7))


def test_kalman_learns_constant_velocity() -> None:
    kf = ConstantVelocityKalman(0.0, 0.0)
    for k in range(1, 30):
        kf.predict(0.01)
        kf.update(3.0 * k, -1.0 * k)  # 300 px/s, -100 px/s
    assert kf.velocity == pytest.approx([300.0, -100.0], rel=0.02)
    assert kf.predict(0.05) == pytest.approx([3.0 * 29 + 15.0, -29.0 - 5.0], abs=0.5)


def test_kalman_equals_the_textbook_matrix_filter() -> None:
    """The shared-covariance float filter gives the same state and covariance as the 4x4 matrix
    equations.
    """
    q, r = 3.0e4, 0.4
    kf = ConstantVelocityKalman(10.0, 20.0, q=q, r=r, v0_sigma=300.0)
    x = np.array([10.0, 20.0, 0.0, 0.0])
    P = np.diag([r, r, 300.0**2, 300.0**2])
    H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    rng = np.random.default_rng(2)
    for k in range(40):
        dt = (
            1 / 60 + rng.uniform(-1e-4, 1e-4) + (1 / 60 if k == 20 else 0.0)
        )  # jitter and a dropped frame
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        qb = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = qb
        Q[np.ix_([1, 3], [1, 3])] = qb
        x, P = F @ x, F @ P @ F.T + Q
        assert kf.predict(dt) == pytest.approx(x[:2], rel=1e-12, abs=1e-9)
        z = np.array([10.0 + 200.0 * k / 60, 20.0 - 50.0 * k / 60]) + rng.normal(0, 0.5, 2)
        S = H @ P @ H.T + r * np.eye(2)
        K = P @ H.T @ np.linalg.inv(S)
        x, P = x + K @ (z - H @ x), (np.eye(4) - K @ H) @ P
        kf.update(*z)
        assert kf.x == pytest.approx(x, rel=1e-9, abs=1e-9)
        assert kf.P == pytest.approx(P, rel=1e-9, abs=1e-9)


def test_tracks_keep_identity_when_blobs_swap_order() -> None:
    tr = Tracker()
    a, b = (100.0, 100.0), (200.0, 100.0)
    ids0 = [t.track_id for t in tr.update(0, 0.0, [blob(*a), blob(*b)])]
    for k in range(1, 20):
        pa, pb = (a[0] + 2 * k, a[1]), (b[0] - 2 * k, b[1] + 1 * k)
        blobs = [blob(*pb), blob(*pa)] if k % 2 else [blob(*pa), blob(*pb)]
        tracks = tr.update(k, k / 30, blobs)
        assert len(tracks) == 2
        by_id = {t.track_id: (t.blob.u, t.blob.v) for t in tracks}
        assert by_id[ids0[0]] == pa and by_id[ids0[1]] == pb


def test_optimal_assignment_beats_greedy() -> None:
    # Greedy nearest-first would pair track A (at 0) with the blob at 9 and leave B's blob (at
    # 19) beyond the
    # gate; the optimal assignment pairs A-1 and B-9... distances: A->-1: 1, B->9: 1 (sum 2)
    # vs A->9 (9) + B->-1.
    tr = Tracker(TrackerConfig(d_max=12.0))
    tracks = tr.update(0, 0.0, [blob(0.0, 0.0), blob(10.0, 0.0)])
    ida, idb = tracks[0].track_id, tracks[1].track_id
    tracks = tr.update(1, 0.0, [blob(4.0, 0.0), blob(-1.0, 0.0)])
    pos = {t.track_id: t.blob.u for t in tracks}
    assert pos[ida] == -1.0 and pos[idb] == 4.0


def test_gate_rejects_far_blob_and_starts_a_new_track() -> None:
    tr = Tracker(TrackerConfig(d_max=10.0))
    (t0,) = tr.update(0, 0.0, [blob(50, 50)])
    tracks = tr.update(1, 1 / 30, [blob(75, 50)])
    assert len(tracks) == 2
    old = next(t for t in tracks if t.track_id == t0.track_id)
    assert old.blob is None and old.n_invis == 1
    new = next(t for t in tracks if t.track_id != t0.track_id)
    assert new.blob.u == 75


def test_purge_after_n_invis_max_and_bridge_before() -> None:
    tr = Tracker(TrackerConfig(n_invis_max=3))
    # Moving blob: hidden for 3 frames, reappears where the constant velocity puts it: same track.
    for k in range(10):
        tr.update(k, k / 30, [blob(100 + 5 * k, 100)])
    tid = tr.tracks[0].track_id
    for k in range(10, 13):
        tr.update(k, k / 30, [])
        assert tr.tracks and tr.tracks[0].n_invis == k - 9
    tracks = tr.update(13, 13 / 30, [blob(100 + 5 * 13, 100)])
    assert [t.track_id for t in tracks] == [tid]
    # Hidden for more than 3 frames: purged and reported.
    for k in range(14, 18):
        tr.update(k, k / 30, [])
    assert tr.tracks == [] and [t.track_id for t in tr.purged] == [tid]


def test_history_records_area_intensity_and_unseen_frames() -> None:
    tr = Tracker(TrackerConfig(history=5))
    for k in range(8):
        tr.update(k, k * 0.01, [blob(10, 10, area=10 + k, inten=100.0 * k)] if k != 6 else [])
    h = list(tr.tracks[0].history)
    assert [s.frame for s in h] == [3, 4, 5, 6, 7]
    assert [s.area for s in h] == [13, 14, 15, 0.0, 17]
    assert [s.seen for s in h] == [True, True, True, False, True]
    assert h[-1].intensity == 700.0


def test_many_tracks_cross_without_swaps() -> None:
    rng = np.random.default_rng(5)
    n = 12
    start = rng.uniform(50, 600, (n, 2))
    vel = rng.uniform(-200, 200, (n, 2))
    tr = Tracker(TrackerConfig(d_max=15))
    ids = None
    for k in range(60):
        t = k / 60
        pos = start + vel * t + rng.normal(0, 0.2, (n, 2))
        order = rng.permutation(n)
        tracks = tr.update(k, t, [blob(*pos[i]) for i in order])
        if ids is None:
            ids = {t_.track_id: order[j] for j, t_ in enumerate(tracks)}
            continue
        for t_ in tracks:
            if t_.track_id in ids:
                i = ids[t_.track_id]
                assert np.hypot(t_.blob.u - pos[i, 0], t_.blob.v - pos[i, 1]) < 1e-9
