"""Every coding by name (SPEC §3): :func:`get_coding` returns the
:class:`~ringdot.protocol.coding.Coding` that a coding module defines. This is the one place that
lists the coding modules; code that depends on a coding looks its traits up here instead of
comparing names.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from ringdot.errors import RingdotError
from ringdot.protocol import lookup, rupsook, service, tupsook, ufsook, upsook
from ringdot.protocol.coding import Coding

REGISTRY: Mapping[str, Coding] = MappingProxyType(
    {
        c.name: c
        for c in (
            rupsook.CODING,
            tupsook.CODING,
            upsook.CODING,
            ufsook.CODING,
            lookup.CODING,
            service.SPB,
            service.STEADY,
            service.OFF,
        )
    }
)
#: every coding a beacon can run, and the ones that carry an ID
CODINGS: tuple[str, ...] = tuple(REGISTRY)
ID_CODINGS: tuple[str, ...] = tuple(n for n, c in REGISTRY.items() if c.carries_id)


def get_coding(name: str) -> Coding:
    """The coding called ``name``; a :class:`RingdotError` naming the valid ones otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise RingdotError(f"coding must be one of {', '.join(CODINGS)}, got {name!r}") from None


def get_id_coding(name: str) -> Coding:
    """Like :func:`get_coding`, for a coding that must carry an ID (to be decoded)."""
    coding = get_coding(name)
    if not coding.carries_id:
        raise RingdotError(f"coding {name!r} carries no ID; nothing to decode")
    return coding
