"""Power cut during a config save (beacon-sim ``--powercut-after-writes N``), for every N from 1 to
the number of EEPROM writes of the save: after each cut the beacon boots, answers on the bus and
transmits either the old or the new configuration — never a corrupt one, never the defaults; the
new one only once the save's last write (the commit byte, SPEC.md §8.6) is done."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from ringdot import registers
from support.modbus_frames import HR, UNLOCK_KEY, crc16, write_multiple, write_single
from support.raw_bus import RawBus
from support.simulators import Simulator, run_simulator
from support.traces import trace_ticks

CODING = registers.ENUMS["coding"]
OLD = {"beacon_id": 100, "id_bits": 9, "coding": CODING["rupsook"]}
NEW = {"beacon_id": 613, "id_bits": 10, "coding": CODING["tupsook"]}
FIELDS = ("beacon_id", "id_bits", "coding")
POWERCUT_EXIT = 3


def seed(eeprom: Path, cfg: dict[str, int]) -> None:
    """A factory-programmed EEPROM holding `cfg` (beacon-sim --set on an empty EEPROM)."""
    sets = [a for k, v in cfg.items() for a in ("--set", f"{k}={v}")]
    run_simulator("beacon-sim", "--eeprom", str(eeprom), "--duration", "0", *sets, timeout=30)


def save_new(bus: RawBus) -> bytes:
    """Unlock, stage NEW, save. Returns the reply to the save ('' if the power went)."""
    assert bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))[:2] == bytes([1, 6])
    values = [NEW[f] for f in FIELDS]
    assert bus.transact(write_multiple(1, HR["beacon_id"], values))[:2] == bytes([1, 16])
    try:
        return bus.transact(write_single(1, HR["command"], registers.COMMANDS["save"]), timeout=1)
    except OSError:  # the pty went away with the process
        return b""


def boot(eeprom: Path, *extra: str, trace: Path | None = None) -> Simulator:
    """beacon-sim on its pty (following the wall clock), answering at address 1."""
    return Simulator("beacon-sim", eeprom=eeprom, trace=trace, extra=extra)


def boot_and_read(eeprom: Path, trace: Path) -> tuple[dict[str, int], dict[str, str], int]:
    """Boot a copy of `eeprom`: the config read over Modbus, the trace header, the edge count."""
    with boot(eeprom, trace=trace) as sim, sim.open_bus() as bus:
        over_bus = {f: bus.read_hr(f) for f in FIELDS}
    header, ticks, _ = trace_ticks(trace)
    return over_bus, header, len(ticks)


def as_trace_header(cfg: dict[str, int]) -> tuple[str, str, str]:
    name = {v: k for k, v in CODING.items()}[cfg["coding"]]
    return (str(cfg["beacon_id"]), str(cfg["id_bits"]), name)


@pytest.mark.parametrize("start", ["one_copy", "two_copies"])
def test_powercut_after_every_write_of_a_save(tmp_path: Path, start: str) -> None:
    base = tmp_path / "base.eep"
    seed(base, OLD)
    if start == "two_copies":  # save OLD with another fps_nominal: the NEW save then overwrites an
        # older valid copy (saving OLD unchanged would write nothing at all)
        with boot(base) as sim, sim.open_bus() as bus:
            bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))
            bus.transact(write_single(1, HR["fps_nominal"], 2500))
            r = bus.transact(write_single(1, HR["command"], registers.COMMANDS["save"]))
            assert r == write_single(1, HR["command"], registers.COMMANDS["save"])
            assert bus.read_ir("config_slot") == 2
    outcomes: list[str] = []
    n = 0
    while True:
        n += 1
        assert n <= 64, "a save should need far fewer EEPROM writes"
        eep = tmp_path / f"cut{n}.eep"
        shutil.copy(base, eep)
        with boot(eep, "--powercut-after-writes", str(n)) as sim, sim.open_bus() as bus:
            reply = save_new(bus)
            completed = reply == write_single(1, HR["command"], registers.COMMANDS["save"])
            if not completed:
                assert sim.wait(timeout=10) == POWERCUT_EXIT, reply.hex()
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
    # the config copy (at most 55 bytes, SPEC §8.6), then the wear counter (8)
    assert 5 <= writes <= 55 + 8
    assert not [o for o in outcomes if o.startswith("corrupt")], outcomes
    # old until the copy's commit byte is written (its last write), new from then on (the wear
    # counter is written after it)
    olds = outcomes.count("old")
    assert outcomes == ["old"] * olds + ["new"] * (len(outcomes) - olds), outcomes
    assert olds >= 4 and len(outcomes) - olds >= 2, outcomes


def test_interrupted_then_repeated_save_keeps_working(tmp_path: Path) -> None:
    """After a cut in the middle of a save, a new save succeeds and the next boot has it."""
    eep = tmp_path / "e.eep"
    seed(eep, OLD)
    with boot(eep, "--powercut-after-writes", "7") as sim, sim.open_bus() as bus:
        save_new(bus)
        assert sim.wait(timeout=10) == POWERCUT_EXIT
    with boot(eep) as sim, sim.open_bus() as bus:
        assert {f: bus.read_hr(f) for f in FIELDS} == OLD
        assert save_new(bus) == write_single(1, HR["command"], registers.COMMANDS["save"])
        assert bus.read_ir("config_seq") == 2
    over_bus, header, _ = boot_and_read(eep, tmp_path / "t.trace")
    assert over_bus == NEW
    assert (header["id"], header["bits"], header["coding"]) == as_trace_header(NEW)


def test_eeprom_layout_is_the_one_spec_describes(tmp_path: Path) -> None:
    """Parse the EEPROM file after two saves as SPEC.md §8.6 describes it (independently of the
    firmware): two copies at 0 and 64, commit byte, layout version, sequence, length, payload of
    big-endian register words, CRC-16 low byte first."""
    eep = tmp_path / "e.eep"
    with boot(eep) as sim, sim.open_bus() as bus:
        assert save_new(bus) == write_single(1, HR["command"], registers.COMMANDS["save"])
        wear = bus.read_ir("eeprom_wear")
        assert save_new(bus) == write_single(1, HR["command"], registers.COMMANDS["save"])
        assert bus.read_ir("eeprom_wear") == wear  # the same config again: nothing written
        bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))  # a new session: staged = live
        bus.transact(write_multiple(1, HR["beacon_id"], [NEW[f] for f in FIELDS]))
        bus.transact(write_single(1, HR["fps_nominal"], 2500))
        save = write_single(1, HR["command"], registers.COMMANDS["save"])
        assert bus.transact(save) == save
        assert bus.read_ir("eeprom_wear") == wear + 1
    image = eep.read_bytes()
    words = registers.CONFIG_WORDS
    length = 2 * words + 1 + 16  # the words, key set, key
    seqs = {}
    for base in (0, 64):
        copy = image[base : base + 5 + length + 2]
        assert copy[0] == 0xA5 and copy[1] == registers.LAYOUT_VERSION and copy[4] == length
        crc = crc16(copy[: 5 + length])
        assert copy[5 + length :] == bytes([crc & 0xFF, crc >> 8])
        payload = [int.from_bytes(copy[5 + 2 * i : 7 + 2 * i], "big") for i in range(words)]
        for name in FIELDS:
            assert payload[HR[name]] == NEW[name]
        assert copy[5 + 2 * words :][:17] == bytes(17)  # no beacon key: flag 0, key zero
        seqs[base] = int.from_bytes(copy[2:4], "big")
    assert seqs == {0: 1, 64: 2}
