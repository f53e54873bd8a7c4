"""Power cut during a config save (beacon-sim ``--powercut-after-writes N``), for every N from 1 to
the number of EEPROM writes of the save: after each cut the beacon boots, answers on the bus and
transmits either the old or the new configuration — never a corrupt one, never the defaults; the
new one only once the save's last write (the commit byte, SPEC.md §8.6) is done."""

from __future__ import annotations

import shutil
import signal
import subprocess
from pathlib import Path

import pytest
from modbus_frames import (
    HR,
    UNLOCK_KEY,
    Sim,
    crc16,
    simulator,
    start_sim,
    wait_ready,
    write_multiple,
    write_single,
)
from ringdot import registers

CODING = registers.ENUMS["coding"]
OLD = {"beacon_id": 100, "id_bits": 9, "coding": CODING["rupsook"]}
NEW = {"beacon_id": 613, "id_bits": 10, "coding": CODING["tupsook"]}
FIELDS = ("beacon_id", "id_bits", "coding")
POWERCUT_EXIT = 3


def seed(eeprom: Path, cfg: dict[str, int]) -> None:
    """A factory-programmed EEPROM holding `cfg` (beacon-sim --set on an empty EEPROM)."""
    sets = [a for k, v in cfg.items() for a in ("--set", f"{k}={v}")]
    r = subprocess.run(
        [
            str(simulator("beacon-sim")),
            "--eeprom",
            str(eeprom),
            "--duration",
            "0",
            *sets,
        ],
        check=False,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 0, r.stderr


def save_new(sim: Sim) -> bytes:
    """Unlock, stage NEW, save. Returns the reply to the save ('' if the power went)."""
    assert sim.transact(write_single(1, HR["unlock"], UNLOCK_KEY))[:2] == bytes([1, 6])
    values = [NEW[f] for f in FIELDS]
    assert sim.transact(write_multiple(1, HR["beacon_id"], values))[:2] == bytes([1, 16])
    try:
        return sim.transact(write_single(1, HR["command"], registers.COMMANDS["save"]), timeout=1)
    except OSError:  # the pty went away with the process
        return b""


def boot_and_read(eeprom: Path, trace: Path) -> tuple[dict[str, int], dict[str, str], int]:
    """Boot a copy of `eeprom`: the config read over Modbus, the trace header, the edge count."""
    sim = start_sim("beacon-sim", eeprom, ["--trace", str(trace)])
    try:
        wait_ready(sim)
        over_bus = {f: sim.read_hr(f) for f in FIELDS}
    finally:
        sim.close()
    header: dict[str, str] = {}
    edges = 0
    for line in trace.read_text().splitlines():
        if line.startswith("#"):
            for kv in line[1:].split():
                if "=" in kv:
                    k, v = kv.split("=", 1)
                    header[k] = v
        elif line.strip():
            edges += 1
    return over_bus, header, edges


def as_trace_header(cfg: dict[str, int]) -> tuple[str, str, str]:
    name = {v: k for k, v in CODING.items()}[cfg["coding"]]
    return (str(cfg["beacon_id"]), str(cfg["id_bits"]), name)


@pytest.mark.parametrize("start", ["one_copy", "two_copies"])
def test_powercut_after_every_write_of_a_save(tmp_path: Path, start: str) -> None:
    base = tmp_path / "base.eep"
    seed(base, OLD)
    if start == "two_copies":  # save OLD once more: now the save overwrites an older valid copy
        sim = start_sim("beacon-sim", base)
        try:
            wait_ready(sim)
            sim.transact(write_single(1, HR["unlock"], UNLOCK_KEY))
            r = sim.transact(write_single(1, HR["command"], registers.COMMANDS["save"]))
            assert r == write_single(1, HR["command"], registers.COMMANDS["save"])
        finally:
            sim.close()
    outcomes: list[str] = []
    n = 0
    while True:
        n += 1
        assert n <= 64, "a save should need far fewer EEPROM writes"
        eep = tmp_path / f"cut{n}.eep"
        shutil.copy(base, eep)
        sim = start_sim("beacon-sim", eep, ["--powercut-after-writes", str(n)])
        try:
            wait_ready(sim)
            reply = save_new(sim)
            completed = reply == write_single(1, HR["command"], registers.COMMANDS["save"])
            if not completed:
                sim.proc.wait(timeout=10)
                assert sim.proc.returncode == POWERCUT_EXIT, reply.hex()
        finally:
            if sim.proc.poll() is None:
                sim.proc.send_signal(signal.SIGTERM)
            sim.close()
        over_bus, header, edges = boot_and_read(eep, tmp_path / f"cut{n}.trace")
        got = (header.get("id"), header.get("bits"), header.get("coding"))
        if over_bus == OLD and got == as_trace_header(OLD):
            outcomes.append("old")
        elif over_bus == NEW and got == as_trace_header(NEW):
            outcomes.append("new")
        else:
            outcomes.append(f"corrupt {over_bus} {got}")
        assert edges > 1, f"cut after write {n}: the beacon does not transmit"
        if completed:
            break
    writes = n - 1  # the save completed without a cut at n: it took n - 1 writes
    assert 5 <= writes <= 40
    assert not [o for o in outcomes if o.startswith("corrupt")], outcomes
    # old until the commit byte is written (the save's last write), new from then on
    assert outcomes == ["old"] * (writes - 1) + ["new", "new"], outcomes


def test_interrupted_then_repeated_save_keeps_working(tmp_path: Path) -> None:
    """After a cut in the middle of a save, a new save succeeds and the next boot has it."""
    eep = tmp_path / "e.eep"
    seed(eep, OLD)
    sim = start_sim("beacon-sim", eep, ["--powercut-after-writes", "7"])
    try:
        wait_ready(sim)
        save_new(sim)
        sim.proc.wait(timeout=10)
        assert sim.proc.returncode == POWERCUT_EXIT
    finally:
        sim.close()
    sim = start_sim("beacon-sim", eep)
    try:
        wait_ready(sim)
        assert {f: sim.read_hr(f) for f in FIELDS} == OLD
        assert save_new(sim) == write_single(1, HR["command"], registers.COMMANDS["save"])
        assert sim.read_ir("config_seq") == 2
    finally:
        sim.close()
    over_bus, header, _ = boot_and_read(eep, tmp_path / "t.trace")
    assert over_bus == NEW
    assert (header["id"], header["bits"], header["coding"]) == as_trace_header(NEW)


def test_eeprom_layout_is_the_one_spec_describes(tmp_path: Path) -> None:
    """Parse the EEPROM file after two saves as SPEC.md §8.6 describes it (independently of the
    firmware): two copies at 0 and 64, commit byte, layout version, sequence, length, payload of
    big-endian register words, CRC-16 low byte first."""
    eep = tmp_path / "e.eep"
    sim = start_sim("beacon-sim", eep)
    try:
        wait_ready(sim)
        for _ in range(2):
            assert save_new(sim) == write_single(1, HR["command"], registers.COMMANDS["save"])
    finally:
        sim.close()
    image = eep.read_bytes()
    words = registers.CONFIG_WORDS
    seqs = {}
    for base in (0, 64):
        copy = image[base : base + 5 + 2 * words + 2]
        assert copy[0] == 0xA5 and copy[1] == registers.LAYOUT_VERSION and copy[4] == 2 * words
        crc = crc16(copy[: 5 + 2 * words])
        assert copy[5 + 2 * words :] == bytes([crc & 0xFF, crc >> 8])
        payload = [int.from_bytes(copy[5 + 2 * i : 7 + 2 * i], "big") for i in range(words)]
        for name in FIELDS:
            assert payload[HR[name]] == NEW[name]
        seqs[base] = int.from_bytes(copy[2:4], "big")
    assert seqs == {0: 1, 64: 2}
