"""Decoder front end: :func:`make_decoder`, :func:`decode_samples`, :class:`Detection` (SPEC §6.5).

Every decoder is streaming: ``push(x)`` takes one per-frame scalar (intensity or blob area, X larger
than Y for ring/dot keys) and returns the detections that this sample completed; ``partial_bits()``
gives the bits of the packet being received (for prefix identification against a known-ID database);
``reset()`` forgets everything (call it after a dropped frame).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ringdot.errors import RingdotError


@dataclass(frozen=True)
class Detection:
    """A decoded packet: ``id`` and the index of the sample that completed it."""

    id: int
    sample: int


class Decoder(Protocol):
    def push(self, x: float) -> list[Detection]: ...

    def partial_bits(self) -> list[int] | None: ...

    def reset(self) -> None: ...


def default_confirm(packet_symbols: int, data_bits: int) -> int:
    """Consecutive identical packets required before an ID is reported (SPEC §6.5.1).

    At least 2 packets, and at least 12 data bits checked in total, so that short IDs (B = 1…5) are
    not confirmed by chance from noise.
    """
    k = 2
    while k * data_bits < 12:
        k += 1
    return k


class Window:
    """The last ``size`` samples and their max/min (adaptive threshold window, eq. 5.18–5.19)."""

    def __init__(self, size: int) -> None:
        if int(size) != size or size < 1:
            raise RingdotError(f"window must be a positive integer, got {size!r}")
        self.size = int(size)
        self.buf: deque[float] = deque(maxlen=self.size)

    def push(self, x: float) -> None:
        self.buf.append(x)

    def range(self) -> tuple[float, float]:
        return min(self.buf), max(self.buf)

    def clear(self) -> None:
        self.buf.clear()


def check_samples(samples) -> np.ndarray:
    arr = np.asarray(samples, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise RingdotError("samples must be finite numbers")
    return arr


def make_decoder(
    coding: str,
    bits: int,
    *,
    header: str = "long",
    window: int = 10,
    gamma: float = 1.25,
    threshold: float | None = None,
    **kw,
) -> Decoder:
    """A streaming decoder for ``coding`` with B = ``bits`` (SPEC §6.5).

    ``window``: adaptive-threshold window W (RUPSOOK, eq. 5.18–5.20); ``gamma``: TUPSOOK size ratio;
    ``threshold``: fixed decision threshold Q instead of the adaptive one (eq. 3.6). Further
    keywords: ``confirm`` (consecutive identical packets, default :func:`default_confirm`), RUPSOOK
    ``min_swing``, ``max_length_jitter``; UPSOOK/UFSOOK ``margin``; Lookup ``samples_per_bit``.
    """
    from ringdot.protocol import lookup, rupsook, tupsook, ufsook, upsook
    from ringdot.protocol.packet import check_bits

    bits = check_bits(bits)
    if coding == "rupsook":
        return rupsook.RupsookDecoder(bits, header, window=window, threshold=threshold, **kw)
    if coding == "tupsook":
        return tupsook.TupsookDecoder(bits, gamma=gamma, threshold=threshold, **kw)
    if coding == "upsook":
        return upsook.UpsookDecoder(bits, threshold=threshold, **kw)
    if coding == "ufsook":
        return ufsook.UfsookDecoder(bits, threshold=threshold, **kw)
    if coding == "lookup":
        return lookup.LookupDecoder(bits, threshold=threshold, **kw)
    if coding in ("spb", "steady", "off"):
        raise RingdotError(f"coding {coding!r} carries no ID; nothing to decode")
    raise RingdotError(f"unknown coding {coding!r}")


def decode_samples(coding: str, bits: int, samples, **kw) -> list[Detection]:
    """Run a decoder over a whole sample series. RUPSOOK uses the vectorized decoder, which returns
    exactly what the streaming one does."""
    arr = check_samples(samples)
    if coding == "rupsook":
        from ringdot.protocol.rupsook import decode_rupsook_batch

        kw.pop("gamma", None)  # a TUPSOOK parameter, accepted by make_decoder for every coding
        return decode_rupsook_batch(arr, bits, **kw)
    dec = make_decoder(coding, bits, **kw)
    out: list[Detection] = []
    push = dec.push
    for x in arr.tolist():
        r = push(x)
        if r:
            out.extend(r)
    return out
