"""UFSOOK (dissertation §2): HF header F, SFD = MARK, 1 → MARK ((n − ½) f_CAM), 0 → SPACE (n f_CAM).

Two camera samples per symbol: a MARK's two samples differ, a SPACE's are equal. Encoder: SPEC §3.4;
decoder: SPEC §9.5.
"""

from __future__ import annotations

from ringdot.protocol.packet import id_bits


def packet_length(bits: int) -> int:
    return 2 + bits


def encode_symbols(beacon_id: int, bits: int) -> str:
    return "FM" + "".join("M" if x else "S" for x in id_bits(beacon_id, bits))
