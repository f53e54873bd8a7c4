"""RUPSOOK design math (eq. 5.2–5.17, 5.21, 5.23), response time, SPB pattern parity (§5.3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.analysis.rupsook import design, timing_for
from ringdot.analysis.spb import (
    binarize,
    estimate_count,
    pattern_spb_from_protocol,
    protocol_spb_from_pattern,
    spb_real,
    unsafe_width_s,
)
from ringdot.errors import RingdotError
from ringdot.protocol import EdgeTrace, encode, make_decoder
from ringdot.protocol.rupsook import packet_length
from ringdot.sampling import sample


def test_ideal_c_range():
    d = design(30.0, 5, "long", exposure_s=100e-6)
    assert d["M"] == 15 and d["a_lambda"] == 0.0
    assert (d["c_min"], d["c_max"], d["c_opt"]) == pytest.approx((0.5, 0.6, 0.55))
    assert d["spb_min"] == pytest.approx(10 / 3) and d["spb_max"] == pytest.approx(4.0)
    assert d["spb_opt"] == pytest.approx(2 / 0.55)
    assert d["symbol_period_s"] == pytest.approx(1 / (30 * 15.55))


def test_unsafe_width_makes_range_narrower():
    d = design(30.0, 9, "long", exposure_s=100e-6, threshold_error=30, noise_max=10, jitter_s=50e-6)
    lam = unsafe_width_s(100e-6, 40, 160, 30, 10, 50e-6)
    assert lam == pytest.approx(2 * 30 / 120 * 100e-6 + 2 * 10 / 120 * 100e-6 + 100e-6)
    assert d["a_lambda"] == pytest.approx(lam / d["symbol_period_s"])  # self-consistent eq. 5.13
    a = d["a_lambda"]
    assert d["c_max"] - d["c_min"] == pytest.approx(0.1 - 0.7 * a)  # eq. 5.16
    assert d["c_opt"] == pytest.approx(0.55 + 0.15 * a)  # eq. 5.17
    assert d["feasible"]
    bad = design(30.0, 9, "long", jitter_s=200e-6)
    assert bad["a_lambda"] > 1 / 7 and not bad["feasible"] and bad["c_min"] > bad["c_max"]


def test_response_time_example_5_3_4():
    # SPB 3.5, 9 data bits + the 2-bit header (HHHL), 30 fps: 39 samples per packet, ≈ 2.6 s worst
    # case
    d = design(30.0, 9, "short", spb=3.5)
    assert d["M"] == 22
    assert np.ceil(d["samples_per_packet"]) == 39
    assert d["response_time_s"] == pytest.approx(2.6)


def test_response_time_bounds_the_simulated_first_detection():
    bits, header, spb = 9, "short", 3.5
    pkt = encode("rupsook", 0b101100101, bits, header=header, led_keys="both")
    tr = EdgeTrace.from_packet(pkt, timing_for(30.0, bits, header, spb))
    d = design(30.0, bits, header, spb=spb)
    worst, paper = d["response_time_decoder_s"], d["response_time_s"]
    rng = np.random.default_rng(7)
    firsts = []
    for start in rng.uniform(0, 2 * tr.period, 40):
        x, _ = sample(tr, 100, 30.0, exposure_s=100e-6, start_s=start, low=40, high=160)
        dec = make_decoder("rupsook", bits, header=header, confirm=1)
        first = next(i for i, v in enumerate(x) if dec.push(float(v)))
        firsts.append((first + 1) / 30.0)
    assert max(firsts) <= worst + 1e-9
    assert max(firsts) > 0.95 * paper  # §5.3.4's "almost two packets" is reached


def test_spb_shift_example_5_3_1():
    # nominal SPB 3.5, camera 29.9 Hz instead of 30 (Δf = −0.1 Hz), 5 bits + header: real SPB ≈ 3.2
    r = spb_real(3.5, 30.0, packet_length(5, "long"), -0.1)
    assert r["approx"] == pytest.approx(3.2, abs=0.02)
    assert r["exact"] == pytest.approx(3.2, abs=0.02)
    assert r["linear"] == pytest.approx(
        3.5 - 3.5**2 * 0.1 / (2 * (1 / (30 * (15 + 2 / 3.5)))) / 900, rel=1e-9
    )
    faster = spb_real(3.5, 30.0, packet_length(5, "long"), +0.1)
    assert faster["exact"] > 3.5  # a faster camera reads a higher SPB (§5.3.1)
    d = design(30.0, 5, "long", spb=3.5, cam_freq_error_hz=-0.1)
    assert d["spb_real"] == pytest.approx(r["approx"])


def test_spb_real_exact_matches_simulation():
    bits = 5
    pkt = encode("spb", 0, bits, led_keys="both")
    for header in ("long", "short"):
        m = packet_length(bits, header)
        tr = EdgeTrace.from_packet(pkt, timing_for(30.0, bits, header, 3.5))
        x, _ = sample(
            tr, 4000, 30.0, fps_error_hz=-0.1, exposure_s=50e-6, low=0, high=100, start_s=0.004
        )
        e = estimate_count(binarize(x))
        got, err = e.spb, e.uncertainty
        want = pattern_spb_from_protocol(spb_real(3.5, 30.0, m, -0.1)["exact"], m)
        assert abs(got - want) <= err + 1e-9


@pytest.mark.parametrize("header, m", [("long", 23), ("short", 22)])
def test_spb_pattern_parity(header, m):
    spb = 3.6
    tr = EdgeTrace.from_packet(
        encode("spb", 0, 9, led_keys="both"), timing_for(30.0, 9, header, spb)
    )
    x, _ = sample(tr, 3000, 30.0, exposure_s=50e-6, low=0, high=100, start_s=0.0021)
    e = estimate_count(binarize(x))
    got, err, n_b = e.spb, e.uncertainty, e.detail["n_bits"]
    expect = pattern_spb_from_protocol(spb, m)
    assert abs(got - expect) <= err + 1e-9 and n_b > 100
    if m % 2:
        assert expect == pytest.approx(2 / (1 - 2 / spb))  # odd M: step (1 − c) T_B
    assert protocol_spb_from_pattern(got, m) == pytest.approx(spb, abs=0.05)


def test_timing_for_and_bad_input():
    t = timing_for(30.0, 9, "long", 3.6)
    assert t.symbol_period_s == pytest.approx(1 / (30 * (23 + 2 / 3.6)), rel=1e-9)
    with pytest.raises(RingdotError):
        timing_for(30.0, 9, "long", 0.0)
    with pytest.raises(RingdotError):
        design(-30.0, 9)
    with pytest.raises(RingdotError):
        design(30.0, 20)
    with pytest.raises(RingdotError):
        design(30.0, 9, low=100, high=50)


def test_design_reports_confirmed_latency_and_the_adaptive_frame_rate_band():
    d = design(30.0, 6, "long")
    frame = 1.0 / 30.0
    packet = math.ceil(d["samples_per_packet"] - 1e-9)
    assert d["response_time_confirmed_s"] == pytest.approx(
        d["response_time_decoder_s"] + packet * frame
    )
    # c' = (M + c)/(1 + ε) − M reaches the 0.15 slip floor at +2.37 % (c_opt, M = 17)
    assert d["adaptive_fps_error_min"] == pytest.approx(-0.04)
    assert d["adaptive_fps_error_max"] == pytest.approx((17 + d["c"]) / 17.15 - 1)
    assert 0.02 < d["adaptive_fps_error_max"] < 0.025
