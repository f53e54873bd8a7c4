"""Frame-rate-adaptive RUPSOOK decoder (ringdot.protocol.rate_adaptive) on the camera sample model.

The beacons run the default 30 fps slip design (B = 6, long header, SPB ≈ 3.6); the camera runs
off its nominal rate by −3 % … +2 %, its frame stamps say nominal (index / 30 fps) or are the true
times, frames are dropped, and the beacon clock is off by ±500 ppm. The run-length decoder decodes
only near SPB 3.6 (about ±0.3 %); the adaptive one decodes every case with no wrong ID, and finds
nothing in noise, steady light or random levels.
"""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import default_timing, encode, make_decoder
from ringdot.protocol.rate_adaptive import (
    RateAdaptiveRupsookDecoder,
    fold_histograms,
    header_run,
)
from ringdot.protocol.rupsook import RupsookDecoder
from ringdot.protocol.trace import EdgeTrace
from ringdot.sampling import levels_for_keys, sample

FPS = 30.0
BITS = 6
IDS = (3, 22, 41, 62)
WEIGHTS = (3.0, 1.0)  # ring area : dot area (X brighter than Y)


def samples(beacon_id: int, seconds: float, fps_error: float, *, clock_ppm=0.0, seed=0):
    """(x, true frame times) of one ring/dot beacon; ``fps_error`` relative, ``clock_ppm`` on the
    beacon's clock. The beacon clock reads τ = t·(1 + e): sampling its trace at camera times k/f
    is sampling it at k/(f/(1 + e)) on its own clock."""
    timing = default_timing("rupsook", FPS, BITS, "long")
    trace = EdgeTrace.from_packet(encode("rupsook", beacon_id, BITS), timing)
    lo, hi = levels_for_keys("ring_dot", 60.0, 200.0, WEIGHTS)
    cam = FPS * (1.0 + fps_error)
    seen = cam / (1.0 + clock_ppm * 1e-6)
    x, _ = sample(
        trace,
        int(seconds * FPS),
        FPS,
        exposure_s=1e-4,
        fps_error_hz=seen - FPS,
        start_s=0.137 * beacon_id,
        low=lo,
        high=hi,
        weights=WEIGHTS,
        noise_sigma=3.0,
        rng=seed + beacon_id,
    )
    return x, np.arange(x.size) / cam


def decode(dec, x, t) -> list:
    out = []
    for xx, tt in zip(x.tolist(), t.tolist(), strict=True):
        out += [(tt, d.id) for d in dec.push(xx, tt)]
    return out


def adaptive() -> RateAdaptiveRupsookDecoder:
    return make_decoder("rupsook", BITS, rate_adaptive=True, fps=FPS)


@pytest.mark.parametrize("fps_error", [-0.03, -0.02, -0.01, -0.005, 0.005, 0.01, 0.02])
def test_every_beacon_decodes_across_camera_frame_rate_errors(fps_error: float) -> None:
    for bid in IDS:
        x, t = samples(bid, 7.0, fps_error)
        nominal = np.arange(x.size) / FPS  # stamps that say 30 fps
        got = decode(adaptive(), x, nominal)
        assert got, f"id {bid} at {fps_error:+.1%}: nothing decoded"
        assert {i for _, i in got} == {bid}
        assert got[0][0] < 5.0


def test_the_run_length_decoder_alone_fails_outside_its_band() -> None:
    x, _ = samples(22, 7.0, 0.01)
    dec = RupsookDecoder(BITS, confirm=1)
    assert [d for v in x.tolist() for d in dec.push(v)] == []


@pytest.mark.parametrize("ppm", [-500.0, 500.0])
def test_beacon_clock_error_with_true_frame_times(ppm: float) -> None:
    for bid in IDS:
        x, t = samples(bid, 6.0, -0.01, clock_ppm=ppm)
        got = decode(adaptive(), x, t)
        assert got and {i for _, i in got} == {bid}


def test_dropped_frames_are_gaps_not_resets() -> None:
    rng = np.random.default_rng(3)
    for bid in IDS:
        x, t = samples(bid, 8.0, 0.01)
        keep = rng.random(x.size) >= 0.10
        got = decode(adaptive(), x[keep], t[keep])
        assert got and {i for _, i in got} == {bid}
        assert got[0][0] < 5.0


def test_one_detection_per_packet_period() -> None:
    x, t = samples(41, 10.0, 0.0)
    got = decode(adaptive(), x, t)
    packet_s = (5 + 2 * BITS) / (0.556 * FPS)  # M / c frames
    gaps = np.diff([tt for tt, _ in got])
    assert len(got) >= 6 and gaps.min() > 0.9 * packet_s


def test_noise_steady_light_and_random_levels_give_nothing() -> None:
    rng = np.random.default_rng(5)
    n = 1200
    runs = np.repeat(rng.integers(0, 2, n), rng.integers(1, 4, n))[:n]
    series = {
        "noise": rng.normal(100.0, 5.0, n),
        "steady": np.full(n, 130.0),
        "random levels": rng.integers(0, 2, n) * 100.0 + rng.normal(0, 2, n),
        "random runs": runs * 100.0 + rng.normal(0, 2, n),
    }
    t = np.arange(n) / FPS
    for name, x in series.items():
        assert decode(adaptive(), x, t) == [], name


def test_header_run_needs_exactly_one_hhh() -> None:
    packet = encode("rupsook", 41, BITS).symbols
    assert header_run(packet) == 1
    assert header_run(packet[3:] + packet[:3]) == len(packet) - 2
    assert header_run("LHHLHLLH") is None  # no HHH
    assert header_run("LHHHLHHHL") is None  # two
    assert header_run("LHHHHLHL") is None  # four
    assert header_run("LLLHHHLH") is None  # three L


def test_fold_histograms_bin_every_sample_at_its_phase() -> None:
    """The integer-cast binning equals floor((f·t mod M)·bins) for every rate (reference loop)."""
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 9, 200))
    z = rng.random(200)
    rates = rng.uniform(600, 800, 5)
    for bins in (4, 8):
        ones, cnt = fold_histograms(t, z, rates, 23, bins)
        for r, f in enumerate(rates):
            b = np.floor(np.mod(f * (t - t[0]), 23) * bins).astype(int)
            assert np.allclose(ones[r], np.bincount(b, weights=z, minlength=23 * bins))
            assert np.array_equal(cnt[r], np.bincount(b, minlength=23 * bins))
