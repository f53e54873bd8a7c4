"""A hung main loop resets the MCU through the watchdog, and the beacon transmits its saved
configuration again within 100 ms, once (no reset loop).

The test build beacon-faults.elf hangs its main loop when GPIOR2 holds 0xDE; the harness writes
that key at --hang-at. Edge interrupts keep running while the loop hangs; the watchdog (30 ms) is
only fed by the main loop.
"""

from __future__ import annotations

import numpy as np
from ringdot.protocol import Timing, encode, packet_edges
from support.builds import FAULTS_ELF, require_build
from support.simulators import make_eeprom, run_simulator
from support.traces import read_bus_log, trace_ticks

ID, BITS = 0x5B, 9
HANG_S = 0.4


def test_watchdog_recovers_hung_main_loop(tmp_path):
    require_build(FAULTS_ELF)
    eeprom = make_eeprom(tmp_path / "ee.bin", {"coding": "rupsook", "id": ID, "bits": BITS})
    trace, bus = tmp_path / "t.trace", tmp_path / "bus.log"
    run_simulator(
        "beacon-avrsim",
        "--quiet",
        "--elf",
        str(FAULTS_ELF),
        "--eeprom",
        str(eeprom),
        "--hang-at",
        str(HANG_S),
        "--duration",
        "1.0",
        "--trace",
        str(trace),
        "--bus-log",
        str(bus),
    )
    header, ticks, levels = trace_ticks(trace)
    assert header["resets"] == "1", "expected exactly one watchdog reset (no reset loop)"
    assert header["timer_starts"] == "2"

    events = read_bus_log(bus)
    hang_ns = next(t for t, kind, _ in events if kind == "hang")
    reset_ns = next(t for t, kind, _ in events if kind == "reset")
    assert 0 < reset_ns - hang_ns < 100e6

    # after the reset the saved program starts again from its tick 0
    t_reset = (reset_ns - int(header["program_start_ns"])) * 16e6 / 1e9  # trace time base
    after = np.nonzero(ticks > t_reset)[0]
    assert after.size > 10
    pkt = encode("rupsook", ID, BITS)
    ideal, ideal_lv = packet_edges(
        pkt, Timing(symbol_period_q16=int(header["symbol_period_q16"])), 40
    )
    # rows after the reset: possibly "both off" (MCU in reset), the initial levels (set before
    # program tick 0), then the packet's edges; find where the saved program starts again
    for first in after[:4]:
        restart, lv = ticks[first:], levels[first:]
        n = min(len(restart), len(ideal)) - 1
        if tuple(lv[0]) == tuple(ideal_lv[0]) and np.array_equal(
            np.diff(restart[1:n]), np.diff(ideal[1:n])
        ):
            break
    else:
        raise AssertionError(
            f"the saved program does not restart after the reset: {ticks[after[:6]] - ticks[after[0]]}"
        )
    np.testing.assert_array_equal(lv[1:n], ideal_lv[1:n])
    assert n > 30
    assert (restart[1] - t_reset) / 16e6 < 0.1
