"""UFSOOK framing and symbol rule of dissertation §2 / §2.2.1 (SPEC §6.5.5): header pairs at half
intensity frame the packet, each data sample is ON above Q0 = (A_L + A_H)/2, a pair that differs
is a MARK. Measured against UPSOOK's three-level check (margin 0.2 R from the header level,
tight clusters, the rule the UFSOOK decoder used before) on the sample model with a camera
frequency error (the phase slips through the unsafe intervals of eq. 2.9, 2.25) and read noise.
"""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.protocol import EdgeTrace, default_timing, encode
from ringdot.protocol.packet import bits_to_id
from ringdot.protocol.ufsook import UfsookDecoder
from ringdot.protocol.upsook import periodic_sides
from ringdot.sampling import sample

BITS, FPS = 9, 30.0
M = 2 + BITS


def three_level_rule(x: np.ndarray) -> list[int]:
    """IDs the old rule read: UPSOOK's three-level check over every window of one packet and its
    footer pair, then the pair rule."""
    n = 2 * M
    head = np.zeros(n + 2, dtype=bool)
    head[[0, 1, n, n + 1]] = True
    ids = []
    for end in range(n + 2, x.size + 1):
        got = periodic_sides(x[end - n - 2 : end], head, margin=0.2, strict=True, threshold=None)
        if got is None or got[1]:
            continue
        s = got[0][2:n].tolist()
        if s[0] != s[1]:
            ids.append(bits_to_id([int(s[k] != s[k + 1]) for k in range(2, len(s), 2)]))
    return ids


def streams(noise_sigma: float, n: int = 24):
    rng = np.random.default_rng(int(noise_sigma * 10) + 2)
    for _ in range(n):
        bid = int(rng.integers(0, 2**BITS))
        trace = EdgeTrace.from_packet(
            encode("ufsook", bid, BITS, led_keys="both"), default_timing("ufsook", FPS)
        )
        x, _ = sample(
            trace, 1100, FPS, exposure_s=float(rng.uniform(0.5e-3, 4e-3)),
            fps_error_hz=float(rng.choice([-1, 1]) * rng.uniform(0.005, 0.05)),
            start_s=float(rng.uniform(0, 1)), low=20, high=200, noise_sigma=noise_sigma, rng=rng,
        )  # fmt: skip
        yield bid, x


@pytest.mark.parametrize("noise_sigma", [3.0, 8.0])
def test_threshold_rule_loses_fewer_packets_than_the_three_level_check(noise_sigma) -> None:
    sent = new_ok = old_ok = new_wrong = 0
    for bid, x in streams(noise_sigma):
        sent += x.size // (2 * M)
        old = three_level_rule(x)
        assert all(i == bid for i in old)
        old_ok += len(old)
        single = UfsookDecoder(BITS, confirm=1)
        got = [d.id for v in x.tolist() for d in single.push(v)]
        new_ok += sum(i == bid for i in got)
        new_wrong += sum(i != bid for i in got)
        confirmed = UfsookDecoder(BITS)  # the default two-packet confirmation
        assert {d.id for v in x.tolist() for d in confirmed.push(v)} <= {bid}
    old_lost, new_lost = sent - old_ok, sent - new_ok
    print(
        f"\nσ={noise_sigma}: sent {sent}, lost: three-level {old_lost}, §2.2.1 {new_lost}, "
        f"single wrong packets {new_wrong}"
    )
    assert new_wrong <= 0.01 * new_ok  # single packets: bit errors in the unsafe intervals
    assert old_lost > 1.2 * new_lost
    assert new_ok > 1.4 * old_ok


def test_header_must_read_half_intensity() -> None:
    """A pair of equal samples at a data level is a SPACE, not a header."""
    dec = UfsookDecoder(4, confirm=1)
    lo, hi, half = 20.0, 200.0, 110.0
    # header, SFD MARK, bits 1 0 1 1 (MARK: the pair differs), footer header
    packet = [half, half, lo, hi, hi, lo, lo, lo, lo, hi, hi, lo]
    got = [d.id for v in packet + [half, half] for d in dec.push(v)]
    assert got == [0b1011]
    dec = UfsookDecoder(4, confirm=1)
    low_header = [lo if v == half else v for v in packet] + [lo, lo]
    assert [d.id for v in low_header for d in dec.push(v)] == []
