"""Bounded, strict text input shared by every reader in :mod:`ringdot.formats`.

Every file contract is UTF-8 text. Readers here refuse, with ``file:line: expected ...``:

* NUL bytes (binary files, ``/dev/zero``): caught in the first block read, so an endless device
  fails at once instead of filling memory;
* bytes that are not UTF-8, reported at the line where they occur;
* lines longer than ``max_line`` (default :data:`MAX_LINE`, 16 MiB) and whole files larger than
  ``max_bytes`` (both checked while reading, never after reading everything).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from typing import Any

from ringdot.errors import FormatError

MiB = 1024 * 1024
BLOCK = 64 * 1024
# Longest line any line-based contract accepts (a detections frame with thousands of tracks fits).
MAX_LINE = 16 * MiB


def finite_number(text: str) -> float | None:
    """``text`` as a float, or None when it is not a number or not finite (nan, inf)."""
    try:
        val = float(text)
    except ValueError:
        return None
    return val if math.isfinite(val) else None


def show(val: Any, width: int = 40) -> str:
    """``repr(val)`` cut to ``width`` characters, for messages."""
    text = repr(val)
    return text if len(text) <= width else text[: width - 3] + "..."


def _check_block(src: str, block: bytes, first_line: int) -> None:
    nul = block.find(b"\x00")
    if nul >= 0:
        line = first_line + block.count(b"\n", 0, nul)
        raise FormatError(src, line, "expected text, found a NUL byte (a binary file?)")


def _check_length(src: str, line: int, length: int, max_line: int) -> None:
    if length > max_line:
        raise FormatError(src, line, f"expected lines of at most {max_line} bytes")


def _decode(src: str, data: bytes, first_line: int) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + data.count(b"\n", 0, exc.start)
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        bad = data[exc.start : exc.start + 1].hex()
        raise FormatError(
            src, line, f"expected UTF-8 text, found byte 0x{bad} at column {col}"
        ) from None


def read_text(path: str | os.PathLike, max_bytes: int) -> str:
    """The whole file as a string, refusing more than ``max_bytes`` bytes (see the module doc)."""
    src = str(path)
    chunks: list[bytes] = []
    size = 0
    lines = 1
    with open(path, "rb") as fh:
        while True:
            block = fh.read(BLOCK)
            if not block:
                break
            _check_block(src, block, lines)
            lines += block.count(b"\n")
            size += len(block)
            if size > max_bytes:
                raise FormatError(src, lines, f"expected a file of at most {max_bytes} bytes")
            chunks.append(block)
    return _decode(src, b"".join(chunks), 1)


def iter_lines(path: str | os.PathLike, max_line: int = MAX_LINE) -> Iterator[tuple[int, str]]:
    """(line number, text without the line break) for every line, streamed block by block."""
    src = str(path)
    lineno = 1
    pending = bytearray()  # the unfinished line; grows by appending (linear, even for long lines)
    with open(path, "rb") as fh:
        while True:
            block = fh.read(BLOCK)
            if not block:
                break
            _check_block(src, block, lineno)
            pending += block
            if b"\n" in block:
                cut = pending.rfind(b"\n")
                text = _decode(src, bytes(pending[:cut]), lineno)  # all complete lines at once
                del pending[: cut + 1]
                for line in text.split("\n"):
                    yield lineno, line.rstrip("\r")
                    lineno += 1
            # the unfinished line is held to max_line (a complete one fits in max_line + BLOCK)
            _check_length(src, lineno, len(pending), max_line)
    if pending:
        yield lineno, _decode(src, bytes(pending), lineno).rstrip("\r")
