"""UPSOOK (dissertation §3): HF header F, SFD = MARK, then 1 → MARK, 0 → SPACE; one camera sample per symbol.

Encoder: SPEC §3.3. Decoder (three-level header detection, SFD comparison eq. 3.5): SPEC §9.4.
"""

from __future__ import annotations

from ringdot.protocol.packet import id_bits


def packet_length(bits: int) -> int:
    return 2 + bits


def encode_symbols(beacon_id: int, bits: int) -> str:
    return "FM" + "".join("M" if x else "S" for x in id_bits(beacon_id, bits))
