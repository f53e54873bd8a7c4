"""Firmware updates over the installed RS-485 bus, on the real binaries.

beacon-avrsim runs each ATmega328P with our bootloader (firmware/boot, BOOTRST) and the stamped
beacon.hex in a flash file that survives a kill (--flash); with --count N the beacons share one
simulated bus (--rs485: a byte reaches the bus only while its MCU drives DE, and a UART set to
another bit rate than the host's receives nothing). ``ringdot flash --bus`` hands one addressed
beacon over and writes it with avrdude through the bootloader.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import serial
from ringdot import board, registers
from ringdot.device.app_image import check_image, stamp
from ringdot.device.bus_flash import probe_bootloader
from ringdot.device.intel_hex import parse_hex, read_hex
from ringdot.formats.trace import read_trace
from support.builds import BOOTLOADER, FAULTS_ELF, HEX, ROOT, require_build
from support.cli import PYTHON_BIN, ringdot_process
from support.modbus_frames import UNLOCK_KEY
from support.raw_bus import RawBus
from support.simulators import Simulator, make_eeprom
from support.traces import read_bus_log

pytestmark = pytest.mark.slow


def _flash_image(app: bytes) -> bytes:
    """The 32 KB flash of a programmed board: the application, erased flash, the bootloader."""
    flash = bytearray([0xFF]) * board.FLASH_BYTES
    flash[: len(app)] = app
    for addr, value in read_hex(BOOTLOADER).memory.items():
        flash[addr] = value
    return bytes(flash)


def _stamped_faults_app(tmp: Path) -> bytes:
    """An older application: beacon-faults.elf (another build of the same version), stamped."""
    raw = tmp / "faults.hex"
    subprocess.run(
        ["avr-objcopy", "-O", "ihex", "-R", ".eeprom", "-R", ".fuse", "-R", ".lock"]
        + ["-R", ".signature", str(FAULTS_ELF), str(raw)],
        check=True,
    )
    return stamp(read_hex(raw), registers.FW_VERSION).to_bytes()


class Bus:
    """``count`` beacons at addresses 1..count, their files in ``tmp`` (``NAME{k}``)."""

    def __init__(self, tmp: Path, count: int, old: dict[int, bytes] | None = None) -> None:
        require_build(BOOTLOADER, HEX, FAULTS_ELF)
        self.tmp, self.count = tmp, count
        new = read_hex(HEX).to_bytes()[: board.BOOT_START]
        for k in range(1, count + 1):
            make_eeprom(
                self.file("ee", k), {"modbus_address": k, "coding": "rupsook", "id": 40 + k}
            )
            self.file("flash", k).write_bytes(_flash_image((old or {}).get(k, new)))
        self.eeproms = {k: self.file("ee", k).read_bytes() for k in self.addresses}
        self.sim = Simulator(
            "beacon-avrsim",
            eeprom=self.name("ee"),
            trace=self.name("t", ".trace"),
            bus_log=self.name("bus", ".log"),
            count=count if count > 1 else None,
            quiet=False,
            extra=["--bootloader", BOOTLOADER, "--flash", self.name("flash"), "--rs485"],
            ready_address=count,
            ready_timeout=60,
        )

    @property
    def addresses(self) -> range:
        return range(1, self.count + 1)

    def file(self, stem: str, k: int, ext: str = ".bin") -> Path:
        return self.tmp / f"{stem}{k}{ext}"

    def name(self, stem: str, ext: str = ".bin") -> Path:
        """The simulator's file option: {n} per beacon on a bus, beacon 1's file alone."""
        return self.tmp / (f"{stem}{{n}}{ext}" if self.count > 1 else f"{stem}1{ext}")

    def flash(self, address: int, *extra: str, firmware: Path = HEX) -> subprocess.CompletedProcess:
        return ringdot_process(
            "flash",
            "--bus",
            self.sim.port,
            "--address",
            str(address),
            "--firmware",
            str(firmware),
            "--json",
            *extra,
            timeout=240,
        )

    def answering(self, address: int, timeout: float = 30.0) -> int:
        with RawBus(self.sim.port, 19200, alive=self.sim.alive) as bus:
            bus.wait_answering(address, timeout)
            return bus.read_ir("fw_version", addr=address)

    def tx_count(self, k: int) -> int:
        return sum(1 for _, kind, _ in read_bus_log(self.file("bus", k, ".log")) if kind == "tx")

    def config_unchanged(self) -> None:
        for k in self.addresses:
            assert self.file("ee", k).read_bytes() == self.eeproms[k], (
                f"beacon {k}'s EEPROM changed"
            )


def _holds_new_image(flash: bytes) -> bool:
    """The application and its trailer are beacon.hex's (pages the image does not cover keep what
    the old one left there: outside the CRC)."""
    image = read_hex(HEX)
    end = check_image(image).length
    return all(flash[a] == v for a, v in image.memory.items()) and end <= board.TRAILER_ADDR


def test_update_one_beacon_of_four_while_the_others_answer_and_transmit(tmp_path):
    bus = Bus(tmp_path, 4, old={2: _stamped_faults_app(tmp_path)})
    for k in bus.addresses:
        assert bus.answering(k) == registers.FW_VERSION
    flashes = {k: bus.file("flash", k).read_bytes() for k in bus.addresses}
    assert not _holds_new_image(flashes[2])
    time.sleep(0.5)
    tx_before = {k: bus.tx_count(k) for k in (1, 3, 4)}

    r = bus.flash(2)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["address"] == 2 and out["verified"] is True and out["recovered"] is False
    assert out["fw_version"] == f"{registers.FW_VERSION >> 8}.{registers.FW_VERSION & 0xFF}"
    time.sleep(1.0)
    # the others took the STK500 bytes for nothing they must answer: not one byte sent
    assert {k: bus.tx_count(k) for k in (1, 3, 4)} == tx_before
    for k in bus.addresses:
        assert bus.answering(k) == registers.FW_VERSION

    assert bus.sim.stop() == 0
    assert " 0 collisions" in bus.sim.stderr(), bus.sim.stderr()[-2000:]
    after = {k: bus.file("flash", k).read_bytes() for k in bus.addresses}
    assert _holds_new_image(after[2])
    assert after[2][board.BOOT_START :] == flashes[2][board.BOOT_START :]  # boot section kept
    assert all(after[k] == flashes[k] for k in (1, 3, 4))
    bus.config_unchanged()

    # LEDs: the others transmit without a break and never reset; beacon 2 was dark meanwhile
    for k in bus.addresses:
        trace = read_trace(bus.file("t", k, ".trace"))
        gap = float(np.max(np.diff(trace.t)))
        resets = [e for e in read_bus_log(bus.file("bus", k, ".log")) if e[1] == "reset"]
        if k == 2:
            assert len(resets) == 2 and gap > 2.0, (resets, gap)  # hand-over, new image
        else:
            assert not resets and gap < 0.1, (k, resets, gap)


def _flash_process(bus: Bus) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [str(PYTHON_BIN / "ringdot"), "flash", "--bus", bus.sim.port, "--address", "1"]
        + ["--firmware", str(HEX), "--json"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_rx(bus: Bus, at_least: int, timeout: float = 120.0) -> None:
    """Until the beacon has received ``at_least`` bootloader bytes (counted from its hand-over)."""
    log = bus.file("bus", 1, ".log")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        events = read_bus_log(log)
        resets = [i for i, e in enumerate(events) if e[1] == "reset"]
        if resets and sum(1 for e in events[resets[-1] :] if e[1] == "rx") >= at_least:
            return
        time.sleep(0.05)
    raise AssertionError(f"the update did not reach {at_least} bytes")


# bytes the bootloader has received when the power goes: after the hand-over (sync only), a third
# of the pages, every page and the trailer written (verifying)
CUT_POINTS = {"handed_over": 2, "writing": 11000, "verifying": 31500}


@pytest.mark.parametrize("point", list(CUT_POINTS))
def test_power_cut_during_an_update_then_retry(tmp_path, point):
    bus = Bus(tmp_path, 1, old={1: _stamped_faults_app(tmp_path)})
    proc = _flash_process(bus)
    try:
        _wait_rx(bus, CUT_POINTS[point])
        bus.sim.kill()
        proc.wait(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 2 and "Traceback" not in proc.stderr.read()
    bus.config_unchanged()

    bus.sim.ready_address = None
    bus.sim.restart()
    state = probe_bootloader(bus.sim.port, timeout=2.0)
    if point == "writing":
        # the trailer page went first: no startable image, the bootloader answers
        assert state is not None and state.image_status == 1 and state.handover_address == 0
    else:
        # before the first page the old image is intact; while verifying the new one is complete
        assert state is None
        assert bus.answering(1) == registers.FW_VERSION
    r = bus.flash(1)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["recovered"] is (point == "writing")
    assert bus.answering(1) == registers.FW_VERSION
    assert bus.sim.stop() == 0
    assert _holds_new_image(bus.file("flash", 1).read_bytes())
    bus.config_unchanged()


def _avrdude(port: str, hexfile: Path) -> subprocess.CompletedProcess[str]:
    """avrdude alone (no host checks), as the bootloader sees any STK500 programmer."""
    return subprocess.run(
        ["avrdude", "-c", "arduino", "-p", "m328p", "-P", port, "-b", str(board.BOOT_BAUD)]
        + ["-D", "-U", f"flash:w:{hexfile}:i"],
        capture_output=True,
        text=True,
        timeout=180,
    )


def _hand_over(bus: Bus) -> None:
    with RawBus(bus.sim.port, 19200) as raw:
        raw.write_hr("unlock", UNLOCK_KEY)
        raw.write_hr("command", registers.COMMANDS["reboot_to_bootloader"])
    state = probe_bootloader(bus.sim.port)
    assert state is not None and state.handover_address == 1 and state.image_status == 0


def test_bootloader_refuses_a_corrupted_foreign_or_oversized_image(tmp_path):
    bus = Bus(tmp_path, 1)
    good = read_hex(HEX)
    corrupted = parse_hex(good.to_hex_text(), "corrupted.hex")
    corrupted.memory[0x100] ^= 0x01  # a valid HEX file (records re-made), a wrong CRC
    bad_crc = tmp_path / "corrupted.hex"
    bad_crc.write_text(corrupted.to_hex_text())
    raw_app = parse_hex(good.to_hex_text(), "foreign.hex")
    for a in range(board.TRAILER_ADDR, board.TRAILER_ADDR + board.TRAILER_BYTES):
        del raw_app.memory[a]
    into_boot = parse_hex(good.to_hex_text(), "into_boot.hex")
    into_boot.memory[board.BOOT_START + 0x40] = 0x00  # one byte in the boot section
    (tmp_path / "into_boot.hex").write_text(into_boot.to_hex_text())
    foreign = tmp_path / "foreign.hex"
    foreign.write_text(
        stamp(raw_app, registers.FW_VERSION, variant=board.VARIANT_ID + 7).to_hex_text()
    )

    # the host refuses all three before anything is sent
    for path, words in (
        (bad_crc, "CRC mismatch"),
        (foreign, "board variant"),
        (tmp_path / "into_boot.hex", "boot section"),
    ):
        r = bus.flash(1, firmware=path)
        assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert bus.answering(1) == registers.FW_VERSION

    # written anyway: a page into the boot section is refused (STK_FAILED, its code stays); avrdude
    # alone writes the others, and the bootloader does not start a corrupted or foreign image but
    # stays answering
    _hand_over(bus)
    boot_section = bus.file("flash", 1).read_bytes()[board.BOOT_START :]
    with serial.Serial(bus.sim.port, board.BOOT_BAUD, timeout=1.0) as s:
        word = board.BOOT_START // 2
        for cmd, reply in (
            (b"U" + bytes([word & 0xFF, word >> 8]) + b" ", b"\x14\x10"),
            (b"d\x00\x80F" + bytes(128) + b" ", b"\x14\x11"),
        ):
            s.write(cmd)
            assert s.read(2) == reply
    time.sleep(0.2)
    assert bus.file("flash", 1).read_bytes()[board.BOOT_START :] == boot_section
    for path, status in ((bad_crc, 4), (foreign, 3)):
        r = _avrdude(bus.sim.port, path)
        assert r.returncode == 0, r.stderr[-1000:]
        time.sleep(0.5)
        state = probe_bootloader(bus.sim.port)
        assert state is not None and state.image_status == status, state
        with RawBus(bus.sim.port, 19200) as raw:
            assert raw.expect_silence(b"\x01\x04\x00\x00\x00\x01\x31\xca") == b""

    r = bus.flash(1)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["recovered"] is True
    assert bus.answering(1) == registers.FW_VERSION
    assert bus.sim.stop() == 0
    bus.config_unchanged()


def test_flash_ram_and_boot_section_budgets(capsys):
    """The build's budgets, measured: bootloader in its section without RAM variables, application
    below its trailer, the stamped image covering exactly the application."""
    require_build(BOOTLOADER, HEX)
    elf = BOOTLOADER.with_suffix(".elf")
    sizes = {}
    for path in (elf, ROOT / "firmware/build/avr/beacon.elf"):
        out = subprocess.run(["avr-size", "-A", str(path)], capture_output=True, text=True).stdout
        sizes[path.stem] = {
            p[0]: int(p[1])
            for p in (ln.split() for ln in out.splitlines())
            if len(p) >= 2 and p[1].isdigit()
        }
    boot, app = sizes["bootloader"], sizes["beacon"]
    assert boot[".text"] <= board.BOOTLOADER_BYTES
    assert boot.get(".data", 0) == 0 and boot.get(".bss", 0) == 0
    image = read_hex(HEX)
    code = app[".text"] + app[".data"]
    assert image.end == board.TRAILER_ADDR + board.TRAILER_BYTES == board.BOOT_START
    assert code <= board.APP_FLASH_LIMIT
    ram = app[".data"] + app.get(".bss", 0) + app.get(".noinit", 0)
    assert ram < board.RAM_BYTES
    with capsys.disabled():
        print(
            f"\nbudgets: bootloader {boot['.text']}/{board.BOOTLOADER_BYTES} B boot section, "
            f"application {code}/{board.APP_FLASH_LIMIT} B flash "
            f"({board.APP_FLASH_LIMIT - code} B free), static RAM {ram}/{board.RAM_BYTES} B",
            file=sys.stderr,
        )
