"""Firmware updates over the installed RS-485 bus: one addressed beacon at a time.

The beacon is unlocked with its credentials and told ``command = reboot_to_bootloader`` (addressed,
never broadcast); its bootloader (firmware/boot) then answers STK500v1 at
:data:`ringdot.board.BOOT_BAUD` while every other beacon keeps running its application (they take
the STK500 bytes for Modbus frames with a bad CRC and stay silent). avrdude writes and verifies the
image (:func:`ringdot.device.flash.flash_firmware`); the bootloader checks the image trailer and
starts the new application, which must answer on Modbus with the trailer's firmware version.

A beacon that does not answer on Modbus but whose bootloader does (an update cut short: no valid
image) is flashed again without the hand-over. Our own GET_PARAMETER numbers tell the bootloader's
state: 0x90 the image check (0 startable), 0x91 the Modbus address handed over (0: none).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import serial

from ringdot import board
from ringdot.device.app_image import Trailer, check_image
from ringdot.device.flash import FlashResult, flash_firmware, load_firmware
from ringdot.device.modbus_client import BeaconClient, BeaconTimeout
from ringdot.errors import DeviceError

# STK500v1 bytes (Atmel AVR061)
_SYNC, _EOP, _INSYNC, _OK = b"0", b" ", 0x14, 0x10
PARM_IMAGE_STATUS, PARM_HANDOVER_ADDR = 0x90, 0x91
IMAGE_STATUS_TEXT = {
    0: "startable",
    1: "no image (no trailer: erased or cut short)",
    2: "image longer than the application area",
    3: "image for another board variant",
    4: "image CRC mismatch (corrupted)",
}
HANDOVER_WAIT_S = 3.0  # the bootloader answers ~0.2 s after the command


@dataclass(frozen=True)
class BootloaderState:
    """What a bootloader on the bus reports about itself."""

    image_status: int
    handover_address: int

    @property
    def image_text(self) -> str:
        return IMAGE_STATUS_TEXT.get(self.image_status, f"image status {self.image_status}")


@dataclass(frozen=True)
class BusFlashResult:
    """One beacon updated over the bus."""

    address: int
    flash: FlashResult
    version: str  # what the beacon reports after the update (= the image trailer's)
    recovered: bool  # the beacon was found in its bootloader (a cut update), not handed over
    seconds: float

    def as_dict(self) -> dict[str, object]:
        out = self.flash.as_dict()
        out.update(
            address=self.address,
            fw_version=self.version,
            recovered=self.recovered,
            seconds=round(self.seconds, 3),
        )
        return out


def _transact(port: serial.Serial, command: bytes, reply_len: int) -> bytes | None:
    """One STK500v1 command; the reply's payload, or None without INSYNC ... OK."""
    port.reset_input_buffer()
    port.write(command + _EOP)
    reply = port.read(reply_len + 2)
    if len(reply) != reply_len + 2 or reply[0] != _INSYNC or reply[-1] != _OK:
        return None
    return reply[1:-1]


def probe_bootloader(
    port: str, baud: int = board.BOOT_BAUD, timeout: float = HANDOVER_WAIT_S
) -> BootloaderState | None:
    """The state of the bootloader answering on ``port`` within ``timeout``, or None. The bytes
    are harmless to the applications on the bus (too short for a Modbus frame)."""
    deadline = time.monotonic() + timeout
    try:
        with serial.Serial(port, baud, timeout=0.25) as s:
            while _transact(s, _SYNC, 0) is None:
                if time.monotonic() > deadline:
                    return None
            status = _transact(s, bytes([ord("A"), PARM_IMAGE_STATUS]), 1)
            addr = _transact(s, bytes([ord("A"), PARM_HANDOVER_ADDR]), 1)
    except serial.SerialException as exc:
        raise DeviceError(f"{port}: cannot open the bus ({exc})") from None
    if status is None or addr is None:
        return None
    return BootloaderState(image_status=status[0], handover_address=addr[0])


def hand_over(client: BeaconClient) -> None:
    """Unlock the beacon ``client.address`` and hand the bus to its bootloader."""
    client.unlock()
    try:
        client.command("reboot_to_bootloader")
    except BeaconTimeout:
        pass  # the answer is sent before the reset; a lost answer is no reason to stop


def wait_application(client: BeaconClient, expect: Trailer, wait_s: float, port: str) -> str:
    """Wait until the beacon answers on Modbus again; its fw_version text. Raises when it does not
    come back (with the bootloader's reason when it stayed there) or reports another version."""
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if client.probe():
            break
        time.sleep(0.1)
    else:
        state = probe_bootloader(port, timeout=1.0)
        if state is not None:
            raise DeviceError(
                f"beacon {client.address}: flashed, but its bootloader did not start it: "
                f"{state.image_text}; it waits in the bootloader (flash it again)"
            )
        raise DeviceError(
            f"beacon {client.address}: flashed, but it did not answer on Modbus within {wait_s:g} s"
        )
    version = client.read_raw("fw_version")
    text = f"{version >> 8}.{version & 0xFF}"
    if version != expect.version:
        raise DeviceError(
            f"beacon {client.address}: reports firmware {text} after the update, the image is "
            f"{expect.version_text}"
        )
    return text


def flash_over_bus(
    port: str,
    address: int,
    firmware: str | Path,
    *,
    baud: int = 19200,
    parity: str = "E",
    site_key: bytes | None = None,
    avrdude: str | None = None,
    on_progress: Callable[[str, int], None] | None = None,
    boot_wait_s: float = 15.0,
    timeout_s: float = 0.3,
) -> BusFlashResult:
    """Update beacon ``address`` on the bus ``port`` with ``firmware`` (a stamped hex: checked
    before anything is sent). ``baud``/``parity`` are the bus's Modbus settings."""
    t0 = time.monotonic()
    trailer = check_image(load_firmware(firmware))
    with BeaconClient(
        port, baud=baud, parity=parity, address=address, timeout=timeout_s, site_key=site_key
    ) as client:
        # twice: a beacon found in its bootloader's idle window may restart its application
        # between the two probes; the second round then hands it over normally
        for _ in range(2):
            recovered = not client.probe()
            if not recovered:
                hand_over(client)
            client.close()
            state = probe_bootloader(port)
            if state is not None:
                break
            client.open()
        else:
            raise DeviceError(
                f"beacon {address}: "
                + (
                    "no bootloader answered after reboot_to_bootloader"
                    if not recovered
                    else "does not answer on Modbus, and no bootloader answers"
                )
            )
        if not recovered and state.handover_address != address:
            raise DeviceError(
                f"beacon {address}: the bootloader answering was handed over for address "
                f"{state.handover_address}; not flashing"
            )
        result = flash_firmware(
            port, firmware, board.BOOT_BAUD, avrdude=avrdude, on_progress=on_progress
        )
        client.open()
        version = wait_application(client, trailer, boot_wait_s, port)
    return BusFlashResult(
        address=address,
        flash=result,
        version=version,
        recovered=recovered,
        seconds=time.monotonic() - t0,
    )
