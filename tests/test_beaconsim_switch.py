"""Program changes in beacon-sim happen at packet boundaries, on both LEDs at the same tick: a Modbus
apply at a random instant, identify (2 Hz blink for N s, then back), save + reboot; and the whole path
with pymodbus and mbpoll on the pty in real time."""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest
from ringdot import registers as regmap
from ringdot.protocol import default_timing, encode
from ringdot.protocol.edges import packet_edges
from ringdot.protocol.timing import Timing
from support.beacon_config import CLOCK_HZ, Beacon, config_words, decode_trace
from support.modbus_frames import hexs, write_multiple, write_single
from support.simulators import Simulator, run_simulator
from support.traces import merge_rows, trace_ticks

UNLOCK = regmap.HOLDING["unlock"].address
COMMAND = regmap.HOLDING["command"].address
IDENTIFY_S = regmap.HOLDING["identify_seconds"].address
CMD = regmap.ENUMS["command"]


def shifted(beacon: Beacon, base: int, end: int) -> tuple[np.ndarray, np.ndarray]:
    """Python reference edges of ``beacon`` with its tick 0 at ``base``, rows in [base, end)."""
    ticks, levels = beacon.reference_edges(end - base)
    return ticks + base, levels


def boundaries(beacon: Beacon, after: int, n: int = 3) -> list[int]:
    """The first ``n`` packet boundaries (ticks, SPEC §4) of a beacon running from tick 0 after ``after``."""
    pk = beacon.packet_ticks_q16()
    k = (after << 16) // pk + 1
    return [((k + i) * pk) >> 16 for i in range(n)]


def find_switch(
    ticks, levels, before: Beacon, after: Beacon, candidates: list[int], end: int
) -> int | None:
    """The candidate boundary B for which the trace is `before` up to B and `after` (tick 0 = B) from B."""
    for b in candidates:
        want_t, want_l = merge_rows([before.reference_edges(b), shifted(after, b, end)])
        if len(want_t) == len(ticks) and (want_t == ticks).all() and (want_l == levels).all():
            return b
    return None


SWITCHES = [
    (Beacon("rupsook", 37, 9, "long", "ring_dot"), Beacon("tupsook", 300, 9)),
    (Beacon("tupsook", 5, 5), Beacon("upsook", 21, 5, led_keys="ring")),
    (
        Beacon("upsook", 21, 5, led_keys="ring"),
        Beacon("rupsook", 301, 9, "short", "both"),
    ),
    (
        Beacon("rupsook", 12, 5, "long", "ring"),
        Beacon("rupsook", 13, 5, "short", "ring_dot"),
    ),
    (Beacon("spb", 0, 9), Beacon("steady", 0, 9, led_keys="both")),
]


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("pair", SWITCHES, ids=lambda p: f"{p[0].coding}->{p[1].coding}")
def test_apply_switches_at_a_packet_boundary(tmp_path, pair, seed):
    old, new = pair
    rng = np.random.default_rng(seed)
    pk_old = old.packet_ticks_q16() >> 16
    t0 = float(rng.uniform(1.0, 3.0)) * pk_old / CLOCK_HZ + 0.005  # somewhere in packets 1..3
    script = tmp_path / "apply.txt"
    script.write_text(
        f"{t0:.6f} {hexs(write_single(1, UNLOCK, regmap.UNLOCK_KEY))}\n"
        f"{t0 + 0.01:.6f} {hexs(write_multiple(1, 0, config_words(new)))}\n"
        f"{t0 + 0.04:.6f} {hexs(write_single(1, COMMAND, CMD['apply']))}\n"
    )  # the 37-byte FC 16 frame takes 21 ms at 19200 Bd
    apply_done = int((t0 + 0.04 + 0.007) * CLOCK_HZ)  # 8 characters at 19200 Bd, plus t3.5
    duration = t0 + 0.05 + 3 * (pk_old + (new.packet_ticks_q16() >> 16)) / CLOCK_HZ
    trace = tmp_path / "s.trace"
    run_simulator("beacon-sim", "--trace", str(trace), "--duration", f"{duration:.6f}", "--bus-script", str(script),
            *old.set_args())  # fmt: skip
    _, ticks, levels = trace_ticks(trace)
    end = int(duration * CLOCK_HZ)
    b = find_switch(ticks, levels, old, new, boundaries(old, apply_done - 16000, 3), end)
    assert b is not None, (
        "the trace is not old-program edges up to a packet boundary, then the new one"
    )
    assert b > apply_done - 16000


def test_switch_then_decodes_to_the_new_id(tmp_path):
    old, new = Beacon("rupsook", 37, 9), Beacon("rupsook", 300, 9, led_keys="ring")
    script = tmp_path / "apply.txt"
    script.write_text(
        f"0.1 {hexs(write_single(1, UNLOCK, regmap.UNLOCK_KEY))}\n"
        f"0.12 {hexs(write_multiple(1, 0, config_words(new)))}\n"
        f"0.16 {hexs(write_single(1, COMMAND, CMD['apply']))}\n"
    )
    trace = tmp_path / "s.trace"
    run_simulator(
        "beacon-sim",
        "--trace",
        str(trace),
        "--duration",
        "9",
        "--bus-script",
        str(script),
        *old.set_args(),
    )
    assert set(decode_trace(trace, old, 0.0, 0.14)) <= {37}
    assert set(decode_trace(trace, new, 0.3, 9.0)) == {300}


def test_identify_blinks_2hz_then_resumes_at_a_boundary(tmp_path):
    cfg = Beacon("tupsook", 9, 5)
    script = tmp_path / "identify.txt"
    script.write_text(
        f"0.5 {hexs(write_single(1, IDENTIFY_S, 2))}\n0.52 {hexs(write_single(1, COMMAND, CMD['identify']))}\n"
    )
    trace = tmp_path / "i.trace"
    run_simulator(
        "beacon-sim",
        "--trace",
        str(trace),
        "--duration",
        "5",
        "--bus-script",
        str(script),
        *cfg.set_args(),
    )
    _, ticks, levels = trace_ticks(trace)
    end = 5 * CLOCK_HZ
    blink = Beacon(
        "spb",
        0,
        1,
        led_keys="both",
        timing=Timing(symbol_period_q16=(CLOCK_HZ // 4) << 16),
    )
    blink_ticks, blink_levels = packet_edges(encode("spb", 0, 1, led_keys="both"), blink.timing, 4)
    ok = None
    for b in boundaries(cfg, int(0.526 * CLOCK_HZ), 2):
        e = b + 2 * CLOCK_HZ  # 2 s = 4 blink periods of 1/2 s
        want_t, want_l = merge_rows(
            [
                cfg.reference_edges(b),
                (blink_ticks + b, blink_levels),
                shifted(cfg, e, end),
            ]
        )
        if len(want_t) == len(ticks) and (want_t == ticks).all() and (want_l == levels).all():
            ok = b
    assert ok is not None, (
        "identify is not: config up to a boundary, 2 s of 2 Hz blink, config again"
    )
    on = levels[(ticks >= ok) & (ticks < ok + 2 * CLOCK_HZ)]
    assert (on[:, 0] == on[:, 1]).all() and len(on) == 8  # both LEDs together, 4 on + 4 off


def test_save_and_reboot_transmit_the_saved_config(tmp_path):
    old, new = Beacon("rupsook", 37, 9), Beacon("rupsook", 123, 9)
    script = tmp_path / "save.txt"
    script.write_text(
        f"0.1 {hexs(write_single(1, UNLOCK, regmap.UNLOCK_KEY))}\n"
        f"0.12 {hexs(write_single(1, 0, 123))}\n"
        f"0.14 {hexs(write_single(1, COMMAND, CMD['save']))}\n"
        f"0.28 {hexs(write_single(1, UNLOCK, regmap.UNLOCK_KEY))}\n"  # save locks again
        f"0.3 {hexs(write_single(1, COMMAND, CMD['reboot']))}\n"
    )
    trace, eep = tmp_path / "r.trace", tmp_path / "r.eep"
    run_simulator("beacon-sim", "--trace", str(trace), "--eeprom", str(eep), "--duration", "8", "--bus-script", str(script),
            *old.set_args())  # fmt: skip
    assert set(decode_trace(trace, old, 0.0, 0.3)) <= {37}
    assert set(decode_trace(trace, new, 0.4, 8.0)) == {123}
    # the EEPROM file keeps it: the next boot starts with ID 123 (header = config at boot)
    run_simulator("beacon-sim", "--trace", str(trace), "--eeprom", str(eep), "--duration", "0.1")
    header, _, _ = trace_ticks(trace)
    assert header["id"] == "123"


def test_pymodbus_and_mbpoll_on_the_pty(tmp_path):
    """Real time: pymodbus sets a new ID and applies; mbpoll reads it back; the trace decodes to it.
    (8N1 on the host side: this kernel's pty rejects pyserial's re-setting of PARENB; the simulated
    bus is indifferent to parity.)"""
    from pymodbus.client import ModbusSerialClient

    fast = default_timing("rupsook", 120.0, 9, spb=3.6)  # a 120 fps design keeps the wait short
    cfg = Beacon("rupsook", 37, 9, timing=fast)
    trace = tmp_path / "p.trace"
    sim = Simulator("beacon-sim", trace=trace, eeprom=tmp_path / "p.eep", extra=cfg.set_args())
    try:
        port = sim.port
        client = ModbusSerialClient(port=port, baudrate=19200, parity="N", stopbits=1, timeout=2)
        assert client.connect()
        try:
            r = client.read_holding_registers(0, count=3, device_id=1)
            assert not r.isError() and r.registers == [
                37,
                9,
                regmap.ENUMS["coding"]["rupsook"],
            ]
            assert not client.write_register(UNLOCK, regmap.UNLOCK_KEY, device_id=1).isError()
            assert not client.write_register(0, 222, device_id=1).isError()
            assert not client.write_register(COMMAND, CMD["apply"], device_id=1).isError()
            applied_at = time.monotonic()
        finally:
            client.close()
        res = subprocess.run(
            ["mbpoll", "-m", "rtu", "-a", "1", "-b", "19200", "-P", "none", "-0", "-1", "-t", "4",
             "-r", "0", "-c", "1", "-o", "1", port],
            capture_output=True, text=True, timeout=20, check=False,
        )  # fmt: skip
        assert res.returncode == 0, res.stdout + res.stderr
        values = [
            ln.split(":", 1)[1].split() for ln in res.stdout.splitlines() if ln.startswith("[0]:")
        ]
        assert values == [["222"]], res.stdout
        time.sleep(max(0.0, 2.3 - (time.monotonic() - applied_at)))
    finally:
        assert sim.stop(timeout=10) == 0
    header, ticks, _ = trace_ticks(trace)
    assert header["id"] == "37"
    t_end = ticks[-1] / CLOCK_HZ
    new = Beacon("rupsook", 222, 9, timing=fast)
    assert set(decode_trace(trace, new, t_end - 2.0, t_end, fps=120.0)) == {222}


def test_broadcast_changes_nothing_and_each_beacon_switches_at_its_boundary(tmp_path):
    """Broadcasts never act (SPEC §8.1): a broadcast unlock + write + apply leaves all three beacons of
    a bus on their program; each one then switches at a packet boundary after its own (unicast) apply."""
    old, new = Beacon("rupsook", 5, 9), Beacon("rupsook", 5, 9, led_keys="ring")
    keys = regmap.HOLDING["led_keys"].address
    ring = regmap.ENUMS["led_keys"]["ring"]
    lines = [
        f"0.05 {hexs(write_single(0, UNLOCK, regmap.UNLOCK_KEY))}",  # address 0: broadcast
        f"0.07 {hexs(write_single(0, keys, ring))}",
        f"0.09 {hexs(write_single(0, COMMAND, CMD['apply']))}",
    ]
    applied = {}
    for k in (1, 2, 3):  # 20 ms apart: no request overlaps the previous reply
        t0 = 0.11 + 0.06 * (k - 1)
        lines += [
            f"{t0:.2f} {hexs(write_single(k, UNLOCK, regmap.UNLOCK_KEY))}",
            f"{t0 + 0.02:.2f} {hexs(write_single(k, keys, ring))}",
            f"{t0 + 0.04:.2f} {hexs(write_single(k, COMMAND, CMD['apply']))}",
        ]
        applied[k] = int((t0 + 0.04) * CLOCK_HZ)
    script = tmp_path / "bcast.txt"
    script.write_text("\n".join(lines) + "\n")
    run_simulator("beacon-sim", "--count", "3", "--trace", str(tmp_path / "b{n}.trace"), "--duration", "0.6",
            "--bus-script", str(script), *old.set_args())  # fmt: skip
    end = int(0.6 * CLOCK_HZ)
    for k in (1, 2, 3):
        header, ticks, levels = trace_ticks(tmp_path / f"b{k}.trace")
        assert header["address"] == str(k)
        # the first boundary after its own apply, never one after the broadcasts only
        b = find_switch(ticks, levels, old, new, boundaries(old, applied[k], 3), end)
        assert b is not None, f"beacon {k} did not switch at a packet boundary after its apply"
