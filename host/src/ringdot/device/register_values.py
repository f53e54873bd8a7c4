"""Conversion between user-facing register values and raw register counts.

The register map (names, addresses, widths, ranges, enums, units) is the generated module
:mod:`ringdot.registers` (from ``protocol/registers.yaml``); nothing here repeats an address or a
range. A user may write a value as

* a raw count: ``beacon_id=42``, ``symbol_period=92233720`` (hex ``0x...`` too);
* an enum name: ``coding=rupsook``, ``header=short``, ``baud=b19200`` (or ``baud=19200``: the bit
  rate itself);
* a physical quantity with a unit, where the register's unit allows a conversion:
  ``symbol_period=1.4155ms`` (unit ``2^-16 tick``), ``hf_half_period=25us`` (``tick``),
  ``fps_nominal=29.97fps`` (``0.01 fps``), ``identify_seconds=30s``.
"""

from __future__ import annotations

import math
import re

from ringdot import registers as regmap
from ringdot.errors import RingdotError

Register = regmap.Register

_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def register(name: str) -> Register:
    """The register called ``name`` (holding or input); unknown names list the known ones."""
    try:
        return regmap.REGISTERS[name]
    except KeyError:
        known = ", ".join(sorted(regmap.REGISTERS))
        raise RingdotError(f"unknown register {name!r}; known registers: {known}") from None


def seconds_per_count(reg: Register) -> float | None:
    """Seconds represented by one count of a time-valued register (None if not a time)."""
    unit = reg.unit.strip()
    if unit == "tick":
        return 1.0 / regmap.CLOCK_HZ
    if unit == "2^-16 tick":
        return 1.0 / (regmap.CLOCK_HZ * 65536.0)
    if unit == "s":
        return 1.0
    return None


def parse_value(reg: Register, text: str | int) -> int:
    """Raw count for a user-written value (module docstring), range-checked as the beacon does."""
    if isinstance(text, bool):
        raise RingdotError(f"{reg.name}: expected a number or name, got {text!r}")
    if isinstance(text, int):
        raw = text
    else:
        raw = _parse_text(reg, text.strip())
    check_value(reg, raw)
    return raw


def check_value(reg: Register, raw: int) -> None:
    """A RingdotError naming the accepted range or names when the beacon would refuse ``raw``."""
    if reg.access == "r":
        raise RingdotError(f"{reg.name} is read-only")
    if not reg.accepts(raw):
        raise RingdotError(f"{reg.name}={raw}: expected {describe_range(reg)}")


def describe_range(reg: Register) -> str:
    if reg.enum is not None:
        return "one of " + ", ".join(f"{k} ({v})" for k, v in reg.enum.items())
    extra = f" or {', '.join(str(a) for a in reg.also)}" if reg.also else ""
    unit = f" [{reg.unit}]" if reg.unit not in ("-", "") else ""
    return f"{reg.min}..{reg.max}{extra}{unit}"


def _parse_text(reg: Register, text: str) -> int:
    if not text:
        raise RingdotError(f"{reg.name}: empty value")
    if reg.enum is not None:
        key = text.lower()
        if key in reg.enum:
            return reg.enum[key]
        if reg.name == "baud" and text.isdigit() and f"b{text}" in reg.enum:
            return reg.enum[f"b{text}"]
    if re.fullmatch(r"0[xX][0-9a-fA-F]+", text):
        return int(text, 16)
    if re.fullmatch(r"[-+]?\d+", text):
        return int(text)
    m = re.fullmatch(rf"({_NUMBER})\s*([A-Za-zµ/]+)", text)
    if m is None:
        raise RingdotError(f"{reg.name}={text!r}: expected {describe_range(reg)}")
    number, unit = float(m.group(1)), m.group(2)
    return _convert_unit(reg, number, unit, text)


def _convert_unit(reg: Register, number: float, unit: str, text: str) -> int:
    spc = seconds_per_count(reg)
    if unit in _TIME_UNITS and spc is not None:
        return _round_count(reg, number * _TIME_UNITS[unit] / spc, text)
    if unit.lower() in ("fps", "hz") and reg.unit == "0.01 fps":
        return _round_count(reg, number * 100.0, text)
    if unit.lower() == "bd" and reg.unit == "100 Bd":
        return _round_count(reg, number / 100.0, text)
    if reg.unit not in ("-", "") and unit == reg.unit:
        return _round_count(reg, number, text)
    raise RingdotError(
        f"{reg.name}={text!r}: unit {unit!r} does not apply (register unit: {reg.unit})"
    )


def _round_count(reg: Register, value: float, text: str) -> int:
    if not math.isfinite(value) or value < 0:
        raise RingdotError(f"{reg.name}={text!r}: expected a non-negative finite value")
    return int(round(value))


def format_value(reg: Register, raw: int) -> str | int:
    """Readable form of a raw value: the enum name where there is one, else the number."""
    if reg.enum is not None and reg.type == "enum":
        for k, v in reg.enum.items():
            if v == raw:
                return k
    return raw


def physical(reg: Register, raw: int) -> float | None:
    """A register value in SI units where its unit allows it (seconds, fps), else None."""
    spc = seconds_per_count(reg)
    if spc is not None:
        return raw * spc
    if reg.unit == "0.01 fps":
        return raw / 100.0
    return None


def contiguous_blocks(regs: list[Register], max_words: int = 125) -> list[list[Register]]:
    """Group registers of one table into runs of consecutive addresses (one read request each)."""
    ordered = sorted(regs, key=lambda r: r.address)
    blocks: list[list[Register]] = []
    for r in ordered:
        if blocks:
            last = blocks[-1][-1]
            start = blocks[-1][0].address
            if r.address == last.address + last.count and r.address + r.count - start <= max_words:
                blocks[-1].append(r)
                continue
        blocks.append([r])
    return blocks
