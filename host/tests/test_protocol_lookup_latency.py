"""Lookup decoding latency (Lookup paper §III-B): the decoder looks the last 4 + B bits up at any
rotation, so an ID is known about one packet after reception starts, wherever in the packet that
is (the paper reports ≈ 1.7 s at 30 fps). 7-bit IDs (one packet 1.67 s), 30 fps, 200 µs exposure,
8 IDs × 9 start phases, single packets (confirm=1): mean at most 1.25 packets, worst case 1.9
packets, no wrong ID."""

from __future__ import annotations

import numpy as np
from ringdot.protocol import default_timing, encode, lookup
from ringdot.protocol.trace import EdgeTrace
from ringdot.sampling import sample

FPS = 30.0
BITS = 7


def test_lookup_identifies_about_one_packet_after_any_start() -> None:
    timing = default_timing("lookup", FPS, BITS)
    packet_s = lookup.packet_length(BITS) * timing.symbol_period_s
    first, wrong = [], 0
    for bid in lookup.valid_ids(BITS)[3::7][:8]:
        trace = EdgeTrace.from_packet(encode("lookup", bid, BITS, led_keys="both"), timing)
        for start in np.linspace(0.0, packet_s, 9, endpoint=False):
            x, _ = sample(
                trace,
                200,
                FPS,
                exposure_s=2e-4,
                start_s=start + 0.013,
                low=10,
                high=200,
                noise_sigma=2.0,
                rng=1,
            )
            dec = lookup.LookupDecoder(BITS, confirm=1)
            got = [(k, d.id) for k, v in enumerate(x.tolist()) for d in dec.push(v)]
            wrong += sum(1 for _, i in got if i != bid)
            hits = [k for k, i in got if i == bid]
            assert hits, (bid, start)
            first.append(hits[0] / FPS)
    assert wrong == 0
    print(f"lookup: mean {np.mean(first):.2f} s, max {max(first):.2f} s, packet {packet_s:.2f} s")
    assert np.mean(first) <= 1.25 * packet_s, np.mean(first)
    assert max(first) <= 1.9 * packet_s, max(first)
