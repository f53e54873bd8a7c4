"""Service patterns (SPEC §3.6): the SPB-measurement pattern HL… (dissertation §5.3.3), steady and
off, and the SPB meter of eq. 5.24."""

from __future__ import annotations

from ringdot.errors import RingdotError

PATTERNS = {"spb": "HL", "steady": "H", "off": "O"}


def encode_symbols(coding: str) -> str:
    try:
        return PATTERNS[coding]
    except KeyError:
        raise RingdotError(f"not a service pattern: {coding!r}") from None


def measure_spb(samples, *, threshold: float | None = None) -> tuple[float, float, int]:
    """SPB read from samples of the HL… pattern (eq. 5.24): (N_f / N_b, ±1/N_b, N_b).

    Samples are binarized at ``threshold`` (default: the midpoint of their range); N_b is the number
    of whole pattern periods between the first and the last rising edge and N_f the frames between
    them. For a packet of odd length M the value read is 2/(1 − c), not the protocol SPB 2/c:
    convert it with :func:`ringdot.analysis.rupsook.protocol_spb_from_pattern`.
    """
    import numpy as np

    x = np.asarray(samples, dtype=np.float64).reshape(-1)
    if x.size < 3:
        raise RingdotError("SPB measurement needs at least three samples")
    q = 0.5 * (x.max() + x.min()) if threshold is None else threshold
    b = (x >= q).astype(np.int8)
    rises = np.flatnonzero(np.diff(b) == 1) + 1
    if rises.size < 2:
        raise RingdotError("SPB measurement needs at least two rising edges (one whole HL period)")
    n_b = int(rises.size - 1)
    n_f = int(rises[-1] - rises[0])
    return n_f / n_b, 1.0 / n_b, n_b
