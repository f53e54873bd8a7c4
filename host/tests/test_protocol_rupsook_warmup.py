"""RUPSOOK adaptive-threshold warm-up (eq. 5.18–5.20, SPEC §6.5.2): no level is decided before the
window holds W samples, so the first samples of a track cannot chain into a false header.
"""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import make_decoder
from ringdot.protocol.rupsook import RupsookDecoder, decode_rupsook_batch
from test_protocol_roundtrip import simulate  # same directory (pytest rootdir import)

#: first intensities of the demo's track 31 (the mirror image of beacon 88, detection threshold
#: 30): L ≈ 750–1080, H ≈ 2560–2820. With a window of fewer than W samples the midpoint of
#: 754/1081 made 1081, 926, 951 "H"; with the two true H samples that followed they formed a run
#: of five, a false header, and the partial bits after it named ID 271 of the demo site.
MIRROR_TRACK_START = [754, 1081, 926, 951, 2766, 2562, 2761, 2625, 991, 1024, 2819]


def test_mirror_track_start_gives_no_false_header() -> None:
    dec = make_decoder("rupsook", 9, header="long", confirm=1)
    for x in MIRROR_TRACK_START:
        assert dec.push(x) == []
        assert dec.partial_bits() is None
        assert dec.header_start() is None


def test_warm_up_samples_are_classified_against_the_first_full_window() -> None:
    dec = RupsookDecoder(9, "long", window=10, confirm=1)
    assert dec.warmup_samples == 9
    for x in MIRROR_TRACK_START[:9]:
        dec.push(x)
        assert dec.run_level == -1  # nothing decided yet
    dec.push(MIRROR_TRACK_START[9])
    # Q0 = (754 + 2766) / 2 over samples 0..9: L L L L H H H H L L -> the last run is L, length 2
    assert (dec.run_level, dec.run_len) == (0, 2)
    assert dec.index == 10
    assert RupsookDecoder(9, threshold=1000.0).warmup_samples == 0


def test_a_header_inside_the_warm_up_still_decodes() -> None:
    """Retroactive classification loses no packet: a stream starting with the header decodes."""
    x = simulate("rupsook", 0b101100111, 9, receptions=3, start_s=0.0)
    dec = make_decoder("rupsook", 9, confirm=1)
    got = []
    first_header = None
    for v in x.tolist():
        got += dec.push(v)
        if first_header is None and dec.header_start() is not None:
            first_header = dec.header_start()
    assert first_header is not None and first_header < dec.warmup_samples
    assert got and {d.id for d in got} == {0b101100111}


@pytest.mark.parametrize("n", [0, 1, 5, 9, 10, 11, 40, 300])
@pytest.mark.parametrize("window", [1, 4, 10])
def test_streaming_and_batch_agree_including_the_warm_up(n: int, window: int) -> None:
    if n == 300:
        x = simulate("rupsook", 300, 9, receptions=6, start_s=0.02)
    else:
        rng = np.random.default_rng(n * 31 + window)
        # two-level signal with random runs of 1-6 samples, noise and a slow amplitude drift
        levels = np.repeat(rng.integers(0, 2, n), rng.integers(1, 7, n))[:n]
        x = 40 + 120 * levels * (1 + 0.3 * np.sin(np.arange(n) / 17)) + rng.normal(0, 8, n)
    dec = RupsookDecoder(9, "long", window=window, confirm=1)
    stream = []
    for v in x.tolist():
        stream += dec.push(v)
    batch = decode_rupsook_batch(np.asarray(x, dtype=float), 9, window=window, confirm=1)
    assert stream == batch
    if n == 300 and window == 10:  # W > 4/c ≈ 8 (§5.2): shorter windows need not decode
        assert {d.id for d in batch} == {300}


def test_reset_restarts_the_warm_up() -> None:
    dec = make_decoder("rupsook", 9, confirm=1)
    x = simulate("rupsook", 300, 9, receptions=3)
    for v in x[:60].tolist():
        dec.push(v)
    dec.reset()
    for v in MIRROR_TRACK_START:
        dec.push(v)
    assert dec.partial_bits() is None and dec.header_start() is None
