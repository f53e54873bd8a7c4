"""Service patterns (SPEC §3.6): the SPB-measurement pattern HL… (dissertation §5.3.3), steady and off,
and the SPB meter of eq. 5.24."""

from __future__ import annotations

from ringdot.errors import RingdotError

PATTERNS = {"spb": "HL", "steady": "H", "off": "O"}


def encode_symbols(coding: str) -> str:
    try:
        return PATTERNS[coding]
    except KeyError:
        raise RingdotError(f"not a service pattern: {coding!r}") from None
