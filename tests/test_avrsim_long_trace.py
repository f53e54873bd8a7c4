"""beacon-avrsim traces stay exact past 288 simulated seconds (the old int64 overflow of t_ns).

One configuration, 300 simulated seconds in beacon-avrsim (not real time) and in beacon-sim from the
same EEPROM image: the AVR trace has non-negative, strictly increasing t_ns reaching past 290 s,
and its edges equal beacon-sim's one for one (the last edge of either run may be cut by its end).
The old avrsim wrote t_ns = (tick·2·10^9 + clock) / (2·clock) in int64, which wraps after
2^63 / (2·10^9) ticks = 288.2 s at 16 MHz. The CPU cost is simavr's (≈ 0.5 s per simulated second
here, independent of the coding), so a coding with few edges keeps the trace files small.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.beacon_config import CLOCK_HZ
from support.simulators import make_eeprom, run_simulator

DURATION_S = 300.0
# RUPSOOK with 0.25 s symbols (a 23-symbol packet every 5.75 s): a few hundred edges on each LED
CONFIG = {
    "coding": "rupsook",
    "id": 91,
    "bits": 9,
    "led_keys": "ring_dot",
    "symbol_period_s": 0.25,
}


def read_rows(path):
    """Header keys and the raw (t_ns, ring, dot) rows of a trace, as written."""
    header: dict[str, str] = {}
    rows = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            for tok in line[1:].split():
                key, sep, value = tok.partition("=")
                if sep:
                    header[key] = value
        elif line.strip():
            rows.append([int(x) for x in line.split()])
    return header, np.array(rows, dtype=np.int64)


@pytest.mark.slow
def test_avrsim_trace_past_300_s_is_monotonic_and_equals_beacon_sim(tmp_path):
    eeprom = make_eeprom(tmp_path / "ee.bin", CONFIG)
    native, avr = tmp_path / "native.trace", tmp_path / "avr.trace"
    duration = f"{DURATION_S:.1f}"
    common = ("--eeprom", str(eeprom), "--duration", duration, "--trace")
    run_simulator("beacon-sim", *common, str(native))
    run_simulator("beacon-avrsim", "--quiet", *common, str(avr), timeout=900)
    assert not (tmp_path / "avr.trace.part").exists()

    hdr_n, rows_n = read_rows(native)
    hdr_a, rows_a = read_rows(avr)
    t_a = rows_a[:, 0]
    assert np.all(t_a >= 0), "negative t_ns in the beacon-avrsim trace"
    assert np.all(np.diff(t_a) > 0), "t_ns of the beacon-avrsim trace is not strictly increasing"
    assert t_a[-1] > 290e9, f"the trace ends at {t_a[-1] / 1e9:.1f} s, not past 290 s"

    # one header key set (SPEC §5), same values for the configuration both transmit
    for key in (
        "clock_hz",
        "address",
        "coding",
        "id",
        "bits",
        "header",
        "led_keys",
        "symbol_period_q16",
        "carrier_n",
        "hf_half_period",
        "fps_nominal",
        "program_error",
    ):
        assert hdr_a[key] == hdr_n[key], key
    assert hdr_a["source"] == "beacon-avrsim" and hdr_n["source"] == "beacon-sim"
    assert hdr_a["coding"] == "rupsook" and hdr_a["id"] == "91"

    n = min(len(rows_n), len(rows_a)) - 1  # the last edge of either run may be cut by its end
    assert rows_n[n - 1, 0] > 288.5e9, "the compared edges must reach past the old overflow"
    np.testing.assert_array_equal(rows_a[:n], rows_n[:n])
    # t_ns recovers the tick exactly (SPEC §5): ticks of a 16 MHz clock are 62.5 ns apart
    # (Python integers: 2·tick·10^9 itself exceeds int64 beyond 288 s)
    ticks = [round(int(t) * CLOCK_HZ / 1e9) for t in t_a]
    back = [(2 * tk * 1_000_000_000 + CLOCK_HZ) // (2 * CLOCK_HZ) for tk in ticks]
    assert back == t_a.tolist()
