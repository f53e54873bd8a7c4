"""Intel HEX reading and validation for beacon firmware images.

A firmware file is checked completely before anything is sent to a board: every record's syntax,
length and checksum, the record types (00 data, 01 end of file, 02/04 extended segment/linear
address, 03/05 start address), overlapping data, and that the image lies below the bootloader.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ringdot.errors import FormatError
from ringdot.formats._text import MiB, read_text

MAX_HEX_BYTES = 4 * MiB

RECORD_TYPES = {
    0: "data",
    1: "end of file",
    2: "extended segment address",
    3: "start segment address",
    4: "extended linear address",
    5: "start linear address",
}


@dataclass
class HexImage:
    """Bytes by address, as the records placed them."""

    source: str
    memory: dict[int, int] = field(default_factory=dict)
    start_address: int | None = None

    @property
    def size(self) -> int:
        """Number of data bytes."""
        return len(self.memory)

    @property
    def lowest(self) -> int:
        return min(self.memory) if self.memory else 0

    @property
    def end(self) -> int:
        """One past the highest address written."""
        return max(self.memory) + 1 if self.memory else 0

    def to_bytes(self, fill: int = 0xFF) -> bytes:
        """Flat image from address 0 to :attr:`end`, gaps filled with ``fill`` (erased flash)."""
        out = bytearray([fill]) * self.end
        for addr, value in self.memory.items():
            out[addr] = value
        return bytes(out)

    def to_hex_text(self, record_len: int = 16) -> str:
        """The image as Intel HEX (type 00/04/01 records), e.g. for handing to avrdude."""
        lines: list[str] = []
        upper = 0
        addrs = sorted(self.memory)
        i = 0
        while i < len(addrs):
            start = addrs[i]
            if start >> 16 != upper:
                upper = start >> 16
                lines.append(_record(0, 4, upper.to_bytes(2, "big")))
            chunk = bytearray([self.memory[start]])
            i += 1
            while (
                i < len(addrs)
                and addrs[i] == start + len(chunk)
                and len(chunk) < record_len
                and addrs[i] >> 16 == upper
            ):
                chunk.append(self.memory[addrs[i]])
                i += 1
            lines.append(_record(start & 0xFFFF, 0, bytes(chunk)))
        lines.append(_record(0, 1, b""))
        return "\n".join(lines) + "\n"


def _record(address: int, rtype: int, data: bytes) -> str:
    body = bytes([len(data), address >> 8, address & 0xFF, rtype]) + data
    checksum = (-sum(body)) & 0xFF
    return ":" + (body + bytes([checksum])).hex().upper()


def parse_hex(text: str, source: str = "<hex>") -> HexImage:
    """Parse Intel HEX text; any defect raises :class:`FormatError` naming the line."""
    image = HexImage(source)
    base = 0
    seen_eof = False
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if seen_eof:
            raise FormatError(source, lineno, "no records may follow the end-of-file record")
        if not line.startswith(":"):
            raise FormatError(source, lineno, "expected a record starting with ':'")
        digits = line[1:]
        if len(digits) % 2 or len(digits) < 10:
            raise FormatError(source, lineno, "expected an even number of hex digits (>= 10)")
        try:
            rec = bytes.fromhex(digits)
        except ValueError:
            raise FormatError(source, lineno, "expected hexadecimal digits only") from None
        count, addr, rtype = rec[0], (rec[1] << 8) | rec[2], rec[3]
        if len(rec) != count + 5:
            raise FormatError(
                source,
                lineno,
                f"byte count {count} does not match the record length {len(rec) - 5}",
            )
        if sum(rec) & 0xFF:
            expected = (-sum(rec[:-1])) & 0xFF
            raise FormatError(
                source,
                lineno,
                f"checksum error (record has 0x{rec[-1]:02X}, expected 0x{expected:02X})",
            )
        data = rec[4:-1]
        if rtype not in RECORD_TYPES:
            raise FormatError(source, lineno, f"unknown record type {rtype:02X} (expected 00-05)")
        if rtype == 0:
            for i, value in enumerate(data):
                a = base + addr + i
                if a in image.memory:
                    raise FormatError(source, lineno, f"address 0x{a:05X} is written twice")
                image.memory[a] = value
        elif rtype == 1:
            if count:
                raise FormatError(source, lineno, "end-of-file record must hold no data")
            seen_eof = True
        elif rtype in (2, 4):
            if count != 2:
                raise FormatError(
                    source, lineno, f"{RECORD_TYPES[rtype]} record needs 2 data bytes"
                )
            value = (data[0] << 8) | data[1]
            base = value << 4 if rtype == 2 else value << 16
        else:
            if count != 4:
                raise FormatError(
                    source, lineno, f"{RECORD_TYPES[rtype]} record needs 4 data bytes"
                )
            image.start_address = int.from_bytes(data, "big")
    if not seen_eof:
        raise FormatError(source, None, "missing end-of-file record (:00000001FF): truncated file?")
    if not image.memory:
        raise FormatError(source, None, "the file holds no data records")
    return image


def read_hex(path: str | Path) -> HexImage:
    """Read and parse an Intel HEX file."""
    src = str(path)
    # bounded read: a 32 KB flash is ~90 KB of HEX; /dev/zero or a binary fails at once
    text = read_text(path, MAX_HEX_BYTES)
    if not text.isascii():
        bad = next(i for i, c in enumerate(text) if not c.isascii())
        line = text.count("\n", 0, bad) + 1
        raise FormatError(src, line, "expected an Intel HEX text file (ASCII only)")
    return parse_hex(text, src)


def check_application(image: HexImage, app_limit: int) -> None:
    """An application image must start at 0 (reset vector) and end below the bootloader."""
    if image.lowest != 0:
        raise FormatError(
            image.source,
            None,
            f"application must start at address 0, starts at 0x{image.lowest:05X}",
        )
    if image.end > app_limit:
        raise FormatError(
            image.source,
            None,
            f"image ends at 0x{image.end:05X}, above the bootloader at 0x{app_limit:05X} "
            f"({image.end} > {app_limit} bytes)",
        )
