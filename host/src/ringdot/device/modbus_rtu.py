"""Modbus RTU framing shared by everything that writes raw frames to a beacon bus.

pymodbus frames the ordinary requests; the FC 65 serial-number operations
(:mod:`ringdot.device.serial_ops`) and FC 08 "restart communications" (which a listen-only
beacon never answers) write their frames to the port themselves and need the same CRC.
"""

from __future__ import annotations

import struct

#: Modbus exception codes (Modbus application protocol v1.1b3 §7)
EXCEPTION_NAMES = {
    1: "illegal function",
    2: "illegal data address",
    3: "illegal data value",
    4: "server device failure",
    5: "acknowledge",
    6: "server device busy",
}


def crc16(data: bytes) -> int:
    """CRC-16/MODBUS (reflected polynomial 0xA001, initial value 0xFFFF; Modbus over serial line
    v1.02 §6.2.2)."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def frame(address: int, pdu: bytes) -> bytes:
    """An RTU frame: address, PDU, then the CRC low byte first."""
    body = bytes([address]) + pdu
    return body + struct.pack("<H", crc16(body))


def crc_ok(data: bytes) -> bool:
    """True when the last two bytes of ``data`` are the CRC of the rest."""
    return len(data) >= 3 and crc16(data[:-2]) == struct.unpack("<H", data[-2:])[0]
