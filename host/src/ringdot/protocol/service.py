"""Service patterns (SPEC §3.6): ``spb`` (HL…, the SPB measurement of dissertation §5.3.3),
``steady`` (always on) and ``off``. They carry no ID and run at the RUPSOOK timing of the program
they serve (T_B of eq. 5.3 with that program's M), so an SPB measured on ``spb`` applies to it.
"""

from __future__ import annotations

from ringdot.errors import RingdotError
from ringdot.protocol.coding import Coding
from ringdot.protocol.packet import Wave
from ringdot.protocol.rupsook import slip_design_timing

PATTERNS = {"spb": "HL", "steady": "H", "off": "O"}
_WAVES = {"H": Wave("chips", 1, 1), "L": Wave("chips", 1, 0), "O": Wave("off")}


def _pattern(name: str):
    def symbols(beacon_id: int, bits: int, header: str) -> str:
        if beacon_id != 0:
            raise RingdotError(f"coding {name!r} carries no ID; use id 0, got {beacon_id}")
        return PATTERNS[name]

    return Coding(
        name=name,
        symbols=symbols,
        waves=lambda carrier_n: _WAVES,
        packet_length=lambda bits, header: len(PATTERNS[name]),
        # the program's header still picks the M of this timing; the packet itself has none
        design_timing=slip_design_timing,
    )


SPB = _pattern("spb")
STEADY = _pattern("steady")
OFF = _pattern("off")
