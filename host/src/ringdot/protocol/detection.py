"""What every decoder shares (SPEC §6.5): :class:`Detection`, the :class:`Decoder` protocol, the
adaptive-threshold :class:`Window` and the confirmation rule :func:`default_confirm`.

Every decoder is streaming: ``push(x)`` takes one per-frame scalar (intensity or blob area, X larger
than Y for ring/dot keys) and returns the detections that this sample completed; ``partial_bits()``
gives the bits of the packet being received (for prefix identification against a known-ID database);
``reset()`` forgets everything (call it after a dropped frame).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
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


def threshold_decoder_factory(cls: type) -> Callable[..., Decoder]:
    """The registry's decoder factory for a coding decoded against a level threshold (UPSOOK,
    UFSOOK, Lookup): the front end's ``header``, ``window`` and ``gamma`` (RUPSOOK and TUPSOOK
    parameters) do not apply; ``threshold`` and the rest go to ``cls``."""

    def make_decoder(
        bits: int,
        header: str = "long",
        *,
        window: int | None = None,
        gamma: float | None = None,
        threshold: float | None = None,
        **kw,
    ) -> Decoder:
        return cls(bits, threshold=threshold, **kw)

    make_decoder.__doc__ = f":class:`{cls.__name__}` (``header``, ``window``, ``gamma`` ignored)."
    return make_decoder
