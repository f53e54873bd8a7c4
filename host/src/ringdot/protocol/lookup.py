"""Lookup coding (Lookup paper §III-B): 1 = full-power 50 % blink at f_LED, 0 = constant half brightness.

Packet = header 1110 + the B-bit ID; the header may occur only once in the cyclic packet (SPEC §3.5).
Decoder (three-level classification and a run-length state machine): SPEC §9.6.
"""

from __future__ import annotations

from ringdot.errors import RingdotError
from ringdot.protocol.packet import id_bits

HEADER = "1110"


def packet_length(bits: int) -> int:
    return len(HEADER) + bits


def header_positions(code: str) -> list[int]:
    """Every rotation offset where the cyclic string ``code`` reads the header."""
    doubled = code + code[: len(HEADER) - 1]
    return [i for i in range(len(code)) if doubled[i : i + len(HEADER)] == HEADER]


def is_valid_id(beacon_id: int, bits: int) -> bool:
    """True when the cyclic packet of ``beacon_id`` contains the header only at its start."""
    code = HEADER + "".join(str(b) for b in id_bits(beacon_id, bits))
    return header_positions(code) == [0]


def valid_ids(bits: int) -> list[int]:
    return [i for i in range(1 << bits) if is_valid_id(i, bits)]


def encode_symbols(beacon_id: int, bits: int) -> str:
    code = HEADER + "".join(str(b) for b in id_bits(beacon_id, bits))
    pos = header_positions(code)
    if pos != [0]:
        extra = [p for p in pos if p != 0]
        raise RingdotError(
            f"Lookup id {beacon_id} ({bits} bits) is invalid: its cyclic code {code} contains the header "
            f"{HEADER} again at position {extra[0]}"
        )
    return code
