"""beacon-sim (native core) and beacon-avrsim (real AVR ELF in simavr) transmit the same edges.

Same EEPROM image, 10 s of simulated time, every coding: the edge times must be identical up to a
constant start offset (both traces start at program tick 0, so the offset found is 0) and the
levels after every edge must agree.

HF codings run with the default half period H = 400 ticks (20 kHz) on both LEDs (keys `both` and
`ring_dot`: the two compare interrupts fall on the same ticks): the AVR port makes each HF run
from its compare interrupt without a core call per toggle (firmware/port/avr/README.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.simulators import make_eeprom, run_simulator
from support.traces import trace_ticks

DURATION_S = 10.2

CONFIGS = {
    # long header with ring/dot keys: tests/test_avrsim_timing.py (against SPEC §4)
    "rupsook_short_both": {
        "coding": "rupsook",
        "id": 91,
        "bits": 9,
        "header": "short",
        "led_keys": "both",
    },
    "tupsook": {"coding": "tupsook", "id": 91, "bits": 9, "symbol_period_s": 1 / 30},
    "upsook": {
        "coding": "upsook",
        "id": 91,
        "bits": 9,
        "led_keys": "both",
        "symbol_period_s": 1 / 30,
    },
    # one LED in HF while the other is constant (its far packet edges go through the worker)
    "upsook_ring": {
        "coding": "upsook",
        "id": 91,
        "bits": 9,
        "led_keys": "ring",
        "symbol_period_s": 1 / 30,
    },
    "ufsook": {
        "coding": "ufsook",
        "id": 91,
        "bits": 9,
        "led_keys": "both",
        "symbol_period_s": 2 / 30,
    },
    "lookup_both": {
        "coding": "lookup",
        "id": 5,
        "bits": 7,
        "led_keys": "both",
        "symbol_period_s": 25 / 165,
        "carrier_n": 25,
    },
    "lookup_ring_dot": {
        "coding": "lookup",
        "id": 5,
        "bits": 7,
        "led_keys": "ring_dot",
        "symbol_period_s": 25 / 165,
        "carrier_n": 25,
    },
    "spb": {"coding": "spb", "id": 0, "bits": 9, "led_keys": "ring_dot"},
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_native_and_avr_traces_identical(tmp_path, name):
    eeprom = make_eeprom(tmp_path / "ee.bin", CONFIGS[name])
    native, avr = tmp_path / "native.trace", tmp_path / "avr.trace"
    run_simulator(
        "beacon-sim", "--eeprom", str(eeprom), "--duration", str(DURATION_S), "--trace", str(native)
    )
    run_simulator(
        "beacon-avrsim",
        "--quiet",
        "--eeprom",
        str(eeprom),
        "--duration",
        str(DURATION_S),
        "--trace",
        str(avr),
    )
    _, t_n, lv_n = trace_ticks(native)
    hdr_a, t_a, lv_a = trace_ticks(avr)
    assert hdr_a["coding"] == CONFIGS[name]["coding"]
    assert hdr_a["id"] == str(CONFIGS[name]["id"])
    assert hdr_a["hf_half_period"] == "400"  # the default H, also for the HF codings
    assert t_a[-1] >= 10 * 16_000_000 * 0.99, "the AVR trace does not cover 10 s"
    offset = int(t_a[0] - t_n[0])
    n = min(len(t_n), len(t_a)) - 1  # the last edge of either run may be cut by its end
    assert n > 20
    np.testing.assert_array_equal(t_a[:n] - offset, t_n[:n])
    np.testing.assert_array_equal(lv_a[:n], lv_n[:n])
    assert offset == 0
