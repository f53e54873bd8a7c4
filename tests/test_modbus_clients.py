"""Commissioning with standard Modbus masters — pymodbus (3.10+ API, ``device_id=``) and mbpoll
(Debian package) — against beacon-sim and beacon-avrsim over the pty:
unlock → set ID and coding → apply → save → reboot → read back.

The clients open the pty without parity (Linux ptys refuse PARENB; see support/raw_bus.py).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from pymodbus.client import ModbusSerialClient
from pymodbus.pdu import ExceptionResponse
from ringdot import registers
from ringdot.protocol import default_timing
from support.modbus_frames import HR, IR, UNLOCK_KEY
from support.simulators import Simulator

KINDS = ["beacon-sim", "beacon-avrsim"]
CMD = registers.COMMANDS
STATUS = registers.ENUMS["status"]


@pytest.fixture(params=KINDS)
def sim(request: pytest.FixtureRequest, tmp_path: Path, start_simulator) -> Simulator:
    """An answering simulator; the client under test opens the pty itself."""
    return start_simulator(request.param, eeprom=tmp_path / "eeprom.bin")


def pymodbus_client(sim: Simulator) -> ModbusSerialClient:
    c = ModbusSerialClient(
        port=sim.port,
        baudrate=19200,
        bytesize=8,
        parity="N",
        stopbits=1,
        timeout=1.0,
        retries=2,
    )
    assert c.connect(), f"pymodbus cannot open {sim.port}"
    return c


def test_pymodbus_commissioning_round_trip(sim: Simulator) -> None:
    c = pymodbus_client(sim)
    try:
        dev = 1
        r = c.read_holding_registers(HR["beacon_id"], count=3, device_id=dev)
        assert not r.isError()
        assert r.registers == [
            registers.HOLDING[n].default for n in ("beacon_id", "id_bits", "coding")
        ]
        # locked: exception 01, nothing changes
        r = c.write_register(HR["beacon_id"], 77, device_id=dev)
        assert isinstance(r, ExceptionResponse) and r.exception_code == 1
        # unlock, ID 345 with 10 bits, TUPSOOK; apply
        assert not c.write_register(HR["unlock"], UNLOCK_KEY, device_id=dev).isError()
        values = [345, 10, registers.ENUMS["coding"]["tupsook"]]
        assert not c.write_registers(HR["beacon_id"], values, device_id=dev).isError()
        # a TUPSOOK symbol lasts one camera frame (SPEC §3.2): 3 registers, high word first
        p_q16 = default_timing("tupsook", 30.0, 10).symbol_period_q16
        words = [(p_q16 >> s) & 0xFFFF for s in (32, 16, 0)]
        assert not c.write_registers(HR["symbol_period"], words, device_id=dev).isError()
        st = c.read_input_registers(IR["status"], count=1, device_id=dev).registers[0]
        assert st & STATUS["staged_dirty"] and st & STATUS["unlocked"]
        assert not c.write_register(HR["command"], CMD["apply"], device_id=dev).isError()
        st = c.read_input_registers(IR["status"], count=1, device_id=dev).registers[0]
        assert not st & STATUS["staged_dirty"]
        assert c.read_input_registers(IR["apply_count"], count=1, device_id=dev).registers == [1]
        # save (re-locks), reboot needs the unlock again
        assert not c.write_register(HR["command"], CMD["save"], device_id=dev).isError()
        assert c.read_holding_registers(HR["unlock"], count=1, device_id=dev).registers == [0]
        assert c.read_input_registers(IR["config_seq"], count=1, device_id=dev).registers == [1]
        assert not c.write_register(HR["unlock"], UNLOCK_KEY, device_id=dev).isError()
        r = c.write_register(HR["command"], CMD["reboot"], device_id=dev)
        assert not r.isError()  # answered before the reboot
        # after the reboot: the saved config, loaded from EEPROM, uptime restarted
        deadline = time.monotonic() + 10
        while True:
            r = c.read_input_registers(IR["status"], count=3, device_id=dev)
            if not r.isError() or time.monotonic() > deadline:
                break
        assert not r.isError()
        assert r.registers[0] & STATUS["from_eeprom"]
        r = c.read_holding_registers(HR["beacon_id"], count=3, device_id=dev)
        assert r.registers == values
        up = c.read_input_registers(IR["uptime"], count=2, device_id=dev).registers
        assert up[0] == 0 and up[1] < 10
        # identification through pymodbus' own request types
        info = c.read_device_information(read_code=1, object_id=0, device_id=dev)
        assert not info.isError()
        assert info.information[0] == b"ringdot" and info.information[1] == b"beacon"
        major, minor = registers.FW_VERSION_MAJOR, registers.FW_VERSION_MINOR
        assert info.information[2] == f"{major}.{minor}".encode()
    finally:
        c.close()


def mbpoll_cmd() -> list[str]:
    exe = shutil.which("mbpoll")
    if exe is None:
        pytest.fail("mbpoll is not installed (Debian package mbpoll)")
    return [
        exe,
        "-m",
        "rtu",
        "-a",
        "1",
        "-b",
        "19200",
        "-P",
        "even",
        "-0",
        "-1",
        "-o",
        "2",
    ]


def mbpoll_write(sim: Simulator, table: str, ref: int, *values: int) -> str:
    """Write `values` from 0-based reference `ref` (one value: FC 06, more: FC 16)."""
    cmd = mbpoll_cmd() + [
        "-t",
        table,
        "-r",
        str(ref),
        sim.port,
        *(str(v) for v in values),
    ]
    r = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, f"{' '.join(cmd)}: {r.stdout}{r.stderr}"
    return r.stdout


def mbpoll_read(sim: Simulator, table: str, ref: int, count: int) -> list[int]:
    cmd = mbpoll_cmd() + ["-t", table, "-r", str(ref), "-c", str(count), sim.port]
    r = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, f"{' '.join(cmd)}: {r.stdout}{r.stderr}"
    got = {int(a): int(b) for a, b in re.findall(r"^\[(\d+)\]:\s+(-?\d+)", r.stdout, re.MULTILINE)}
    assert sorted(got) == list(range(ref, ref + count)), r.stdout
    return [got[k] & 0xFFFF for k in sorted(got)]


def test_mbpoll_commissioning_round_trip(sim: Simulator) -> None:
    assert mbpoll_read(sim, "3", IR["fw_version"], 2) == [
        registers.FW_VERSION,
        registers.LAYOUT_VERSION,
    ]
    mbpoll_write(sim, "4", HR["unlock"], UNLOCK_KEY)
    lookup = registers.ENUMS["coding"]["lookup"]
    mbpoll_write(sim, "4", HR["beacon_id"], 45, 7, lookup)  # FC 16: ID, bits, coding
    mbpoll_write(sim, "4", HR["carrier_n"], 25)
    # a real Lookup bit period (25 blink periods at 165 Hz): 3 registers, high word first
    p_q16 = default_timing("lookup", 30.0, 7).symbol_period_q16
    mbpoll_write(sim, "4", HR["symbol_period"], *((p_q16 >> s) & 0xFFFF for s in (32, 16, 0)))
    mbpoll_write(sim, "4", HR["command"], CMD["apply"])
    assert mbpoll_read(sim, "3", IR["last_error"], 1) == [0]
    mbpoll_write(sim, "4", HR["command"], CMD["save"])
    mbpoll_write(sim, "4", HR["unlock"], UNLOCK_KEY)
    mbpoll_write(sim, "4", HR["command"], CMD["reboot"])
    deadline = time.monotonic() + 10
    while True:
        try:
            values = mbpoll_read(sim, "4", HR["beacon_id"], 3)
            break
        except AssertionError:
            if time.monotonic() > deadline:
                raise
    assert values == [45, 7, lookup]
    assert mbpoll_read(sim, "4", HR["carrier_n"], 1) == [25]
    assert mbpoll_read(sim, "3", IR["status"], 1)[0] & STATUS["from_eeprom"]
