"""Packets and symbols (SPEC §1–§3): :class:`Packet` (the symbol string a beacon repeats forever),
:class:`Wave` (what one symbol does on the logical channel), the per-LED :class:`LedWave` /
:class:`Segment`, the LED keys and the ID ↔ bits helpers every coding shares.

Packets are made by :func:`ringdot.protocol.program.encode`; the waves of a coding's symbols are a
trait of its :class:`ringdot.protocol.coding.Coding`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ringdot.errors import RingdotError

#: register values of led_keys (SPEC §2)
LED_KEYS = ("both", "ring", "ring_dot")
HEADERS = ("long", "short")
MAX_BITS = 16


@dataclass(frozen=True)
class Wave:
    """What one symbol does on the logical channel.

    kind ``chips``: ``chips`` equal chips, the first at logical level ``first``, toggling at every
    chip boundary (``chips == 1`` is a constant level); kind ``hf``: 50 % square wave of
    ``hf_half_period`` ticks starting at 1; kind ``off``: both LEDs off whatever the keys.
    """

    kind: str
    chips: int = 1
    first: int = 1


@dataclass(frozen=True)
class Packet:
    """One packet of a program; the beacon repeats ``symbols`` forever."""

    coding: str
    beacon_id: int
    bits: int
    header: str
    led_keys: str
    symbols: str

    @property
    def length(self) -> int:
        """M: symbols per packet."""
        return len(self.symbols)


def check_bits(bits: int) -> int:
    """B must be an integer 1 ≤ B ≤ 16 (SPEC §1)."""
    if isinstance(bits, bool) or int(bits) != bits or not 1 <= bits <= MAX_BITS:
        raise RingdotError(f"bits must be an integer in 1..{MAX_BITS}, got {bits!r}")
    return int(bits)


def check_id(beacon_id: int, bits: int) -> int:
    """0 ≤ ID < 2^B (SPEC §1, §6.3)."""
    if (
        isinstance(beacon_id, bool)
        or int(beacon_id) != beacon_id
        or not 0 <= beacon_id < (1 << bits)
    ):
        raise RingdotError(
            f"id must be an integer in 0..{(1 << bits) - 1} for {bits} bits, got {beacon_id!r}"
        )
    return int(beacon_id)


def id_bits(beacon_id: int, bits: int) -> list[int]:
    """The B bits of an ID, most significant first (SPEC §1)."""
    return [(beacon_id >> (bits - 1 - i)) & 1 for i in range(bits)]


def bits_to_id(bit_list: list[int]) -> int:
    value = 0
    for b in bit_list:
        value = (value << 1) | (b & 1)
    return value


def key_levels(led_keys: str, level: int) -> tuple[int, int]:
    """(ring, dot) for a logical level under ``led_keys`` (SPEC §2)."""
    if led_keys == "both":
        return (level, level)
    if led_keys == "ring":
        return (level, 0)
    if led_keys == "ring_dot":
        return (level, 1 - level)
    raise RingdotError(f"led_keys must be one of {', '.join(LED_KEYS)}, got {led_keys!r}")


@dataclass(frozen=True)
class LedWave:
    """One LED during a segment: constant ``level``, or a 50 % square wave of ``period_s`` whose
    first half period has level ``level`` (phase 0 if 1, 180° if 0)."""

    kind: str  # "const" | "square"
    level: int
    period_s: float | None = None


@dataclass(frozen=True)
class Segment:
    """A symbol's duration and what each LED does during it."""

    symbol: str
    duration_s: float
    ring: LedWave
    dot: LedWave
