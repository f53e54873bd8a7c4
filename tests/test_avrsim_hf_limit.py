"""The real binary refuses timings its interrupts cannot serve, and stays reachable.

The AVR port keeps up with HF on both LEDs down to H = 350 ticks (tests/test_avrsim_vs_sim.py runs the
default 400 exactly) and is built with RD_MIN_HF_TICKS = 400; chips of 2000 ticks on both LEDs would leave
the main loop no time for Modbus, so it is built with RD_MIN_CHIP_TICKS = 4000. An `apply` below either
limit is refused with exception 03 and the reason; the beacon keeps answering. The native limits are lower.
"""

from __future__ import annotations

import json
import subprocess

from ringdot import registers
from ringdot.protocol import default_timing
from support.cli import ringdot_process

PERR = registers.ENUMS["program_error"]


def _beacon(port: str, *args: str) -> subprocess.CompletedProcess:
    return ringdot_process("beacon", "--port", port, *args, timeout=60)


def _counters(port: str) -> dict[str, int]:
    got = _beacon(port, "get", "apply_count", "last_error", "--json")
    assert got.returncode == 0, got.stderr
    return json.loads(got.stdout)


def test_apply_of_too_short_hf_or_chips_is_refused_on_the_avr(tmp_path, avr_sim):
    port = avr_sim(eeprom=tmp_path / "ee.bin", duration=60, quiet=True).port
    upsook = f"symbol_period={default_timing('upsook', 30.0, 9).symbol_period_q16}"
    refused = _beacon(port, "set", "coding=upsook", upsook, "hf_half_period=300", "--apply")
    assert refused.returncode == 2
    assert len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    assert (
        "03" in refused.stderr and "hf_half_period is below this beacon's limit" in refused.stderr
    )
    assert _counters(port) == {"apply_count": 0, "last_error": 256 + PERR["hf"]}
    # TUPSOOK with 8 chips of 2000 ticks per symbol
    short_chips = _beacon(
        port,
        "set",
        "coding=tupsook",
        "carrier_n=4",
        f"symbol_period={8 * 2000 * 65536}",
        "--apply",
    )
    assert short_chips.returncode == 2
    assert "symbol_period gives symbols or chips shorter" in short_chips.stderr
    # still reachable, and neither configuration went live
    assert _counters(port) == {"apply_count": 0, "last_error": 256 + PERR["period_small"]}
    accepted = _beacon(port, "set", "coding=upsook", upsook, "hf_half_period=400", "--apply")
    assert accepted.returncode == 0, accepted.stderr
    assert _counters(port)["apply_count"] == 1


def test_modbus_keeps_answering_while_both_leds_run_hf(tmp_path, avr_sim):
    """Lookup ID 0 is mostly `0` bits (HF half brightness) on both LEDs (ring_dot keys): the compare
    interrupts run at H = 400 ticks nearly all the time, and the main loop still serves the bus."""
    lookup = default_timing("lookup", 30.0, 7)
    port = avr_sim(eeprom=tmp_path / "ee.bin", duration=60, quiet=True).port
    settings = [
        "coding=lookup",
        "id_bits=7",
        "beacon_id=0",
        "led_keys=ring_dot",
        f"carrier_n={lookup.carrier_n}",
        f"symbol_period={lookup.symbol_period_q16}",
        "hf_half_period=400",
    ]
    applied = _beacon(port, "set", *settings, "--apply")
    assert applied.returncode == 0, applied.stderr
    for _ in range(5):
        got = _beacon(port, "get", "beacon_id", "coding", "hf_half_period", "--json")
        assert got.returncode == 0, got.stderr
        assert '"coding":"lookup"' in got.stdout.replace(" ", "")
    assert _beacon(port, "set", "identify_seconds=3").returncode == 0
