"""Early-ID mode (SPEC §6.6): the run-length RUPSOOK decoder with prefix identification names a
beacon within the dissertation's response time, almost two packets (§5.3.4: SPB 3.5, 9 bits,
short header, 30 fps: 39 samples per packet, 2.6 s), from any start phase; the identifier's
default confirmation (two agreeing packets) within ``response_time_confirmed_s``. Measured on the
sample model (eq. 2.3–2.5) with read noise, through the identifier."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from ringdot.analysis.rupsook import design, timing_for
from ringdot.protocol import EdgeTrace, encode
from ringdot.sampling import sample
from ringdot.vision.identifier import CodingGroup, Identifier, IdentifierConfig

FPS = 30.0


def first_and_confirmed(
    bid: int, group: CodingGroup, spb: float, start_s: float, config: IdentifierConfig, rng
) -> tuple[float, float, int]:
    """Seconds from the start of reception to the first shown ID and to its confirmation, and
    the number of frames that showed a wrong ID."""
    bits, header = group.bits, group.header
    pkt = encode("rupsook", bid, bits, header=header, led_keys="both")
    trace = EdgeTrace.from_packet(pkt, timing_for(FPS, bits, header, spb))
    x, t = sample(
        trace, 170, FPS, exposure_s=100e-6, start_s=start_s, low=40, high=160,
        noise_sigma=3.0, rng=rng,
    )  # fmt: skip
    ident = Identifier([group], config)
    track = SimpleNamespace(track_id=1, blob=None)
    first = confirmed = np.inf
    wrong = 0
    for k, (v, tk) in enumerate(zip(x.tolist(), t.tolist(), strict=True)):
        ident.update(k, tk, [track], signals={1: v})
        shown = ident.id_of(1)
        if shown is not None:
            wrong += shown != bid
            first = min(first, (k + 1) / FPS)
        if confirmed == np.inf and ident.confirmed(1):
            confirmed = (k + 1) / FPS
    return first, confirmed, wrong


@pytest.mark.parametrize(
    "bits, header, spb", [(9, "short", 3.5), (6, "long", None)], ids=["5.3.4", "default"]
)
def test_early_id_worst_case_over_start_phases_is_within_the_design_response_time(
    bits: int, header: str, spb: float | None
) -> None:
    rng = np.random.default_rng(16)
    d = design(FPS, bits, header, spb=spb)
    if spb is not None:
        assert d["response_time_s"] == pytest.approx(2.6)
    ids = sorted({int(i) | 1 for i in rng.integers(0, 2**bits, 8)})
    group = CodingGroup("rupsook", bits, header, "both", frozenset(ids), fps=FPS)
    period = d["M"] * d["symbol_period_s"]
    early = IdentifierConfig(rate_adaptive=False)
    no_prefix = IdentifierConfig(rate_adaptive=False, use_prefix=False)
    firsts, confirms, firsts_np = [], [], []
    for bid in ids:
        for start in rng.uniform(0.0, period, 10):
            first, conf, wrong = first_and_confirmed(bid, group, d["spb"], start, early, rng)
            assert wrong == 0
            firsts.append(first)
            confirms.append(conf)
            first_np, _, wrong = first_and_confirmed(bid, group, d["spb"], start, no_prefix, rng)
            assert wrong == 0
            firsts_np.append(first_np)
    assert max(firsts) <= d["response_time_s"] + 1e-9
    assert max(confirms) <= d["response_time_confirmed_s"] + 1e-9
    # the prefix is what keeps it within §5.3.4's bound: full packets alone need up to a header
    # run more (``response_time_decoder_s``)
    assert max(firsts_np) > d["response_time_s"]
    assert max(firsts_np) <= d["response_time_decoder_s"] + 1e-9
