"""No confirmed false IDs with a fixed threshold (SPEC §6.5.1, §6.5.4).

A UPSOOK beacon whose camera phase slips over the aligned carrier edges is in an outage (eq.
3.8–3.18): its samples lie between the levels, MARK and SPACE alike. A fixed Q near the low level
(eq. 3.6) puts all of them above Q, so every bit reads like the SFD; the three-level check, made
against the header level, still sees two sides. The outage lasts many packets with the same bit
errors, and the all-ones ID used to be confirmed from a beacon of another ID. Noise tracks (three-
level noise above all) produce a false packet now and then; votes over a whole track life
confirmed two of them that named the same ID. Both are measured here through the identifier.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from ringdot.protocol import EdgeTrace, default_timing, encode
from ringdot.sampling import sample
from ringdot.vision.identifier import CodingGroup, Identifier, IdentifierConfig

BITS, FPS, Q = 9, 30.0, 20.0


def identify(x: np.ndarray, site: frozenset[int], threshold: float | None) -> Identifier:
    group = CodingGroup("upsook", BITS, "long", "both", site, fps=FPS)
    opts = {} if threshold is None else {"threshold": threshold}
    ident = Identifier([group], IdentifierConfig(decoder_options=opts))
    track = SimpleNamespace(track_id=1, blob=None)
    for k, v in enumerate(x.tolist()):
        ident.update(k, k / FPS, [track], signals={1: v})
    return ident


def beacon(bid: int, rng, n: int = 1200) -> np.ndarray:
    """Samples of a UPSOOK beacon whose camera runs a little off (slow slip through outages),
    with a low level under Q and read noise."""
    trace = EdgeTrace.from_packet(
        encode("upsook", bid, BITS, led_keys="both"), default_timing("upsook", FPS)
    )
    x, _ = sample(
        trace, n, FPS, exposure_s=float(rng.uniform(0.3e-3, 3e-3)),
        fps_error_hz=float(rng.choice([-1, 1]) * rng.uniform(0.005, 0.02)),
        start_s=float(rng.uniform(0, 1)), low=float(rng.uniform(0, 15)),
        high=float(rng.uniform(60, 250)), noise_sigma=2.0, rng=rng,
    )  # fmt: skip
    return x


def test_a_beacon_of_another_id_in_outage_confirms_nothing_with_a_fixed_threshold() -> None:
    rng = np.random.default_rng(20)
    site = frozenset({2**BITS - 1, *rng.integers(1, 2**BITS - 1, 12).tolist()})
    others = [i for i in rng.permutation(2**BITS - 1)[:40].tolist() if i not in site][:24]
    confirmed_true = 0
    for bid in others:
        x = beacon(bid, rng)
        for threshold in (Q, None):
            assert identify(x, site, threshold).counts()["confirmed"] == 0, (bid, threshold)
    # the same streams for beacons of the site: the fixed threshold still confirms them
    for bid in sorted(site)[:8]:
        ident = identify(beacon(bid, rng), site, Q)
        assert {e.id for e in ident.events if e.kind == "confirmed"} <= {bid}
        confirmed_true += ident.confirmed(1)
    assert confirmed_true >= 7


def test_noise_confirms_nothing() -> None:
    rng = np.random.default_rng(21)
    # half of all IDs known: most false packets name a site ID
    site = frozenset(rng.permutation(2**BITS)[: 2 ** (BITS - 1)].tolist())
    n = 30 * 60 * 5  # 5 min of each kind, 20 min of three-level noise
    noise = {
        # three levels like L / header / H: the hardest noise for a three-level check
        "three-level": rng.choice([10.0, 80.0, 150.0], 4 * n) + rng.normal(0, 3, 4 * n),
        "near Q": Q + rng.normal(0, 5, n),
        "uniform": rng.uniform(0, 200, n),
        "steady": 150 + rng.normal(0, 2, n),
    }
    packets = 0
    for name, x in noise.items():
        for threshold in (Q, None):
            c = identify(x, site, threshold).counts()
            assert c["confirmed"] == 0, (name, threshold, c)
            packets += c["packet"] + c["conflict"] + c["unknown_id"]
    assert packets > 100  # false packets do occur; none is confirmed


class ScriptedPackets:
    """A decoder that reports the given ID at given sample indices (sample -> ID)."""

    def __init__(self, script: dict[int, int]) -> None:
        self.script, self.index = script, 0

    def push(self, x: float) -> list[tuple[int, int]]:
        i, self.index = self.index, self.index + 1
        return [(self.script[i], i)] if i in self.script else []

    def partial_bits(self) -> None:
        return None

    def reset(self) -> None:
        self.index = 0


def scripted(script: dict[int, int]) -> Identifier:
    group = CodingGroup("upsook", BITS, "long", "both", frozenset({5, 6}), fps=FPS)
    ident = Identifier(
        [group], IdentifierConfig(), decoder_factory=lambda *a, **k: ScriptedPackets(script)
    )
    track = SimpleNamespace(track_id=1, blob=None)
    for k in range(max(script) + 1):
        ident.update(k, k / FPS, [track], signals={1: 0.0})
    return ident


def test_confirmation_needs_agreeing_packets_in_a_row() -> None:
    m = 2 + BITS  # UPSOOK: one packet every M frames
    assert scripted({10: 5, 10 + m: 5}).confirmed(1)
    assert scripted({10: 5, 10 + 2 * m: 5}).confirmed(1)  # one packet lost between them
    assert not scripted({10: 5, 10 + 3 * m: 5}).confirmed(1)  # two false packets, far apart
    assert not scripted({10: 5, 10 + m: 300, 10 + 2 * m: 5}).confirmed(1)  # an unknown ID between
    assert not scripted({10: 5, 10 + m: 6, 10 + 2 * m: 5}).confirmed(1)
    ident = scripted({10: 5, 500: 5, 500 + m: 5})
    assert ident.confirmed(1) and ident.counts()["confirmed"] == 1
