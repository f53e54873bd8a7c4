"""The host's Modbus RTU framing: CRC-16/MODBUS check value and frame layout."""

from __future__ import annotations

from ringdot.device.modbus_rtu import crc16, crc_ok, frame


def test_crc16_check_value():
    assert crc16(b"123456789") == 0x4B37  # the catalogued check value of CRC-16/MODBUS


def test_frame_appends_crc_low_byte_first():
    # read holding register 0 at address 1: the frame every Modbus tutorial prints
    assert frame(1, bytes([0x03, 0x00, 0x00, 0x00, 0x01])).hex() == "010300000001840a"
    assert crc_ok(frame(7, b"\x41\x01"))
    assert not crc_ok(frame(7, b"\x41\x01")[:-1] + b"\x00")
    assert not crc_ok(b"\x01")
