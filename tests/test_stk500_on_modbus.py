"""What the other beacons on the bus make of a firmware update: the whole STK500v1 session avrdude
sends to a bootloader (beacon.hex written and verified), command by command with the gaps a
bootloader's answers leave, fed to Modbus beacons set to the bootloader's bit rate (the worst case:
at their usual 19200 Bd their UARTs see mostly framing errors). The beacons sit at the
addresses the STK500 command bytes spell ('0' GET_SYNC, 'U' LOAD_ADDRESS, 'd' PROG_PAGE, 't'
READ_PAGE): every "frame" has a bad CRC or is too short or too long, so none of them answers, and
all answer normally afterwards."""

from __future__ import annotations

import time

from ringdot import board, registers
from ringdot.device.intel_hex import read_hex
from support.builds import HEX, require_build
from support.simulators import Simulator, make_eeprom

ADDRESSES = (ord("0"), ord("U"), ord("d"), ord("t"))
BOOT_BAUD = board.BOOT_BAUD  # the beacons run at the bootloader's rate: every byte reaches them
PAGE = 128


def stk500_session(image: bytes) -> list[bytes]:
    """The commands avrdude -c arduino sends to write and verify ``image`` (one bytes per command)."""
    cmds = [b"0 ", b"0 ", b"A\x81 ", b"A\x82 ", b"B" + bytes(20) + b" ", b"E\x05" + bytes(4) + b" "]
    cmds += [b"P ", b"u "]
    pages = range(0, len(image), PAGE)
    for addr in pages:
        words = addr // 2
        cmds.append(b"U" + bytes([words & 0xFF, words >> 8]) + b" ")
        cmds.append(b"d\x00\x80F" + image[addr : addr + PAGE] + b" ")
    for addr in pages:
        words = addr // 2
        cmds.append(b"U" + bytes([words & 0xFF, words >> 8]) + b" ")
        cmds.append(b"t\x00\x80F ")
    return cmds + [b"Q "]


def test_an_stk500_session_is_garbage_every_modbus_beacon_ignores(tmp_path):
    require_build(HEX)
    for k, address in enumerate(ADDRESSES, 1):
        make_eeprom(
            tmp_path / f"ee{k}.bin",
            {"modbus_address": address, "baud": BOOT_BAUD // 100, "coding": "rupsook"},
        )
    image = read_hex(HEX).to_bytes()
    image = image[: (read_hex(HEX).end + PAGE - 1) // PAGE * PAGE]
    sim = Simulator(
        "beacon-sim",
        eeprom=tmp_path / "ee{n}.bin",
        count=len(ADDRESSES),
        ready_address=ADDRESSES[0],
    )
    try:
        with sim.open_bus(BOOT_BAUD) as bus:
            for address in ADDRESSES:
                bus.wait_answering(address, 10)
            bus.drain()
            session = stk500_session(image)
            heard = b""
            for i, cmd in enumerate(session):
                bus.send(cmd)
                # the command's own time on the wire, then the bootloader's answer / page write
                time.sleep(len(cmd) * 10 / BOOT_BAUD + 0.003)
                if i % 64 == 63:
                    heard += bus.drain()
            heard += bus.collect(timeout=0.5, quiet=0.1)
            assert sum(map(len, session)) > len(image) and heard == b"", heard[:64].hex()
            for address in ADDRESSES:
                assert bus.read_ir("fw_version", addr=address) == registers.FW_VERSION
                # they did hear it: frames with a bad CRC, counted, never answered
                assert bus.read_ir("bus_comm_error_count", addr=address) > 100
                assert bus.read_ir("bus_exception_count", addr=address) == 0
    finally:
        assert sim.stop() == 0
