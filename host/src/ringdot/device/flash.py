"""Flashing a beacon through its serial bootloader (STK500v1: firmware/boot, or optiboot) with
avrdude.

The firmware file is parsed and validated first (:mod:`ringdot.device.intel_hex`, and its image
trailer by :mod:`ringdot.device.app_image`: CRC, board variant, fits below the boot section);
avrdude then gets a freshly written copy of the validated image, so what was checked is what is
written. avrdude
writes and verifies (``-c arduino -p m328p``); its progress bars ('#' per 2 %) drive ours, and its
error messages are turned into one-line :class:`DeviceError` messages that say what to do.
"""

from __future__ import annotations

import os
import re
import select
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ringdot import board
from ringdot.device.app_image import check_image
from ringdot.device.intel_hex import HexImage, read_hex
from ringdot.errors import DeviceError

DEFAULT_PART = board.AVRDUDE_PART


@dataclass(frozen=True)
class FlashResult:
    """What a successful flashing run did."""

    port: str
    firmware: str
    bytes_written: int
    verified: bool
    signature: str | None
    seconds: float

    def as_dict(self) -> dict[str, object]:
        return {
            "port": self.port,
            "firmware": self.firmware,
            "bytes": self.bytes_written,
            "verified": self.verified,
            "signature": self.signature,
            "seconds": round(self.seconds, 3),
        }


# avrdude message -> what the user reads (first match wins)
_ERRORS: list[tuple[re.Pattern[str], str]] = [
    (
        re.compile(
            r"can(?:no|')t open (?:port|device)|No such file or directory|Permission denied", re.I
        ),
        "{port}: cannot open the serial port (unplugged, wrong name, or no permission)",
    ),
    (
        re.compile(
            r"not in sync|programmer is not responding|stk500_recv\(\): .*not responding", re.I
        ),
        "{port}: no sync with the bootloader (board not reset into optiboot, wrong port, or wrong "
        "--baud; optiboot on ATmega328P uses 115200)",
    ),
    (
        re.compile(
            r"[Ee]xpected signature for .* is ([0-9A-F ]+)|signature.*(?:mismatch|invalid)",
            re.I,
        ),
        "{port}: wrong device signature{signature}: not an ATmega328P (check the board / --part)",
    ),
    (
        re.compile(r"verification (?:error|mismatch)|mismatch at byte|verification error", re.I),
        "{port}: verify mismatch after writing{detail}: flash not written correctly; try again",
    ),
]
# avrdude got an answer from the bootloader (printed right after the sync)
_SYNCED = re.compile(r"AVR device initialized|[Dd]evice signature =|Reading \||Writing \|")
SYNC_TIMEOUT_S = 2.0  # optiboot itself gives up 1 s after a reset
STALL_TIMEOUT_S = 10.0  # avrdude prints a '#' every 2 %; silence this long: the board is gone
_SIGNATURE = re.compile(r"[Dd]evice signature = (0x[0-9a-fA-F]+)")
_MISMATCH = re.compile(r"first mismatch at byte (0x[0-9a-fA-F]+)")
_BYTES = re.compile(r"(\d+) bytes of flash (?:written|verified)")


def find_avrdude(explicit: str | None = None) -> str:
    """Path of the avrdude program, or a DeviceError saying how to get it."""
    exe = explicit or shutil.which("avrdude")
    if not exe or not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
        raise DeviceError(
            f"avrdude not found{f' at {explicit}' if explicit else ''} "
            "(install it: sudo apt-get install avrdude)"
        )
    return exe


def load_firmware(path: str | Path) -> HexImage:
    """Parse and validate a stamped firmware hex file: one the bootloader will start (raises
    FormatError before anything is written)."""
    image = read_hex(path)
    check_image(image)
    return image


def _explain(output: str, port: str) -> str:
    sig = _SIGNATURE.search(output)
    mism = _MISMATCH.search(output)
    for pattern, text in _ERRORS:
        if pattern.search(output):
            return text.format(
                port=port,
                signature=f" {sig.group(1)}" if sig else "",
                detail=f" (first mismatch at byte {mism.group(1)})" if mism else "",
            )
    lines = [ln.strip() for ln in output.splitlines() if "error" in ln.lower()]
    last = lines[-1] if lines else (output.strip().splitlines() or ["no output"])[-1]
    return f"{port}: avrdude failed: {last}"


def flash_firmware(
    port: str,
    firmware: str | Path,
    baud: int = 115200,
    *,
    part: str = DEFAULT_PART,
    avrdude: str | None = None,
    on_progress: Callable[[str, int], None] | None = None,
    timeout_s: float = 120.0,
    sync_timeout_s: float = SYNC_TIMEOUT_S,
) -> FlashResult:
    """Validate ``firmware`` and write + verify it through the bootloader on ``port``.

    ``on_progress(phase, percent)`` is called as avrdude reports progress (phase ``write`` or
    ``verify``). A bootloader that has not answered within ``sync_timeout_s`` is "no sync" (avrdude
    alone would retry for a minute). Raises FormatError for a bad file, DeviceError for everything
    avrdude reports.
    """
    image = load_firmware(firmware)
    exe = find_avrdude(avrdude)
    if not port.startswith(("net:", "usb")) and not os.path.exists(port):
        raise DeviceError(f"{port}: no such serial port (is the board plugged in?)")
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="ringdot-flash-") as tmp:
        checked = Path(tmp) / "firmware.hex"
        checked.write_text(image.to_hex_text())
        cmd = [
            exe,
            "-c",
            "arduino",
            "-p",
            part,
            "-P",
            port,
            "-b",
            str(int(baud)),
            "-x",
            "attempts=1",  # one sync attempt; the watchdog below bounds its wait
            "-U",
            f"flash:w:{checked}:i",
        ]
        output = _run_with_progress(cmd, on_progress, timeout_s, sync_timeout_s, port)
    code, text = output
    if code is None:
        raise DeviceError(
            f"{port}: no sync with the bootloader within {sync_timeout_s:g} s (board not reset "
            "into optiboot, wrong port, or wrong --baud; optiboot on ATmega328P uses 115200)"
        )
    if code != 0:
        raise DeviceError(_explain(text, port))
    sig = _SIGNATURE.search(text)
    written = [int(m) for m in _BYTES.findall(text)]
    return FlashResult(
        port=port,
        firmware=str(firmware),
        bytes_written=written[0] if written else image.size,
        verified="bytes of flash verified" in text,
        signature=sig.group(1) if sig else None,
        seconds=time.monotonic() - t0,
    )


def _run_with_progress(
    cmd: list[str],
    on_progress: Callable[[str, int], None] | None,
    timeout_s: float,
    sync_timeout_s: float,
    port: str,
) -> tuple[int | None, str]:
    """Run avrdude, following its '#' progress bars; returns (exit status, all output), with
    status None when avrdude was stopped because the bootloader gave no sync in time. A board
    that stops answering part way (power cut, unplugged adapter) stops avrdude at once instead of
    after its own minute of retries."""
    try:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
        )
    except OSError as exc:
        raise DeviceError(f"cannot run avrdude: {exc.strerror or exc}") from None
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    out = bytearray()
    phase: str | None = None
    hashes = 0
    start = last_output = time.monotonic()
    deadline = start + timeout_s
    synced = False
    while True:
        if not synced and time.monotonic() - start > sync_timeout_s:
            proc.kill()
            proc.wait()
            return None, out.decode(errors="replace")
        left = deadline - time.monotonic()
        if left <= 0:
            proc.kill()
            proc.wait()
            raise DeviceError(
                f"avrdude did not finish within {timeout_s:.0f} s (board stopped answering?)"
            )
        ready, _, _ = select.select([fd], [], [], min(left, 0.1))
        stalled = not ready and time.monotonic() - last_output > STALL_TIMEOUT_S
        gone = not port.startswith(("net:", "usb")) and not os.path.exists(port)
        if synced and (stalled or gone):
            proc.kill()
            proc.wait()
            raise DeviceError(
                f"{port}: the bootloader stopped answering part way ("
                + ("the port went away" if gone else f"no progress for {STALL_TIMEOUT_S:g} s")
                + "): power cut or cable? Flash again: the bootloader keeps waiting"
            )
        if not ready:
            continue
        last_output = time.monotonic()
        chunk = os.read(fd, 256)
        if not chunk:
            break
        if not synced:
            synced = bool(_SYNCED.search((out + chunk).decode(errors="replace")))
        for byte in chunk:
            ch = bytes([byte])
            out += ch
            if ch == b"|" and phase is None:
                tail = out[-12:].decode(errors="replace")
                if "Writing" in tail:
                    phase, hashes = "write", 0
                elif "Reading" in tail:
                    phase, hashes = "verify", 0
            elif ch == b"#" and phase is not None:
                hashes += 1
                if on_progress:
                    on_progress(phase, min(100, 2 * hashes))
            elif ch == b"|" and phase is not None:
                phase = None
    code = proc.wait()
    return code, out.decode(errors="replace")
