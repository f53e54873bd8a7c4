"""Raw Modbus transactions on a simulator's pty: write frames byte for byte, collect replies by their own
length or by silence. The host side of a pty is opened without parity: a pty carries bytes, and Linux
refuses PARENB on it (the simulated UART still frames bytes as the firmware configured it)."""

from __future__ import annotations

import os
import select
import struct
import time
from collections.abc import Callable

import serial
from ringdot import registers

from support.modbus_frames import (
    check_reply,
    crc16,
    read_req,
    reply_length,
    write_multiple,
    write_single,
)


class RawBus:
    """The pty ``port`` opened as a serial port; ``alive`` tells whether the simulator still runs (a
    collect stops waiting when it has gone, e.g. after a power cut)."""

    def __init__(
        self, port: str, baud: int = 19200, alive: Callable[[], bool] = lambda: True
    ) -> None:
        self.pty = port
        self.alive = alive
        self.serial = serial.Serial(port, baud, parity=serial.PARITY_NONE, timeout=0.5)

    def close(self) -> None:
        self.serial.close()

    def __enter__(self) -> RawBus:  # noqa: PYI034
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- raw transactions ----
    def drain(self) -> bytes:
        """Whatever arrives within 20 ms."""
        out = b""
        while True:
            r, _, _ = select.select([self.serial.fileno()], [], [], 0.02)
            if not r:
                return out
            try:
                chunk = os.read(self.serial.fileno(), 4096)
            except OSError:
                return out
            if not chunk:
                return out
            out += chunk

    def send(self, data: bytes) -> None:
        """One write, so the simulator sees the bytes back to back (no gap inside the frame)."""
        self.serial.write(data)
        self.serial.flush()

    def transact(self, data: bytes, timeout: float = 2.0, quiet: float = 0.15) -> bytes:
        """Send a frame and collect the reply: complete as soon as the reply's own length is in
        (see ``reply_length``), else at ``quiet`` s of silence after the first byte; b"" after
        ``timeout`` s without any byte."""
        self.drain()
        self.send(data)
        return self.collect(timeout, quiet, request=data)

    def collect(self, timeout: float = 2.0, quiet: float = 0.15, request: bytes = b"") -> bytes:
        """Bytes until the reply is complete (with ``request``), ``quiet`` s of silence after a byte,
        ``timeout`` s without any, or the simulator's end (power cut)."""
        out = b""
        deadline = time.monotonic() + timeout
        fd = self.serial.fileno()
        while True:
            want = reply_length(request, out) if request else None
            if want is not None and len(out) >= want:
                return out
            wait = deadline - time.monotonic()
            if wait <= 0:
                return out
            r, _, _ = select.select([fd], [], [], min(wait, 0.05))
            if not r:
                if not self.alive():
                    return out
                continue
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # EIO: the simulator closed the pty
                return out
            if not chunk:  # end of file: the simulator is gone
                return out
            out += chunk
            deadline = time.monotonic() + quiet

    def expect_silence(self, data: bytes, wait: float = 0.3) -> bytes:
        """Send and return whatever came back within ``wait`` s (the tests expect b"")."""
        self.drain()
        self.send(data)
        return self.collect(timeout=wait, quiet=0.05)

    def wait_answering(self, addr: int = 1, timeout: float = 10.0) -> int:
        """Poll fw_version (FC 04) until beacon ``addr`` answers with a valid frame, within a deadline;
        returns the number of requests sent."""
        deadline = time.monotonic() + timeout
        req = read_req(addr, 4, registers.INPUT["fw_version"].address, 1)
        n = 0
        while time.monotonic() < deadline:
            if not self.alive():
                raise AssertionError(f"{self.pty}: the simulator exited before it answered")
            n += 1
            r = self.transact(req, timeout=0.5)
            if len(r) == 7 and crc16(r) == 0:
                return n
        raise AssertionError(f"{self.pty}: no answer at address {addr} within {timeout} s")

    # ---- register helpers on raw frames ----
    def read_regs(self, fc: int, start: int, qty: int, addr: int = 1) -> list[int]:
        r = self.transact(read_req(addr, fc, start, qty))
        check_reply(r, addr, fc)
        return [struct.unpack(">H", r[3 + 2 * i : 5 + 2 * i])[0] for i in range(qty)]

    def read_hr(self, name: str, addr: int = 1) -> int:
        reg = registers.HOLDING[name]
        return reg.from_words(self.read_regs(3, reg.address, reg.count, addr))

    def read_ir(self, name: str, addr: int = 1) -> int:
        reg = registers.INPUT[name]
        return reg.from_words(self.read_regs(4, reg.address, reg.count, addr))

    def write_hr(self, name: str, value: int, addr: int = 1) -> bytes:
        """Write one named holding register (FC 06, or FC 16 for a multi-register value)."""
        reg = registers.HOLDING[name]
        if reg.count == 1:
            req = write_single(addr, reg.address, value)
        else:
            req = write_multiple(addr, reg.address, reg.to_words(value))
        return self.transact(req) if addr != 0 else self.expect_silence(req)
