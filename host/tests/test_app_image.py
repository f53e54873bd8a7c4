"""The application image trailer: stamped by the build, checked by ``ringdot flash`` and (the same
rules) by the bootloader before it starts an image (firmware/boot/image_trailer.h)."""

from __future__ import annotations

import re
import struct

import pytest
from ringdot import board
from ringdot.device.app_image import MAGIC, check_image, crc16_modbus, main, stamp
from ringdot.device.intel_hex import HexImage, read_hex
from ringdot.errors import FormatError
from support.builds import HEX, ROOT, require_build
from support.modbus_frames import crc16


def _app(n: int = 300) -> HexImage:
    return HexImage("app.hex", {a: (a * 7) & 0xFF for a in range(n)})


def test_crc_is_modbus_crc16():
    assert crc16_modbus(b"123456789") == 0x4B37 == crc16(b"123456789")


def test_stamp_then_check_round_trip():
    image = stamp(_app(), 0x0102)
    t = check_image(image)
    assert (t.length, t.version, t.variant, t.version_text) == (
        300,
        0x0102,
        board.VARIANT_ID,
        "1.2",
    )
    raw = bytes(image.memory[board.TRAILER_ADDR + i] for i in range(16))
    magic, length, version, variant, r0, r1, crc = struct.unpack("<IHHHHHH", raw)
    assert raw[:4] == b"RDAP" and magic == MAGIC and (r0, r1) == (0, 0)
    flat = image.to_bytes()
    assert crc == crc16_modbus(raw[:14], crc16_modbus(flat[:300]))


@pytest.mark.parametrize("where", [0, 150, 299])
def test_a_corrupted_byte_is_refused(where):
    image = stamp(_app(), 1)
    image.memory[where] ^= 0x40
    with pytest.raises(FormatError, match="CRC mismatch"):
        check_image(image)


def test_trailer_fields_are_covered_by_the_crc():
    image = stamp(_app(), 1)
    image.memory[board.TRAILER_ADDR + 6] ^= 1  # version
    with pytest.raises(FormatError, match="CRC mismatch"):
        check_image(image)


def test_other_variant_unstamped_and_too_large_are_refused():
    with pytest.raises(FormatError, match="board variant 7"):
        check_image(stamp(_app(), 1, variant=7))
    with pytest.raises(FormatError, match="no image trailer"):
        check_image(_app())
    boot = stamp(_app(), 1)
    boot.memory[board.BOOT_START] = 0
    with pytest.raises(FormatError, match="boot section"):
        check_image(boot)
    with pytest.raises(FormatError, match="above the bootloader"):
        stamp(HexImage("big.hex", {a: 0 for a in range(board.APP_FLASH_LIMIT + 1)}), 1)


def test_c_layout_matches(tmp_path):
    """The bootloader's header spells the same layout and magic."""
    header = (ROOT / "firmware/boot/image_trailer.h").read_text()
    assert f"RD_TRAILER_MAGIC 0x{MAGIC:08X}UL" in header
    fields = re.findall(r"uint(\d+)_t (\w+)(?:\[(\d)\])?;", header)
    assert sum(int(bits) // 8 * int(n or 1) for bits, _, n in fields) == board.TRAILER_BYTES


def test_build_stamps_beacon_hex_with_the_firmware_version(tmp_path):
    require_build(HEX)
    from ringdot import registers

    t = check_image(read_hex(HEX))
    assert t.version == registers.FW_VERSION and t.length <= board.APP_FLASH_LIMIT
    out = tmp_path / "again.hex"
    raw = tmp_path / "raw.hex"
    image = read_hex(HEX)
    for a in range(board.TRAILER_ADDR, board.TRAILER_ADDR + 16):
        del image.memory[a]
    raw.write_text(image.to_hex_text())
    assert main([str(raw), str(out)]) == 0
    assert read_hex(out).memory == read_hex(HEX).memory
