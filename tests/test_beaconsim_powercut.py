"""beacon-sim power cuts: after every single EEPROM byte write of a save the beacon boots with the old or
the new configuration (never a corrupt or default one) and transmits it; SIGTERM ends a run cleanly."""

from __future__ import annotations

import time

from ringdot import registers as regmap
from support.beacon_config import Beacon, decode_trace
from support.modbus_frames import hexs, write_single
from support.simulators import run_simulator
from support.traces import trace_ticks

UNLOCK = regmap.HOLDING["unlock"].address
COMMAND = regmap.HOLDING["command"].address
KEYS = regmap.HOLDING["led_keys"].address


def test_power_cut_after_every_write_of_a_save(tmp_path):
    old = Beacon("rupsook", 37, 9)
    script = tmp_path / "save.txt"
    script.write_text(
        # 20 ms apart: request, the reply t_c + t3.5 later and the next request never overlap
        f"0.01 {hexs(write_single(1, UNLOCK, regmap.UNLOCK_KEY))}\n"
        f"0.03 {hexs(write_single(1, 0, 300))}\n"
        f"0.05 {hexs(write_single(1, KEYS, regmap.ENUMS['led_keys']['ring']))}\n"
        f"0.07 {hexs(write_single(1, COMMAND, regmap.ENUMS['command']['save']))}\n"
    )
    outcomes: dict[str, int] = {}
    n = 0
    while True:
        n += 1
        assert n < 200, "a save never completed"
        eep, trace = tmp_path / f"c{n}.eep", tmp_path / f"c{n}.trace"
        # the factory config (ID 37) is stored into the new EEPROM before boot, not counted as writes
        cut = run_simulator("beacon-sim", "--eeprom", str(eep), "--bus-script", str(script), "--duration", "0.2",
                      "--powercut-after-writes", str(n), *old.set_args(), check=False)  # fmt: skip
        assert cut.returncode in (0, 3), cut.stderr
        assert eep.stat().st_size == 1024
        run_simulator(
            "beacon-sim", "--eeprom", str(eep), "--trace", str(trace), "--duration", "0.3"
        )
        header, ticks, _ = trace_ticks(trace)
        got = (header["id"], header["led_keys"])
        assert got in (("37", "ring_dot"), ("300", "ring")), f"cut after write {n}: booted {got}"
        assert header["program_error"] == "0"
        assert len(ticks) > 10  # it transmits
        outcomes[got[0]] = outcomes.get(got[0], 0) + 1
        if cut.returncode == 0:  # write n did not happen: the save needs n - 1 writes
            break
    assert n > 10
    assert outcomes.get("37", 0) >= 1 and outcomes.get("300", 0) >= 1
    # the last boot (no cut) transmits the new config, and the host decoder reads it
    run_simulator("beacon-sim", "--eeprom", str(eep), "--trace", str(trace), "--duration", "6.5")
    assert set(decode_trace(trace, Beacon("rupsook", 300, 9, led_keys="ring"), 0.0, 6.5)) == {300}


def test_sigterm_ends_a_realtime_run_with_a_complete_trace(tmp_path, beacon_sim):
    trace = tmp_path / "rt.trace"
    sim = beacon_sim(trace=trace, uart_pty=False)
    time.sleep(0.4)
    assert trace.with_name(trace.name + ".part").exists()  # written while running
    assert sim.stop(timeout=10) == 0  # SIGTERM
    assert not trace.with_name(trace.name + ".part").exists()
    header, ticks, _ = trace_ticks(trace)
    assert header["coding"] == "rupsook"
    assert len(ticks) > 10
