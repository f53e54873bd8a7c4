"""TUPSOOK under motion (dissertation §4.2): a close pass changes the blob sizes within a packet,
which is what the γ size-ratio rule is for. Camera at 60 fps passing 0.8 m below a ring/dot beacon
(ring area 4× the dot's, both ∝ 1/distance², 3 % noise) at 3 and 8 m/s, every packet phase: at
least 95 % of the packets sent in view decode, none wrongly. The optional two-level check (every X
frame of a packet larger than every Y frame) rejects most of them at 8 m/s, which is why it is off
by default."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol.tupsook import TupsookDecoder, encode_symbols, packet_length

BITS = 6
FPS = 60.0


def close_pass(speed: float, check_levels: bool, bid: int = 41) -> tuple[int, int, int]:
    """(packets decoded with the right ID, wrong IDs, packets sent wholly in view)."""
    m = packet_length(BITS)
    symbols = encode_symbols(bid, BITS)
    good = wrong = sent = 0
    for offset in range(m):
        n = int(2 * 4.0 / speed * FPS)  # the pass from 4 m before to 4 m after
        t = np.arange(n) / FPS - 4.0 / speed
        dot = 3000.0 * 0.8**2 / (0.8**2 + (speed * t) ** 2)
        sym = np.array(list((symbols * (n // m + 3))[offset : offset + n]))
        noise = 1 + np.random.default_rng(offset).normal(0, 0.03, n)
        areas = np.where(sym == "X", 4.0 * dot, dot) * noise
        dec = TupsookDecoder(BITS, confirm=1, check_levels=check_levels)
        ids = [d.id for a in areas.tolist() for d in dec.push(a)]
        good += ids.count(bid)
        wrong += len(ids) - ids.count(bid)
        # headers after the first frame (the ratio rule needs the frame before) with the footer
        sent += sum(1 for i in range(1, n) if (offset + i) % m == 0 and i + m + 5 <= n)
    return good, wrong, sent


@pytest.mark.parametrize("speed", [3.0, 8.0])
def test_close_pass_decodes_ninety_five_percent_of_packets(speed: float) -> None:
    good, wrong, sent = close_pass(speed, check_levels=False)
    assert wrong == 0 and sent > 30
    assert good >= 0.95 * sent, (good, sent)


def test_the_two_level_check_loses_packets_under_motion() -> None:
    good, _, sent = close_pass(8.0, check_levels=True)
    assert good < 0.2 * sent
