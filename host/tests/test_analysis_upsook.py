"""UPSOOK unsafe widths and outages (eq. 3.8–3.18) against Table 3.1 and the camera model.

§3.4's link: n = 4, 30 fps, δ = 0.2 µs, S = 250 µs, A_L = 7, A_H = 109, 9 bits; measured noise σ =
0.6 LSB. We take the maximum noise amplitude A_n = 3σ = 1.8 LSB and no jitter.

"""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.upsook import outage, unsafe_widths
from ringdot.errors import RingdotError
from ringdot.protocol import EdgeTrace, Timing, decode_samples, encode
from ringdot.sampling import sample

LINK = dict(
    fps=30.0, n=4, slip_s=0.2e-6, exposure_s=250e-6, low=7.0, high=109.0, noise_max=1.8, bits=9
)
TABLE_3_1 = {20: 33.5, 50: 8.5, 58: 1.8}  # theoretical T_unsafe (s); T_P = 694 s for all


@pytest.mark.parametrize("q", sorted(TABLE_3_1))
def test_table_3_1_theoretical_column(q):
    o = outage(threshold=q, **LINK)
    assert o["period_s"] == pytest.approx(694, abs=1.0)
    assert o["unsafe_s"] == pytest.approx(TABLE_3_1[q], rel=0.05)


def test_unsafe_width_components():
    w = unsafe_widths(
        exposure_s=250e-6,
        low=7,
        high=109,
        threshold=50,
        noise_max=1.8,
        jitter_s=1e-6,
        slip_s=0.2e-6,
        bit_index=9,
    )
    assert w["q0"] == 58
    assert w["lambda_q_s"] == pytest.approx(2 * 8 / 102 * 250e-6)  # eq. 3.8
    assert w["lambda_n_s"] == pytest.approx(2 * 1.8 / 102 * 250e-6)  # eq. 3.9
    assert w["lambda_j_s"] == pytest.approx(2e-6)  # eq. 3.10
    assert w["lambda_f_s"] == pytest.approx(9 * 0.2e-6)  # eq. 3.12
    assert w["lambda_space_s"] - w["lambda_mark_s"] == pytest.approx(
        w["lambda_q_s"]
    )  # eq. 3.13–3.14


def test_outage_rejects_bad_links():
    with pytest.raises(RingdotError, match="slip"):
        outage(threshold=50, **{**LINK, "slip_s": 0.0})
    with pytest.raises(RingdotError):
        outage(threshold=50, **{**LINK, "n": 0})


def test_camera_model_shows_the_outage_period():
    """Simulate 1500 s of the §3.4 link (45 000 frames, vectorized) and decode with Q = 50."""
    fps, delta = LINK["fps"], LINK["slip_s"]
    bid = 0b101100101
    trace = EdgeTrace.from_packet(
        encode("upsook", bid, 9, led_keys="both"), Timing.from_seconds(1 / fps)
    )
    f_real = 1 / (1 / fps + delta)
    n = int(1500 * f_real)
    x, _ = sample(
        trace,
        n,
        fps,
        exposure_s=LINK["exposure_s"],
        fps_error_hz=f_real - fps,
        low=7,
        high=109,
        noise_sigma=0.6,
        bit_depth=8,
        rng=1,
        start_s=0.0,
    )
    dets = decode_samples("upsook", 9, x, threshold=50)
    good = np.array([d.sample for d in dets if d.id == bid])
    gaps = np.diff(good) / f_real
    starts = good[:-1][gaps > 1.0] / f_real
    lengths = gaps[gaps > 1.0]
    # group gap fragments into outages (within 60 s of each other)
    outages = [starts[0]]
    for s in starts[1:]:
        if s - outages[-1] > 60:
            outages.append(s)
    predicted = outage(threshold=50, **LINK)
    assert len(outages) >= 2
    spacing = np.diff(outages)
    assert np.all(np.abs(spacing - predicted["period_s"]) < 0.03 * predicted["period_s"])
    # away from the start-up, each outage lasts about T_unsafe (8.3 s here; Table 3.1: 8.5 s)
    late = lengths[starts > 100]
    assert 0.5 * predicted["unsafe_s"] < late.max() < 1.5 * predicted["unsafe_s"]
    # and between outages the link is up: a detection every packet (11 frames)
    assert np.median(np.diff(good)) == 11


@pytest.mark.parametrize("q", sorted(TABLE_3_1))
def test_camera_model_outage_lengths(q):
    """Simulate only a window around the second predicted outage (660–740 s; the first starts at 0 s
    here).

    The gap between good detections is the outage plus up to two packets (the confirmation needs two
    whole good packets); 8-bit quantization adds ±0.5 LSB to the 3σ noise, so Q = Q0 comes out
    somewhat longer.

    """
    fps, delta = LINK["fps"], LINK["slip_s"]
    bid = 0b101100101
    trace = EdgeTrace.from_packet(
        encode("upsook", bid, 9, led_keys="both"), Timing.from_seconds(1 / fps)
    )
    f_real = 1 / (1 / fps + delta)
    k0, n = int(660 * f_real), int(80 * f_real)
    # frames are stamped at the start of their exposure: the window of the frame stamped
    # k0 / f_real − S ends at k0 / f_real, where the outage schedule above counts from
    x, _ = sample(
        trace, n, fps, exposure_s=LINK["exposure_s"], fps_error_hz=f_real - fps, low=7, high=109,
        noise_sigma=0.6, bit_depth=8, rng=2, start_s=k0 / f_real - LINK["exposure_s"],
    )  # fmt: skip
    dets = decode_samples("upsook", 9, x, threshold=q)
    good = np.array([d.sample for d in dets if d.id == bid])
    gaps = np.diff(good) / f_real
    packet_s = 11 / f_real
    measured = gaps.max() - 2 * packet_s
    theory = outage(threshold=q, **LINK)["unsafe_s"]
    assert gaps.max() > 1.0  # the outage is inside the window
    if q == 58:
        assert 0.5 * theory < measured < 2.0 * theory
    else:
        assert abs(measured - theory) < 0.2 * theory
