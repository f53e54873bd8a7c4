"""The public interface other areas import (names and call shapes of issue 2)."""

from __future__ import annotations

import numpy as np
import ringdot.protocol as P
from ringdot.analysis.rupsook import design, timing_for
from ringdot.sampling import sample


def test_exports():
    for name in (
        "Timing",
        "Packet",
        "encode",
        "packet_edges",
        "EdgeTrace",
        "make_decoder",
        "decode_samples",
        "Detection",
        "CODINGS",
    ):
        assert hasattr(P, name), name
    assert P.CODINGS == ("rupsook", "tupsook", "upsook", "ufsook", "lookup", "spb", "steady", "off")


def test_signatures():
    t = P.Timing()
    assert (t.clock_hz, t.carrier_n, t.hf_half_period) == (16e6, 4, 400)
    assert abs(P.Timing.from_seconds(1 / 30).symbol_period_s - 1 / 30) < 1e-12
    pkt = P.encode("rupsook", 5, 3, header="long", led_keys="ring_dot")
    assert isinstance(pkt.symbols, str)
    ticks, levels = P.packet_edges(pkt, t, packets=2)
    assert (
        ticks.dtype == np.int64
        and levels.dtype == np.uint8
        and levels.shape[1] == 2
        and ticks[0] == 0
    )
    tr = P.EdgeTrace.from_packet(pkt, t)
    assert tr.on_time(np.array([0.0]), np.array([0.01])).shape == (1, 2)
    dec = P.make_decoder("rupsook", 3, header="long", window=10, gamma=1.25, threshold=None)
    assert dec.push(1.0) == [] and dec.partial_bits() is None
    dec.reset()
    x, ft = sample(
        tr,
        5,
        30.0,
        exposure_s=1e-4,
        fps_error_hz=0.0,
        jitter_s=0.0,
        start_s=0.0,
        low=0.0,
        high=1.0,
        weights=(1.0, 1.0),
        noise_sigma=0.0,
        saturation=None,
        bit_depth=None,
        rng=None,
    )
    assert x.shape == ft.shape == (5,)
    d = design(
        30.0,
        9,
        "long",
        exposure_s=1e-4,
        low=40,
        high=160,
        threshold_error=0,
        noise_max=0,
        jitter_s=0,
        spb=None,
        cam_freq_error_hz=None,
    )
    for key in (
        "M",
        "a_lambda",
        "c_min",
        "c_max",
        "c_opt",
        "spb_min",
        "spb_max",
        "spb_opt",
        "symbol_period_s",
        "response_time_s",
    ):
        assert key in d
    assert isinstance(timing_for(30.0, 9, "long", 3.6, clock_hz=16e6, led_keys="both"), P.Timing)
    assert P.Detection(id=3, sample=7).id == 3
