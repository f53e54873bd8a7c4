"""UPSOOK's HF header at exposures that are not whole HF periods (eq. 3.4): the header reads half
intensity only on average; a 50 % square wave of period T integrated over S is within ±T/(4S) of
its mean, so header samples spread by up to T/(2S) of the swing as the HF phase moves (frame
jitter, clock drift). With the camera's exposure and the HF period the decoder widens its header
rule by exactly that (``header_spread``): every packet decodes at 120 and 130 µs, against a fixed
0.1 of the range; noise still decodes to nothing."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import default_timing, encode, make_decoder
from ringdot.protocol.trace import EdgeTrace
from ringdot.protocol.upsook import HEADER_SPREAD, header_spread
from ringdot.sampling import sample

FPS = 30.0
BITS = 6


def decoded(exposure_s: float, aware: bool) -> tuple[int, int]:
    timing = default_timing("upsook", FPS, BITS)
    hf = 2.0 * timing.hf_half_period / timing.clock_hz
    good = sent = 0
    for bid in (5, 22, 41):
        trace = EdgeTrace.from_packet(encode("upsook", bid, BITS, led_keys="both"), timing)
        for start in np.linspace(0.0, 0.4 / FPS, 3):
            x, _ = sample(
                trace,
                300,
                FPS,
                exposure_s=exposure_s,
                start_s=start + 7e-4,
                low=10,
                high=200,
                noise_sigma=1.0,
                jitter_s=30e-6,
                rng=1,
            )
            kw = {"exposure_s": exposure_s, "hf_period_s": hf} if aware else {}
            dec = make_decoder("upsook", BITS, confirm=1, **kw)
            ids = [d.id for v in x.tolist() for d in dec.push(v)]
            assert set(ids) <= {bid}
            good += len(ids)
            sent += 300 // (BITS + 2)
    return good, sent


def test_header_spread_follows_eq_3_4() -> None:
    assert header_spread() == HEADER_SPREAD
    assert header_spread(120e-6, 50e-6) == pytest.approx(0.1 + 50 / 240)
    assert header_spread(1e-3, 50e-6) == pytest.approx(0.125)


@pytest.mark.parametrize("exposure_s", [120e-6, 130e-6])
def test_hf_header_decodes_at_exposures_off_the_hf_period(exposure_s: float) -> None:
    good, sent = decoded(exposure_s, aware=True)
    assert good >= 0.98 * sent
    fixed, _ = decoded(exposure_s, aware=False)
    assert fixed < 0.85 * sent


def test_noise_gives_no_id_with_the_wider_header_rule() -> None:
    rng = np.random.default_rng(9)
    for x in (rng.normal(100, 20, 20000), rng.integers(0, 3, 20000) * 90.0):
        dec = make_decoder("upsook", BITS, exposure_s=100e-6, hf_period_s=50e-6)
        assert [d for v in x.tolist() for d in dec.push(v)] == []


def test_the_identifier_gives_hf_codings_the_exposure_and_hf_period() -> None:
    """Codings with an HF header (the ``hf_header`` trait) get the camera's exposure and the
    header's HF period for their header rule; other codings do not."""
    from ringdot.vision.identifier import CodingGroup, Identifier

    seen: dict[str, dict] = {}

    def factory(coding, bits, **kw):
        seen[coding] = kw
        return make_decoder(coding, bits, **kw)

    groups = [
        CodingGroup(name, 9, ids=frozenset({5}), exposure_s=1e-4, hf_period_s=5e-5)
        for name in ("upsook", "ufsook", "rupsook")
    ]
    Identifier(groups, decoder_factory=factory)._new_state(1)
    for name in ("upsook", "ufsook"):
        assert seen[name]["exposure_s"] == 1e-4 and seen[name]["hf_period_s"] == 5e-5
    assert "exposure_s" not in seen["rupsook"] and "hf_period_s" not in seen["rupsook"]
