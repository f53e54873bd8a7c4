"""The codings registry (issue 10 item 5): every coding's traits come from its Coding entry."""

from __future__ import annotations

import pytest
from ringdot.errors import RingdotError
from ringdot.protocol import CODINGS, ID_CODINGS, LED_KEYS, default_timing, encode, get_coding
from ringdot.protocol.decoder import make_decoder
from ringdot.protocol.packet import HEADERS
from ringdot.protocol.registry import REGISTRY, get_id_coding


def test_names_and_order():
    assert CODINGS == ("rupsook", "tupsook", "upsook", "ufsook", "lookup", "spb", "steady", "off")
    assert ID_CODINGS == CODINGS[:5]
    assert all(REGISTRY[n].name == n for n in CODINGS)


@pytest.mark.parametrize("name", CODINGS)
def test_packet_length_waves_and_keys_agree_with_encode(name):
    c = get_coding(name)
    bid = 1 if c.carries_id else 0  # 1: an ID valid in every coding (short header needs LSB 1)
    for header in HEADERS:
        for keys in LED_KEYS:
            pkt = encode(name, bid, 5, header=header, led_keys=keys)
            assert pkt.length == c.packet_length(5, header) == len(pkt.symbols)
            assert pkt.header == c.effective_header(header)
            assert pkt.led_keys == c.effective_led_keys(keys)
            for s in set(pkt.symbols):
                assert c.wave(s, 4).kind in ("chips", "hf", "off")


def test_traits():
    tup = get_coding("tupsook")
    assert tup.always_visible and tup.signal == "area" and tup.fixed_led_keys == "ring_dot"
    assert get_coding("rupsook").headers == ("long", "short")
    assert get_coding("rupsook").default_led_keys == "ring_dot"
    assert {get_coding(n).default_led_keys for n in ("upsook", "ufsook", "lookup")} == {"both"}
    assert get_coding("upsook").dark_frames(9) == 12 and get_coding("ufsook").dark_frames(9) == 21
    assert not any(get_coding(n).carries_id for n in ("spb", "steady", "off"))
    assert get_coding("rupsook").batch_decode is not None


def test_unknown_and_id_less_codings():
    with pytest.raises(RingdotError, match="coding must be one of"):
        get_coding("manchester")
    with pytest.raises(RingdotError, match="coding must be one of"):
        encode("manchester", 0, 5)
    with pytest.raises(RingdotError, match="carries no ID"):
        get_id_coding("steady")
    with pytest.raises(RingdotError, match="carries no ID"):
        make_decoder("spb", 5)
    with pytest.raises(RingdotError, match="carries no ID; use id 0"):
        encode("off", 3, 5)
    with pytest.raises(RingdotError, match="does not exist in coding tupsook"):
        get_coding("tupsook").wave("H", 4)


def test_service_patterns_keep_the_rupsook_timing_of_their_program():
    for header in HEADERS:
        rup = default_timing("rupsook", 30.0, 9, header, spb=3.6)
        for name in ("spb", "steady", "off"):
            assert default_timing(name, 30.0, 9, header, spb=3.6) == rup


def test_decoder_factory_per_coding():
    from ringdot.protocol import lookup, rupsook, tupsook, ufsook, upsook

    want = {
        "rupsook": rupsook.RupsookDecoder,
        "tupsook": tupsook.TupsookDecoder,
        "upsook": upsook.UpsookDecoder,
        "ufsook": ufsook.UfsookDecoder,
        "lookup": lookup.LookupDecoder,
    }
    for name in ID_CODINGS:
        # every factory takes the front end's header/window/gamma, used or not
        dec = make_decoder(name, 5, header="long", window=10, gamma=1.25)
        assert type(dec) is want[name]
    assert make_decoder("rupsook", 5, header="short").header == "short"
    assert make_decoder("tupsook", 5, gamma=1.5).gamma == 1.5
