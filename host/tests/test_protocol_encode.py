"""Encoders (SPEC §3), exact edges over long runs (SPEC §4) and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.rupsook import timing_for
from ringdot.errors import RingdotError
from ringdot.protocol import (
    CODINGS,
    Timing,
    default_timing,
    encode,
    end_tick,
    packet_edges,
    packet_waveform,
)
from ringdot.protocol.lookup import header_positions, is_valid_id, valid_ids


def test_rupsook_symbols_match_figure_5_1():
    # Figure 5.1: header LHHHL then bits 1110011, Manchester 1 = HL, 0 = LH (eq. 5.1)
    p = encode("rupsook", 0b1110011, 7)
    assert p.symbols == "LHHHL" + "HL" * 3 + "LH" * 2 + "HL" * 2
    assert p.length == 5 + 2 * 7  # eq. 5.2
    s = encode("rupsook", 0b1110011, 7, header="short")
    assert s.symbols == "HHHL" + p.symbols[5:]
    # the repeated short packet contains the long header at every packet boundary
    rep = s.symbols * 3
    assert rep.count("LHHHL") == 2 and "HHH" not in s.symbols[4:]


def test_short_header_needs_lsb_one():
    with pytest.raises(RingdotError, match="least significant bit"):
        encode("rupsook", 0b10, 2, header="short")


def test_tupsook_upsook_ufsook_lookup_symbols():
    assert encode("tupsook", 0b10, 2).symbols == "YXXXY" + "XY" + "YX"
    assert encode("tupsook", 1, 1, led_keys="both").led_keys == "ring_dot"
    assert encode("upsook", 0b011, 3).symbols == "FM" + "SMM"  # Figure 3.1
    assert encode("ufsook", 0b1000, 4).symbols == "FMMSSS"
    assert encode("lookup", 0b0000101, 7).symbols == "1110" + "0000101"
    assert encode("spb", 0, 9).symbols == "HL"
    assert encode("steady", 0, 1).symbols == "H"
    assert encode("off", 0, 1).symbols == "O"


def test_lookup_validity_is_cyclic():
    assert header_positions("11101110") == [0, 4]
    assert is_valid_id(0b1, 1) and is_valid_id(0, 1)
    assert not is_valid_id(0b01110, 5)  # 1110 01110: the header again at position 5
    assert not is_valid_id(0b11100, 5)
    with pytest.raises(RingdotError, match="contains the header"):
        encode("lookup", 0b01110, 5)
    for bid in valid_ids(7):
        code = encode("lookup", bid, 7).symbols
        assert header_positions(code) == [0]
    assert len(valid_ids(7)) < 128


@pytest.mark.parametrize(
    "args, match",
    [
        (("rupsook", 32, 5), "0..31"),
        (("rupsook", -1, 5), "0..31"),
        (("rupsook", 0, 0), "1..16"),
        (("rupsook", 0, 17), "1..16"),
        (("upsook", 1.5, 5), "integer"),
        (("nope", 0, 5), "coding"),
        (("steady", 3, 5), "carries no ID"),
    ],
)
def test_bad_programs(args, match):
    with pytest.raises(RingdotError, match=match):
        encode(*args)


def test_bad_options():
    with pytest.raises(RingdotError, match="header"):
        encode("rupsook", 1, 1, header="medium")
    with pytest.raises(RingdotError, match="led_keys"):
        encode("rupsook", 1, 1, led_keys="dot")


@pytest.mark.parametrize("period", [0, -5, 100, 0.0])
def test_non_positive_or_sub_tick_periods(period):
    with pytest.raises(RingdotError, match="symbol_period_q16"):
        Timing(symbol_period_q16=period)


@pytest.mark.parametrize("seconds", [0.0, -1e-3, float("nan")])
def test_from_seconds_rejects_bad_periods(seconds):
    with pytest.raises(RingdotError, match="positive"):
        Timing.from_seconds(seconds)


def test_timing_rounding_and_defaults():
    t = Timing.from_seconds(1 / 30)
    assert t.symbol_period_q16 == round(16e6 / 30 * 65536)
    assert abs(t.symbol_period_s - 1 / 30) < 1e-12
    assert default_timing("ufsook", 30).symbol_period_s == pytest.approx(2 / 30, abs=1e-12)
    look = default_timing("lookup", 30)
    assert look.carrier_n == 25 and look.symbol_period_s == pytest.approx(25 / 165, abs=1e-12)
    rup = timing_for(30, 9, "short", 3.5)
    assert rup.symbol_period_s == pytest.approx(1 / (30 * (22 + 2 / 3.5)), rel=1e-9)


def test_million_symbol_run_ends_where_k_times_p_says():
    p = encode("rupsook", 0b101101001, 9)
    t = timing_for(29.97, 9, "long", 3.55)
    assert t.symbol_period_q16 % 65536 != 0
    packets = -(-1_000_000 // p.length)
    k = packets * p.length
    ticks, levels = packet_edges(p, t, packets)
    end = end_tick(p, t, packets)
    assert end == (k * t.symbol_period_q16) // 65536  # exact, Python integers
    assert ticks[-1] < end
    # every edge is a symbol boundary floor(j·P/65536) for some j: recover j and check exactly
    j = np.rint(ticks.astype(np.float64) * 65536 / t.symbol_period_q16).astype(np.int64)
    assert np.all((j * t.symbol_period_q16) >> 16 == ticks)
    # no drift: the mean period over the run is P to within one tick over the whole run
    assert abs(end * 65536 / k - t.symbol_period_q16) < 65536 / k * 2
    # and the level at symbol j is the symbol's key level (ring_dot: H = ring on)
    sym = np.frombuffer((p.symbols * packets).encode(), dtype=np.uint8)
    assert np.all(levels[:, 0] == (sym[j] == ord("H")))
    assert np.all(levels[:, 1] == 1 - levels[:, 0])


def test_edges_every_coding_start_at_zero_and_increase():
    for coding in CODINGS:
        p = encode(coding, 0, 5, led_keys="both" if coding not in ("tupsook",) else "ring_dot")
        t = default_timing(coding, 120.0, 5, carrier_n=3)
        ticks, levels = packet_edges(p, t, 3)
        assert ticks[0] == 0 and np.all(np.diff(ticks) > 0)
        assert np.all(np.any(levels[1:] != levels[:-1], axis=1))
        if coding == "off":
            assert ticks.size == 1 and levels.tolist() == [[0, 0]]


def test_packet_waveform_segments():
    p = encode("ufsook", 0b10, 2, led_keys="ring")
    t = default_timing("ufsook", 30, carrier_n=4)
    segs = packet_waveform(p, t)
    assert [s.symbol for s in segs] == list("FMMS")
    assert segs[1].ring.kind == "square" and segs[1].ring.period_s == pytest.approx(
        1 / (3.5 * 30), rel=1e-6
    )
    assert segs[3].ring.period_s == pytest.approx(1 / 120, rel=1e-6)
    assert segs[0].ring.period_s == pytest.approx(2 * 400 / 16e6)
    assert all(s.dot.kind == "const" and s.dot.level == 0 for s in segs)
    r = packet_waveform(encode("rupsook", 1, 1), timing_for(30, 1, "long", 3.6))
    assert [(s.ring.level, s.dot.level) for s in r] == [
        (0, 1),
        (1, 0),
        (1, 0),
        (1, 0),
        (0, 1),
        (1, 0),
        (0, 1),
    ]


def test_packet_edges_rejects_bad_counts():
    p = encode("rupsook", 1, 1)
    t = Timing()
    with pytest.raises(RingdotError):
        packet_edges(p, t, 0)
    with pytest.raises(RingdotError, match="overflow"):
        packet_edges(p, Timing(symbol_period_q16=1 << 60), 100)
