"""SPB estimators (dissertation §5.3.3) on samples made by the shared camera model from encoder
traces.

Truth comes from the timing alone: the pattern ``HLHL…`` has period ``2·T_B``; a camera of period
``T_CAM`` advances its phase by ``frac(T_CAM / 2T_B)`` per frame, folded to at most half a period;
the protocol SPB of a packet of M symbols is ``2·T_B / δ_E`` with ``δ_E = T_CAM mod (M·T_B)`` (eq.
5.3, 5.4, 5.21).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot import sampling
from ringdot.analysis import spb
from ringdot.protocol import Timing, default_timing, encode
from ringdot.protocol.rupsook import packet_length
from ringdot.protocol.trace import EdgeTrace


def _timing(bits: int, header: str, design_spb: float, fps: float = 30.0) -> Timing:
    return default_timing("spb", fps, bits, header, spb=design_spb)


def _samples(
    timing: Timing, n: int, cam_fps: float, noise: float = 0.0, seed: int = 0, start: float = 0.0123
):
    """Frames of the spb pattern, via EdgeTrace.from_packet and ringdot.sampling.sample."""
    packet = encode("spb", 0, 9, led_keys="both")
    trace = EdgeTrace.from_packet(packet, timing)
    x, _ = sampling.sample(
        trace,
        n,
        cam_fps,
        exposure_s=100e-6,
        start_s=start,
        low=40,
        high=160,
        noise_sigma=noise,
        rng=seed,
    )
    return x


def _truth(timing: Timing, cam_fps: float, m: int) -> tuple[float, float]:
    t_b = timing.symbol_period_s
    t_cam = 1.0 / cam_fps
    frac = math.fmod(t_cam / (2 * t_b), 1.0)
    pattern = 1.0 / min(frac, 1.0 - frac)
    delta_e = math.fmod(t_cam, m * t_b)  # eq. 5.4: equivalent sampling step of the packet
    return pattern, 2.0 * t_b / delta_e


CASES = [
    # bits, header, design SPB, camera fps, noise
    (9, "long", 3.6, 30.0, 0.0),  # odd M = 23, exactly on design
    (9, "long", 3.6, 29.97, 2.0),  # odd M, camera 0.1 % slow, noise
    (9, "short", 3.6, 29.97, 2.0),  # even M = 22
    (5, "long", 3.5, 29.9, 5.0),  # the §5.3.1 example: 29.9 Hz camera, σ = 5 LSB
    (8, "short", 3.2, 30.05, 1.0),  # even M = 20, fast camera
]


@pytest.mark.parametrize("bits,header,design,cam_fps,noise", CASES)
def test_both_estimators_within_stated_uncertainty(bits, header, design, cam_fps, noise):
    m = packet_length(bits, header)
    assert m % 2 == (1 if header == "long" else 0)
    timing = _timing(bits, header, design)
    true_pattern, true_protocol = _truth(timing, cam_fps, m)
    for n_frames in (60, 150, 400):
        x = _samples(timing, n_frames, cam_fps, noise=noise, seed=n_frames)
        r = spb.measure(x, m_symbols=m, fps=cam_fps)
        assert abs(r.count.spb - true_pattern) <= r.count.uncertainty, (n_frames, r.count)
        assert abs(r.fit.spb - true_pattern) <= r.fit.uncertainty, (n_frames, r.fit)
        assert abs(r.spb_protocol() - true_protocol) <= r.protocol_uncertainty()
        assert abs(r.spb_protocol(r.count) - true_protocol) <= r.protocol_uncertainty(r.count)
        assert r.fit.uncertainty < r.count.uncertainty


def test_odd_m_pattern_differs_from_protocol_and_is_converted():
    timing = _timing(9, "long", 3.6)
    x = _samples(timing, 300, 30.0)
    r = spb.measure(x, m_symbols=23)
    # the alternating pattern of an odd-M design is seen with step (1 - c) T_B: SPB 2/(1 - c) =
    # 4.5, not 3.6
    assert abs(r.spb_pattern - 4.5) <= r.best.uncertainty
    assert abs(r.spb_protocol() - 3.6) <= r.protocol_uncertainty() + 1e-4
    r_even = spb.measure(_samples(_timing(9, "short", 3.6), 300, 30.0), m_symbols=22)
    assert abs(r_even.spb_pattern - 3.6) <= r_even.best.uncertainty + 1e-4


def test_random_phases_rates_exposures_noise_all_covered():
    rng = np.random.default_rng(5)
    misses = 0
    for trial in range(40):
        header = "long" if trial % 2 else "short"
        m = packet_length(9, header)
        timing = _timing(9, header, float(rng.uniform(2.8, 4.6)))
        cam_fps = 30.0 + float(rng.uniform(-0.2, 0.2))
        packet = encode("spb", 0, 9, led_keys="both")
        x, _ = sampling.sample(
            EdgeTrace.from_packet(packet, timing),
            int(rng.integers(40, 400)),
            cam_fps,
            exposure_s=float(rng.choice([50e-6, 200e-6, 500e-6, 1e-3])),
            start_s=float(rng.uniform(0, 1)),
            low=40,
            high=160,
            noise_sigma=float(rng.choice([0.0, 2.0, 5.0, 10.0])),
            rng=trial,
        )
        true_pattern, _ = _truth(timing, cam_fps, m)
        r = spb.measure(x, m_symbols=m)
        misses += abs(r.fit.spb - true_pattern) > r.fit.uncertainty
        misses += abs(r.count.spb - true_pattern) > r.count.uncertainty
    assert misses == 0


def test_threshold_off_the_middle_and_long_exposure():
    # a user threshold at 30 % of the swing with 0.6 ms exposures: H reads shorter than L, the fit's
    # free duty absorbs it; the counter only counts level changes and is unaffected
    timing = _timing(9, "long", 3.6)
    m = packet_length(9, "long")
    packet = encode("spb", 0, 9, led_keys="both")
    x, _ = sampling.sample(
        EdgeTrace.from_packet(packet, timing), 250, 29.97, exposure_s=600e-6, start_s=0.2,
        low=40, high=160, noise_sigma=2.0, rng=4,
    )  # fmt: skip
    true_pattern, _ = _truth(timing, 29.97, m)
    r = spb.measure(x, m_symbols=m, threshold=40 + 0.3 * 120)
    assert abs(r.fit.spb - true_pattern) <= r.fit.uncertainty
    assert abs(r.count.spb - true_pattern) <= r.count.uncertainty
    assert r.fit.uncertainty < r.count.uncertainty


def test_phase_fit_reaches_0_01_in_fewer_frames():
    for header, cam_fps in (("long", 29.97), ("short", 29.97), ("long", 30.02)):
        m = packet_length(9, header)
        timing = _timing(9, header, 3.6)
        x = _samples(timing, 1500, cam_fps, noise=2.0)
        levels = spb.binarize(x)
        params = spb.fit_params(x)
        n_fit = spb.frames_to_reach(levels, 0.01, "phase_fit", **params)
        n_count = spb.frames_to_reach(levels, 0.01, "count")
        assert n_fit is not None and n_count is not None
        assert n_fit * 2 < n_count, (header, n_fit, n_count)
        # and the short record really is that good
        true_pattern, _ = _truth(timing, cam_fps, m)
        assert abs(spb.estimate_phase_fit(levels[:n_fit], **params).spb - true_pattern) <= 0.01


def test_symbol_period_update_is_exact_in_one_step():
    m = 23
    cam_fps = 29.97
    timing = _timing(9, "long", 3.6)
    _, measured = _truth(timing, cam_fps, m)
    new_period = spb.symbol_period_update(timing.symbol_period_q16, measured, 3.6, m)
    _, after = _truth(Timing(symbol_period_q16=int(round(new_period))), cam_fps, m)
    assert abs(after - 3.6) < 1e-4
    # the camera-frequency shift of eq. 5.23 (nominal 3.5, 29.9 Hz → ≈ 3.2) is what the bench
    # corrects
    t5 = _timing(5, "long", 3.5)
    _, shifted = _truth(t5, 29.9, packet_length(5, "long"))
    assert abs(shifted - 3.2) < 0.03


def test_conversions_round_trip():
    for m in (20, 23):
        for s in (2.5, 3.6, 4.9):
            assert spb.protocol_spb_from_pattern(
                spb.pattern_spb_from_protocol(s, m), m
            ) == pytest.approx(s)


def test_bad_records_are_refused():
    with pytest.raises(spb.SpbError, match="constant"):
        spb.measure(np.full(100, 7.0))
    with pytest.raises(spb.SpbError):
        spb.estimate_count(np.array([0, 0, 1, 1], dtype=bool))
    rng = np.random.default_rng(1)
    with pytest.raises(spb.SpbError, match="not an alternating"):
        spb.estimate_phase_fit(rng.random(400) > 0.5)
