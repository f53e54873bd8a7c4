"""TUPSOOK (dissertation §4): X/Y keys (ring on / dot on), Manchester 1 = XY, 0 = YX, header/footer YXXXY.

Encoder: SPEC §3.2. Decoder (size-ratio rule with γ, header/footer checks, inversion): SPEC §9.3.
"""

from __future__ import annotations

from ringdot.protocol.packet import id_bits

HEADER = "YXXXY"
INVERTED_HEADER = "XYYYX"
MANCHESTER = {1: "XY", 0: "YX"}


def packet_length(bits: int) -> int:
    return len(HEADER) + 2 * bits


def encode_symbols(beacon_id: int, bits: int) -> str:
    return HEADER + "".join(MANCHESTER[x] for x in id_bits(beacon_id, bits))
