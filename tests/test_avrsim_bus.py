"""The simulated RS-485 bus of beacon-avrsim: --count N beacons behind one pty, --rs485 (a byte is on
the bus only while its MCU drives DE). Two beacons answering at once are a collision; optiboot, which
never drives DE, cannot answer on the bus (why firmware/boot exists)."""

from __future__ import annotations

import re
import subprocess
import time

import pytest
from support.builds import OPTIBOOT, require_build
from support.modbus_frames import read_req
from support.simulators import Simulator, make_eeprom
from support.traces import read_bus_log

pytestmark = pytest.mark.slow


def test_two_beacons_at_one_address_collide_and_the_bus_says_so(tmp_path):
    for k in (1, 2):
        make_eeprom(
            tmp_path / f"ee{k}.bin", {"modbus_address": 1, "coding": "rupsook", "id": 40 + k}
        )
    sim = Simulator(
        "beacon-avrsim",
        eeprom=tmp_path / "ee{n}.bin",
        bus_log=tmp_path / "bus{n}.log",
        count=2,
        ready_address=None,  # both answer address 1: their replies collide
    )

    def replied(k: int) -> bool:
        log = tmp_path / f"bus{k}.log"
        return log.exists() and any(kind == "tx" for _, kind, _ in read_bus_log(log))

    try:
        with sim.open_bus() as bus:
            deadline = time.monotonic() + 30
            while not (replied(1) and replied(2)) and time.monotonic() < deadline:
                bus.transact(read_req(1, 4, 0, 1), timeout=1.0)  # until both have booted
            bus.transact(read_req(1, 4, 0, 1), timeout=1.0)  # both running: one more, together
    finally:
        assert sim.stop() == 0
    err = sim.stderr()
    assert re.search(r"collision: beacons (1 and 2|2 and 1) drive the bus", err), err
    assert " 0 collisions" not in err and "bus: 2 beacons" in err


def test_optiboot_does_not_drive_de_so_nothing_it_sends_reaches_the_bus(tmp_path):
    require_build(OPTIBOOT)
    log = tmp_path / "bus.log"
    sim = Simulator(
        "beacon-avrsim",
        bus_log=log,
        elf="none",
        extra=["--bootloader", OPTIBOOT, "--rs485"],
        ready_address=None,
    )
    try:
        r = subprocess.run(
            ["avrdude", "-c", "arduino", "-p", "m328p", "-P", sim.port, "-b", "115200"]
            + ["-x", "attempts=2"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode != 0 and "not responding" in r.stderr + r.stdout
    finally:
        sim.stop()
    events = read_bus_log(log)
    assert any(kind == "tx-lost" for _, kind, _ in events)
    assert not any(kind == "tx" for _, kind, _ in events)
