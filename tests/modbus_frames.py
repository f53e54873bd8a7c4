"""Raw Modbus RTU frames and a simulator harness for the commissioning system tests.

Only the tests use this module: it builds request frames byte by byte (so the tests see the exact wire
bytes), reads responses from a pty, and starts ``beacon-sim`` / ``beacon-avrsim`` with the shared
command shape of DESIGN.md (``--uart-pty`` prints ``pty: /dev/pts/N`` first).
"""

from __future__ import annotations

import os
import select
import signal
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import serial
from ringdot import registers

ROOT = Path(__file__).resolve().parents[1]
SIMULATORS = {
    "beacon-sim": ROOT / "firmware/build/host/beacon-sim",
    "beacon-avrsim": ROOT / "firmware/build/sim/beacon-avrsim",
}
UNLOCK_KEY = registers.UNLOCK_KEY
HR = {name: r.address for name, r in registers.HOLDING.items()}
IR = {name: r.address for name, r in registers.INPUT.items()}


def crc16(data: bytes) -> int:
    """CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF)."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def frame(*parts: int | bytes) -> bytes:
    """Address, PDU bytes (ints are single bytes) and the CRC, low byte first."""
    body = b"".join(bytes([p]) if isinstance(p, int) else p for p in parts)
    c = crc16(body)
    return body + bytes([c & 0xFF, c >> 8])


def u16(v: int) -> bytes:
    return struct.pack(">H", v)


def read_req(addr: int, fc: int, start: int, qty: int) -> bytes:
    return frame(addr, fc, u16(start), u16(qty))


def write_single(addr: int, reg: int, value: int) -> bytes:
    return frame(addr, 6, u16(reg), u16(value))


def write_multiple(addr: int, start: int, values: list[int]) -> bytes:
    data = b"".join(u16(v) for v in values)
    return frame(addr, 16, u16(start), u16(len(values)), len(data), data)


def exception_frame(addr: int, fc: int, code: int) -> bytes:
    return frame(addr, fc | 0x80, code)


@dataclass
class Sim:
    """A running simulator with its pty opened as a serial port (19200 Bd, see start_sim)."""

    kind: str
    proc: subprocess.Popen
    pty: str
    port: serial.Serial
    eeprom: Path
    extra: list[str] = field(default_factory=list)

    def close(self) -> None:
        self.port.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    # ---- raw transactions ----
    def drain(self) -> bytes:
        """Whatever arrives within 20 ms."""
        out = b""
        while True:
            r, _, _ = select.select([self.port.fileno()], [], [], 0.02)
            if not r:
                return out
            try:
                chunk = os.read(self.port.fileno(), 4096)
            except OSError:
                return out
            if not chunk:
                return out
            out += chunk

    def send(self, data: bytes) -> None:
        """One write, so the simulator sees the bytes back to back (no gap inside the frame)."""
        self.port.write(data)
        self.port.flush()

    def transact(self, data: bytes, timeout: float = 2.0, quiet: float = 0.15) -> bytes:
        """Send a frame and collect the reply: complete as soon as the reply's own length is in
        (see `reply_length`), else at `quiet` s of silence after the first byte; b"" after
        `timeout` s without any byte."""
        self.drain()
        self.send(data)
        return self.collect(timeout, quiet, request=data)

    def collect(self, timeout: float = 2.0, quiet: float = 0.15, request: bytes = b"") -> bytes:
        """Bytes until the reply is complete (with `request`), `quiet` s of silence after a byte,
        `timeout` s without any, or the simulator's end (power cut)."""
        out = b""
        deadline = time.monotonic() + timeout
        fd = self.port.fileno()
        while True:
            want = reply_length(request, out) if request else None
            if want is not None and len(out) >= want:
                return out
            wait = deadline - time.monotonic()
            if wait <= 0:
                return out
            r, _, _ = select.select([fd], [], [], min(wait, 0.05))
            if not r:
                if self.proc.poll() is not None:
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
        """Send and return whatever came back within `wait` s (the tests expect b"")."""
        self.drain()
        self.send(data)
        return self.collect(timeout=wait, quiet=0.05)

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


def reply_length(request: bytes, got: bytes) -> int | None:
    """Length of the reply that starts with `got` to `request`, once the header tells it; None when
    it cannot be known yet (then the caller waits for silence)."""
    if len(got) < 3:
        return None
    fc = got[1]
    if fc & 0x80:
        return 5
    if fc in (3, 4, 0x11):
        return 5 + got[2]
    if fc in (6, 16):
        return 8
    if fc == 8:
        return len(request) if len(request) >= 4 and request[2:4] == b"\0\0" else 8
    return None


def check_reply(r: bytes, addr: int, fc: int) -> None:
    assert len(r) >= 5, f"no or short reply: {r.hex()}"
    assert crc16(r) == 0, f"bad CRC in reply {r.hex()}"
    assert r[0] == addr and r[1] == fc, f"unexpected reply {r.hex()}"


def simulator(kind: str) -> Path:
    """The simulator binary; fails (not skips) when it is not built: `make -C firmware all`."""
    exe = SIMULATORS[kind]
    if not exe.exists():
        pytest.fail(f"{exe.relative_to(ROOT)} is not built (run: make -C firmware all)")
    return exe


def start_sim(
    kind: str,
    eeprom: Path,
    extra: list[str] | None = None,
    baud: int = 19200,
    parity: str = serial.PARITY_NONE,
) -> Sim:
    """Start `kind` with --uart-pty and --eeprom, open its pty.

    The host side of a pty is opened without parity: a pty carries bytes, not characters, and
    Linux refuses PARENB on it (a second open at 8E1 fails with EINVAL). The beacon's own UART is
    still set to its configured format (factory 8E1); the simulators do not model parity."""
    args = [str(simulator(kind)), "--uart-pty", "--eeprom", str(eeprom), *(extra or [])]
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT
    )
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if not line.startswith("pty: "):
        proc.kill()
        err = proc.stderr.read() if proc.stderr else ""
        raise AssertionError(f"{kind}: expected 'pty: ...' first, got {line!r}; stderr: {err}")
    pty = line.split(": ", 1)[1]
    port = serial.Serial(pty, baud, parity=parity, timeout=0.5)
    sim = Sim(kind, proc, pty, port, eeprom, list(extra or []))
    return sim


def wait_ready(sim: Sim, addr: int = 1, timeout: float = 10.0) -> int:
    """Poll fw_version until the beacon answers (boot, optiboot, reset-on-open); returns the
    number of requests sent."""
    deadline = time.monotonic() + timeout
    req = read_req(addr, 4, IR["fw_version"], 1)
    n = 0
    while time.monotonic() < deadline:
        n += 1
        r = sim.transact(req, timeout=0.5)
        if len(r) == 7 and crc16(r) == 0:
            return n
    raise AssertionError(f"{sim.kind}: no answer at address {addr} within {timeout} s")
