"""The application image trailer the beacon's bootloader checks before it starts an image.

16 bytes at :data:`ringdot.board.TRAILER_ADDR`, just below the boot section (layout in
firmware/boot/image_trailer.h): magic ``RDAP``, length, version, variant, two reserved words and a
CRC-16/MODBUS over ``flash[0:length]`` followed by the trailer's first 14 bytes. The build stamps
beacon.hex with it (``python -m ringdot.device.app_image IN OUT``); ``ringdot flash`` refuses an
image whose trailer does not check, does not fit or is for another board variant before anything
is written, and the bootloader refuses to start one as well.
"""

from __future__ import annotations

import argparse
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

from ringdot import board, registers
from ringdot.device.intel_hex import HexImage, check_application, read_hex
from ringdot.errors import FormatError

MAGIC = 0x50414452  # "RDAP" little-endian
_LAYOUT = struct.Struct("<IHHHHHH")  # magic, length, version, variant, reserved x2, crc
assert _LAYOUT.size == board.TRAILER_BYTES


def crc16_modbus(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF): avr-libc's ``_crc16_update``."""
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


@dataclass(frozen=True)
class Trailer:
    """A decoded image trailer."""

    length: int
    version: int
    variant: int
    crc: int

    @property
    def version_text(self) -> str:
        return f"{self.version >> 8}.{self.version & 0xFF}"


def _trailer_bytes(image: HexImage) -> bytes | None:
    base = board.TRAILER_ADDR
    if not all(base + i in image.memory for i in range(board.TRAILER_BYTES)):
        return None
    return bytes(image.memory[base + i] for i in range(board.TRAILER_BYTES))


def stamp(image: HexImage, version: int, variant: int = board.VARIANT_ID) -> HexImage:
    """A copy of ``image`` (an application from address 0, below the trailer) with its trailer."""
    check_application(image, board.APP_FLASH_LIMIT)
    if _trailer_bytes(image) is not None:
        raise FormatError(image.source, None, "the image already carries a trailer")
    length = image.end
    head = _LAYOUT.pack(MAGIC, length, version, variant, 0, 0, 0)[:-2]
    crc = crc16_modbus(head, crc16_modbus(image.to_bytes()[:length]))
    out = HexImage(image.source, dict(image.memory), image.start_address)
    for i, value in enumerate(head + crc.to_bytes(2, "little")):
        out.memory[board.TRAILER_ADDR + i] = value
    return out


def check_image(image: HexImage, variant: int = board.VARIANT_ID) -> Trailer:
    """The trailer of a stamped image, or a FormatError saying why the bootloader refuses it."""
    if image.lowest != 0:
        raise FormatError(
            image.source,
            None,
            f"application must start at address 0, starts at 0x{image.lowest:05X}",
        )
    if image.end > board.BOOT_START:
        raise FormatError(
            image.source,
            None,
            f"image ends at 0x{image.end:05X}, inside the boot section at 0x{board.BOOT_START:05X}",
        )
    raw = _trailer_bytes(image)
    if raw is None:
        raise FormatError(
            image.source,
            None,
            f"no image trailer at 0x{board.TRAILER_ADDR:05X} (stamp it: python -m "
            "ringdot.device.app_image); the bootloader would not start it",
        )
    magic, length, version, var, _, _, crc = _LAYOUT.unpack(raw)
    if magic != MAGIC:
        raise FormatError(image.source, None, "bad image trailer magic (not a ringdot image)")
    if length > board.TRAILER_ADDR:
        raise FormatError(
            image.source,
            None,
            f"image trailer length {length} does not fit below 0x{board.TRAILER_ADDR:05X}",
        )
    if any(board.TRAILER_ADDR > a >= length for a in image.memory):
        raise FormatError(image.source, None, f"data past the trailer's length {length}")
    if var != variant:
        raise FormatError(
            image.source,
            None,
            f"image is for board variant {var}, this board is variant {variant} ({board.NAME})",
        )
    flat = image.to_bytes()
    if crc16_modbus(raw[:-2], crc16_modbus(flat[:length])) != crc:
        raise FormatError(image.source, None, "image CRC mismatch (corrupted image)")
    return Trailer(length=length, version=version, variant=var, crc=crc)


def main(argv: list[str] | None = None) -> int:
    """``python -m ringdot.device.app_image IN.hex OUT.hex``: stamp the build's beacon.hex."""
    parser = argparse.ArgumentParser(prog="app_image", description=main.__doc__)
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument(
        "--version",
        type=lambda s: int(s, 0),
        default=registers.FW_VERSION,
        help="firmware version, major*256+minor (default: registers.yaml firmware_version)",
    )
    parser.add_argument("--variant", type=int, default=board.VARIANT_ID)
    args = parser.parse_args(argv)
    try:
        image = stamp(read_hex(args.input), args.version, args.variant)
    except FormatError as exc:
        print(f"app_image: {exc}", file=sys.stderr)
        return 2
    tmp = Path(args.output + ".tmp")
    tmp.write_text(image.to_hex_text())
    tmp.replace(args.output)
    t = check_image(image, args.variant)
    print(
        f"app_image: {args.output}: {t.length} bytes, version {t.version_text}, "
        f"variant {t.variant}, crc 0x{t.crc:04X}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
