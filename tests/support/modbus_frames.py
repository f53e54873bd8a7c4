"""Modbus RTU request frames built byte by byte, so the tests state the exact wire bytes (SPEC.md §8)
independently of the firmware and of the host client (pymodbus). The CRC-16 is the host's one
(:func:`ringdot.device.modbus_rtu.crc16`, pinned to the catalogued check value by its own test).
"""

from __future__ import annotations

import struct

from ringdot import registers
from ringdot.device.modbus_rtu import crc16  # over a whole frame it gives 0

UNLOCK_KEY = registers.UNLOCK_KEY
HR = {name: r.address for name, r in registers.HOLDING.items()}
IR = {name: r.address for name, r in registers.INPUT.items()}


def with_crc(body: bytes) -> bytes:
    """``body`` followed by its CRC, low byte first."""
    c = crc16(body)
    return body + bytes([c & 0xFF, c >> 8])


def frame(*parts: int | bytes) -> bytes:
    """Address, PDU bytes (ints are single bytes) and the CRC."""
    return with_crc(b"".join(bytes([p]) if isinstance(p, int) else p for p in parts))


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


def hexs(data: bytes) -> str:
    """Bytes as a beacon-sim ``--bus-script`` line writes them."""
    return " ".join(f"{x:02x}" for x in data)


def reply_length(request: bytes, got: bytes) -> int | None:
    """Length of the reply that starts with ``got`` to ``request``, once its header tells it; None when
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
