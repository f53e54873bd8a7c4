"""The hand-over to the bootloader (command reboot_to_bootloader = 8): unlocked and addressed only,
refused where there is no bootloader, and a hand-over nobody uses returns to the application."""

from __future__ import annotations

import time

from ringdot import registers
from ringdot.device.bus_flash import probe_bootloader
from support.builds import BOOTLOADER, HEX, require_build
from support.modbus_frames import UNLOCK_KEY, exception_frame, write_single
from support.simulators import Simulator, make_eeprom
from support.traces import read_bus_log

COMMAND = registers.HOLDING["command"].address
TO_BOOTLOADER = registers.COMMANDS["reboot_to_bootloader"]


def _resets(log) -> int:
    return sum(1 for e in read_bus_log(log) if e[1] == "reset")


def test_beacon_sim_has_no_bootloader_and_refuses(beacon_sim):
    sim = beacon_sim()
    with sim.open_bus() as bus:
        # locked: refused like every unlock-only command
        assert bus.transact(write_single(1, COMMAND, TO_BOOTLOADER)) == exception_frame(1, 6, 1)
        bus.write_hr("unlock", UNLOCK_KEY)
        assert bus.transact(write_single(1, COMMAND, TO_BOOTLOADER)) == exception_frame(1, 6, 3)
        assert bus.read_ir("last_error") == registers.ENUMS["error"]["bad_command"]


def test_locked_or_broadcast_commands_do_not_hand_over_and_an_unused_hand_over_returns(tmp_path):
    require_build(BOOTLOADER, HEX)
    log = tmp_path / "bus.log"
    sim = Simulator(
        "beacon-avrsim",
        eeprom=make_eeprom(tmp_path / "ee.bin", {"coding": "rupsook", "id": 45}),
        bus_log=log,
        elf=HEX,
        extra=["--bootloader", BOOTLOADER, "--rs485"],
    )
    try:
        with sim.open_bus() as bus:
            assert bus.transact(write_single(1, COMMAND, TO_BOOTLOADER)) == exception_frame(1, 6, 1)
            bus.write_hr("unlock", UNLOCK_KEY)
            assert bus.expect_silence(write_single(0, COMMAND, TO_BOOTLOADER)) == b""
            time.sleep(0.3)
            bus.wait_answering(1, 5)
            assert _resets(log) == 0  # neither the locked nor the broadcast command reset it
            bus.write_hr("command", TO_BOOTLOADER)
        state = probe_bootloader(sim.port)
        assert state is not None and state.handover_address == 1 and state.image_status == 0
        t0 = time.monotonic()
        with sim.open_bus() as bus:
            bus.wait_answering(1, 30)  # the bootloader's idle watchdog (8 s) restarts the app
        assert time.monotonic() - t0 > 4.0 and _resets(log) == 2
    finally:
        sim.stop()
