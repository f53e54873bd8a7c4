"""Sub-threshold tracking (issue 16 item 2): an identified beacon whose image dims below the
detection threshold for a stretch stays tracked at its measured position (the aperture around
the tracker's prediction, :func:`ringdot.vision.aperture.faint_centroid`), keeps its ID and is
still decoded; without it the track is purged and the beacon must be identified again."""

from __future__ import annotations

import numpy as np
from ringdot.protocol import EdgeTrace, default_timing, encode
from ringdot.sampling import sample
from ringdot.vision.identifier import CodingGroup
from ringdot.vision.pipeline import Pipeline

FPS, BITS = 30.0, 6
IDS = (0b101101, 0b010011)
H, W = 120, 160
N = 420
DIM = slice(120, 330)  # frames where beacon 0 is dimmed below Q
SPOT_SIGMA = 2.0
DIM_GAIN = 0.045


def scene(seed: int = 4):
    """Frames of two RUPSOOK ring/dot beacons as Gaussian spots (peak ∝ the sampled intensity
    of eq. 2.3, the ring 70 % of the light: X 168 DN, Y 72 DN) on a floor of 10 DN with σ = 1
    read noise (Q ≈ 19 DN); beacon 0 drifts 0.15 px/frame and is dimmed to ``DIM_GAIN`` in
    ``DIM``: X peaks at 7.6 DN above the floor, no pixel passes Q."""
    rng = np.random.default_rng(seed)
    timing = default_timing("rupsook", FPS, BITS, "long")
    rel = []
    for bid in IDS:
        trace = EdgeTrace.from_packet(encode("rupsook", bid, BITS, led_keys="ring_dot"), timing)
        x, _ = sample(
            trace, N, FPS, exposure_s=200e-6, start_s=float(rng.uniform(0, 1)),
            low=0.0, high=1.0, weights=(0.7, 0.3),
        )  # fmt: skip
        rel.append(x)
    yy, xx = np.mgrid[0:H, 0:W]
    truth = []
    for k in range(N):
        img = 10.0 + rng.normal(0.0, 1.0, (H, W))
        centres = [(40.0 + 0.15 * k, 50.0), (120.0, 80.0)]
        for j, (cu, cv) in enumerate(centres):
            peak = 240.0 * rel[j][k] * (DIM_GAIN if j == 0 and DIM.start <= k < DIM.stop else 1.0)
            img += peak * np.exp(-((xx - cu) ** 2 + (yy - cv) ** 2) / (2 * SPOT_SIGMA**2))
        truth.append(centres)
        yield k, k / FPS, np.clip(np.rint(img), 0, 255).astype(np.uint8), truth


def run(follow_faint: bool):
    """The pipeline over the scene: (pipeline, per frame (detections, true centres, packets of
    beacon 0's ID decoded so far on all tracks))."""
    timing = default_timing("rupsook", FPS, BITS, "long")
    group = CodingGroup(
        "rupsook", BITS, "long", "ring_dot", frozenset(IDS), fps=FPS,
        symbol_period_s=timing.symbol_period_s,
    )  # fmt: skip
    pipe = Pipeline(groups=[group], follow_faint=follow_faint)
    out = []
    for k, t, img, truth in scene():
        fd = pipe.process(k, t, img)
        packets = sum(st.votes[IDS[0]] for st in pipe.identifier.states.values())
        out.append((fd, truth[-1], packets))
    return pipe, out


def beacon0_records(out):
    """Per frame: the record nearest beacon 0's true centre (within 3 px), or None."""
    got = []
    for fd, centres, _ in out:
        cu, cv = centres[0]
        near = [r for r in fd.tracks if np.hypot(r.u - cu, r.v - cv) < 3.0]
        got.append(near[0] if near else None)
    return got


def test_a_dimmed_beacon_stays_tracked_identified_and_decoded() -> None:
    pipe, out = run(follow_faint=True)
    recs = beacon0_records(out)
    before, after = recs[DIM.start - 1], recs[DIM.stop + 5]
    assert before is not None and before.id == IDS[0] and before.area > 0
    # one track through the stretch: measured below the threshold (area 0) in the frames where
    # the ring is lit, predicted in between (the dot alone is too faint), never purged
    assert after is not None and after.track == before.track and after.id == IDS[0]
    in_dim = [r for r in recs[DIM] if r is not None]
    assert len(in_dim) > 0.4 * (DIM.stop - DIM.start)
    assert all(r.track == before.track and r.id == IDS[0] and r.area == 0 for r in in_dim)
    for fd, centres, _ in out:  # no record names a beacon away from it, and no wrong ID
        for r in fd.tracks:
            if r.id is not None:
                assert r.id in IDS
                cu, cv = centres[IDS.index(r.id)]
                assert np.hypot(r.u - cu, r.v - cv) < 3.0
    # decoding went on below the threshold: packets of the beacon's ID within the stretch
    decoded = out[DIM.stop - 1][2] - out[DIM.start][2]
    assert decoded >= 3
    st = pipe.identifier.states[before.track]
    assert set(st.votes) == {IDS[0]}


def test_without_following_the_track_is_lost_in_the_stretch() -> None:
    _, out = run(follow_faint=False)
    recs = beacon0_records(out)
    assert sum(r is None for r in recs[DIM]) > 0.9 * (DIM.stop - DIM.start)
    before, after = recs[DIM.start - 1], recs[DIM.stop + 5]
    assert before is not None and after is not None and after.track != before.track


def test_aperture_is_clipped_to_the_frame_on_every_side():
    """A track predicted partly or wholly off the frame: only the pixels on it count, and an
    aperture entirely outside (left/above as well as right/below) sums to nothing."""
    from ringdot.vision.aperture import aperture_sum, faint_centroid

    raw = np.full((10, 12), 5.0)
    raw[0, 0] = 50.0
    assert aperture_sum(raw, 0.0, 0.0, 3, 5.0) == 45.0  # a 4 x 4 corner of the 7 x 7 aperture
    for u, v in ((-20.0, -20.0), (-20.0, 5.0), (5.0, -20.0), (40.0, 5.0), (5.0, 40.0)):
        assert aperture_sum(raw, u, v, 3, 5.0) == 0.0
        assert faint_centroid(raw, u, v, 3, 5.0, 1.0) is None
