"""Decoder front end (SPEC §6.5): :func:`make_decoder` builds the streaming decoder of a coding
(:class:`~ringdot.protocol.detection.Decoder`), :func:`decode_samples` runs one over a series.
"""

from __future__ import annotations

from ringdot.protocol.detection import Decoder, Detection, check_samples
from ringdot.protocol.packet import check_bits
from ringdot.protocol.registry import get_id_coding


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
    RUPSOOK ``rate_adaptive=True`` gives the frame-rate-adaptive decoder
    (:class:`~ringdot.protocol.rate_adaptive.RateAdaptiveRupsookDecoder`: ``push(x, t)``,
    options ``fps``, ``symbol_period_s``, ``rate_tolerance``, ``min_swing``; ignored for the other
    codings).
    """
    c = get_id_coding(coding)
    if kw.pop("rate_adaptive", False) and c.name == "rupsook":
        from ringdot.protocol.rate_adaptive import RateAdaptiveRupsookDecoder

        kw.pop("confirm", None)  # one detection per packet period; the identifier confirms
        kw.pop("max_length_jitter", None)
        return RateAdaptiveRupsookDecoder(check_bits(bits), header, threshold=threshold, **kw)
    for name in ("fps", "symbol_period_s", "rate_tolerance"):
        kw.pop(name, None)  # options of the rate-adaptive decoder only
    return c.decoder(
        check_bits(bits), header, window=window, gamma=gamma, threshold=threshold, **kw
    )


def decode_samples(coding: str, bits: int, samples, **kw) -> list[Detection]:
    """Run a decoder over a whole sample series. A coding with a vectorized decoder (RUPSOOK) uses
    it; it returns exactly what the streaming one does."""
    arr = check_samples(samples)
    c = get_id_coding(coding)
    if c.batch_decode is not None:
        kw.pop("gamma", None)  # a TUPSOOK parameter, accepted by make_decoder for every coding
        return c.batch_decode(arr, bits, **kw)
    dec = make_decoder(coding, bits, **kw)
    out: list[Detection] = []
    push = dec.push
    for x in arr.tolist():
        r = push(x)
        if r:
            out.extend(r)
    return out
