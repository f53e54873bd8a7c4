"""Site.program_of: a beacon's effective program from the site defaults and its own entry."""

from __future__ import annotations

import pytest
from ringdot.errors import RingdotError
from ringdot.formats.site import site_from_dict
from ringdot.protocol import Timing, default_timing, encode


def make_site(**protocol):
    return site_from_dict(
        {
            "protocol": {"coding": "rupsook", "bits": 9, "header": "short", **protocol},
            "beacons": [
                {"id": 5, "position": [0, 0, 3]},
                {"id": 6, "position": [1, 0, 3], "coding": "tupsook", "led_keys": "both"},
                {"id": 7, "position": [2, 0, 3], "coding": "upsook"},
                {"id": 9, "position": [3, 0, 3], "led_keys": "ring"},
            ],
        }
    )


def test_defaults_and_overrides():
    site = make_site()
    p5 = site.program_of(5)
    assert (p5.coding, p5.bits, p5.header, p5.led_keys) == ("rupsook", 9, "short", "ring_dot")
    assert p5.timing == default_timing("rupsook", 30.0, 9, "short")
    assert p5.packet(5) == encode("rupsook", 5, 9, header="short", led_keys="ring_dot")
    # TUPSOOK is defined on the ring/dot keys and has one header
    p6 = site.program_of(6)
    assert (p6.coding, p6.header, p6.led_keys) == ("tupsook", "long", "ring_dot")
    p7 = site.program_of(7)
    assert p7.led_keys == "both" and p7.timing == default_timing("upsook", 30.0, 9)
    assert site.program_of(9).led_keys == "ring"
    assert site.program_of(7, fps=60.0).timing == default_timing("upsook", 60.0, 9)


def test_site_keys_and_fixed_symbol_period():
    site = make_site(led_keys="both", symbol_period_s=0.002)
    p5 = site.program_of(5)
    assert p5.led_keys == "both"
    assert p5.timing == Timing.from_seconds(0.002)
    p7 = site.program_of(7)  # carrier and HF stay the coding's, only P is the site's
    base = default_timing("upsook", 30.0, 9)
    assert p7.timing.symbol_period_q16 == Timing.from_seconds(0.002).symbol_period_q16
    assert (p7.timing.carrier_n, p7.timing.hf_half_period) == (base.carrier_n, base.hf_half_period)


def test_unknown_beacon():
    with pytest.raises(RingdotError, match="no beacon with id 4"):
        make_site().program_of(4)
