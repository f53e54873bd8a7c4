"""The real AVR binary in simavr puts every LED edge exactly where SPEC §4 says.

Edges are made by Timer1 output compare; the trace dates them from the compare register, so an
edge armed one counter period late, or forced late by an overloaded interrupt, shows up as a wrong
tick. Over more than 10^4 symbols the mean symbol period must equal the configured Q16 period
within 1 ppm and every edge must lie within one tick of its ideal (real-valued) time.
"""

from __future__ import annotations

import numpy as np
from ringdot.protocol import Timing, encode, packet_edges
from support.beacon_config import CLOCK_HZ
from support.simulators import make_eeprom, run_simulator
from support.traces import trace_ticks

# P = 5000 + 12345/65536 ticks: a fraction that exercises the Q16 carry on every symbol.
P_Q16 = 5000 * 65536 + 12345
ID, BITS = 0x16B, 9


def test_rupsook_edges_on_the_exact_grid(tmp_path):
    eeprom = make_eeprom(
        tmp_path / "ee.bin",
        {
            "coding": "rupsook",
            "id": ID,
            "bits": BITS,
            "symbol_period": P_Q16,
            "led_keys": "ring_dot",
        },
    )
    trace = tmp_path / "avr.trace"
    symbols = 10_500
    duration = symbols * P_Q16 / 65536 / CLOCK_HZ + 0.01
    run_simulator(
        "beacon-avrsim",
        "--quiet",
        "--eeprom",
        str(eeprom),
        "--duration",
        f"{duration:.4f}",
        "--trace",
        str(trace),
    )
    header, ticks, levels = trace_ticks(trace)
    assert header["id"] == str(ID) and header["symbol_period_q16"] == str(P_Q16)

    pkt = encode("rupsook", ID, BITS, header="long", led_keys="ring_dot")
    packets = symbols // pkt.length + 2
    ideal_ticks, ideal_levels = packet_edges(pkt, Timing(symbol_period_q16=P_Q16), packets)
    n = len(ticks) - 1  # the last edge may be cut by the end of the run
    assert n > symbols // 2, "too few edges: the firmware lost edges"
    np.testing.assert_array_equal(ticks[:n], ideal_ticks[:n])
    np.testing.assert_array_equal(levels[:n], ideal_levels[:n])

    # every edge lies at floor(k P / 2^16) of some symbol k: within one tick below k P / 2^16
    p = P_Q16 / 65536
    k = np.rint(ticks[:n] / p)
    err = k * p - ticks[:n]
    assert np.all((err >= 0) & (err < 1.0))

    # mean symbol period over the run from the symbol-boundary edges (least squares), in ppm
    slope = np.polyfit(k, ticks[:n], 1)[0]
    assert k[-1] - k[0] >= 10_000
    assert abs(slope / p - 1) < 1e-6
