"""Packets: the symbol string of one program, and the waveform of each symbol (SPEC §2–§3).

:func:`encode` validates an (coding, ID, bits, header, led_keys) program and returns a
:class:`Packet` whose ``symbols`` string repeats forever. :func:`symbol_wave` says what a symbol
does on the LEDs (constant level, chip square wave or HF), :func:`packet_waveform` lists per-LED
segments with durations.
"""

from __future__ import annotations

from dataclasses import dataclass

from ringdot.errors import RingdotError
from ringdot.protocol.timing import Timing

#: every coding a beacon can run; the first five carry an ID
CODINGS = ("rupsook", "tupsook", "upsook", "ufsook", "lookup", "spb", "steady", "off")
ID_CODINGS = ("rupsook", "tupsook", "upsook", "ufsook", "lookup")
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


def encode(
    coding: str,
    beacon_id: int,
    bits: int,
    *,
    header: str = "long",
    led_keys: str = "ring_dot",
) -> Packet:
    """Encode a program into its packet (SPEC §3).

    ``header`` matters for RUPSOOK only (``long`` = LHHHL, ``short`` = HHHL); TUPSOOK always uses
    ``ring_dot`` keys. The service patterns (spb, steady, off) take ``beacon_id=0`` and any valid
    ``bits``.
    """
    from ringdot.protocol import lookup, rupsook, spb, tupsook, ufsook, upsook

    if coding not in CODINGS:
        raise RingdotError(f"coding must be one of {', '.join(CODINGS)}, got {coding!r}")
    if header not in HEADERS:
        raise RingdotError(f"header must be 'long' or 'short', got {header!r}")
    if led_keys not in LED_KEYS:
        raise RingdotError(f"led_keys must be one of {', '.join(LED_KEYS)}, got {led_keys!r}")
    bits = check_bits(bits)
    beacon_id = check_id(beacon_id, bits)
    if coding == "rupsook":
        symbols = rupsook.encode_symbols(beacon_id, bits, header)
    elif coding == "tupsook":
        symbols = tupsook.encode_symbols(beacon_id, bits)
        led_keys = "ring_dot"  # SPEC §3.2: TUPSOOK is defined on the X/Y keys
    elif coding == "upsook":
        symbols = upsook.encode_symbols(beacon_id, bits)
    elif coding == "ufsook":
        symbols = ufsook.encode_symbols(beacon_id, bits)
    elif coding == "lookup":
        symbols = lookup.encode_symbols(beacon_id, bits)
    else:
        if beacon_id != 0:
            raise RingdotError(f"coding {coding!r} carries no ID; use id 0, got {beacon_id}")
        symbols = spb.encode_symbols(coding)
    if coding != "rupsook":
        header = "long"
    return Packet(coding, beacon_id, bits, header, led_keys, symbols)


def symbol_wave(coding: str, symbol: str, carrier_n: int) -> Wave:
    """The logical waveform of one symbol of ``coding`` (SPEC §3)."""
    n = carrier_n
    table: dict[str, Wave]
    if coding in ("rupsook", "spb", "steady", "off"):
        table = {"H": Wave("chips", 1, 1), "L": Wave("chips", 1, 0), "O": Wave("off")}
    elif coding == "tupsook":
        table = {"X": Wave("chips", 2 * n, 1), "Y": Wave("chips", 2 * n, 0)}
    elif coding == "upsook":
        table = {"F": Wave("hf"), "M": Wave("chips", 2 * n, 1), "S": Wave("chips", 2 * n, 0)}
    elif coding == "ufsook":
        table = {"F": Wave("hf"), "M": Wave("chips", 4 * n - 2, 1), "S": Wave("chips", 4 * n, 1)}
    elif coding == "lookup":
        table = {"1": Wave("chips", 2 * n, 1), "0": Wave("hf")}
    else:
        raise RingdotError(f"unknown coding {coding!r}")
    try:
        return table[symbol]
    except KeyError:
        raise RingdotError(f"symbol {symbol!r} does not exist in coding {coding}") from None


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


def packet_waveform(packet: Packet, timing: Timing) -> list[Segment]:
    """Per-LED waveform of one packet: one segment per symbol (issue 2, item 3).

    Odd-chip square waves are cut at the symbol end as SPEC §2 says; the edge-exact form is
    :func:`ringdot.protocol.edges.packet_edges`.
    """
    p = timing.symbol_period_s
    out = []
    for sym in packet.symbols:
        w = symbol_wave(packet.coding, sym, timing.carrier_n)
        if w.kind == "off":
            ring = dot = LedWave("const", 0)
        elif w.kind == "hf":
            period = 2 * timing.hf_half_period / timing.clock_hz
            r, d = key_levels(packet.led_keys, 1)
            ring = LedWave("square", r, period)
            dot = LedWave("square", d, period) if packet.led_keys != "ring" else LedWave("const", 0)
        elif w.chips == 1:
            r, d = key_levels(packet.led_keys, w.first)
            ring, dot = LedWave("const", r), LedWave("const", d)
        else:
            period = 2 * p / w.chips
            r, d = key_levels(packet.led_keys, w.first)
            ring = LedWave("square", r, period)
            dot = LedWave("square", d, period) if packet.led_keys != "ring" else LedWave("const", 0)
        out.append(Segment(sym, p, ring, dot))
    return out
