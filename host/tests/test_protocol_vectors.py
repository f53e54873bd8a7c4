"""The shared vectors: fresh, well formed, and equal to a literal re-implementation of SPEC §4."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ringdot.codegen import repo_root
from ringdot.codegen.vectors import cases, outputs
from ringdot.protocol import Timing, encode, get_coding, packet_edges
from ringdot.protocol.packet import key_levels

ROOT = repo_root()
VEC_DIR = ROOT / "protocol" / "vectors"
KEY_ORDER = [
    "coding",
    "id",
    "bits",
    "header",
    "led_keys",
    "carrier_n",
    "hf_half_period",
    "symbol_period_q16",
    "clock_hz",
    "packets",
    "symbols",
]


def parse_vec(path: Path) -> tuple[dict[str, str], list[tuple[int, int, int]], int]:
    lines = path.read_text().splitlines()
    head = {}
    for i, key in enumerate(KEY_ORDER):
        k, v = lines[i].split(" ", 1)
        assert k == key, f"{path.name}: line {i + 1} is {k}, expected {key}"
        head[k] = v
    assert lines[len(KEY_ORDER)] == "edges"
    edges = []
    for line in lines[len(KEY_ORDER) + 1 : -1]:
        a, b, c = line.split()
        edges.append((int(a), int(b), int(c)))
    kw, end = lines[-1].split()
    assert kw == "end"
    return head, edges, int(end)


def reference_edges(coding, bid, bits, header, keys, timing, packets):
    """SPEC §4 written out literally with Python integers, one symbol at a time."""
    pkt = encode(coding, bid, bits, header=header, led_keys=keys)
    p = timing.symbol_period_q16
    applied: list[tuple[int, tuple[int, int]]] = []
    k = 0
    for _ in range(packets):
        for s in pkt.symbols:
            w = get_coding(coding).wave(s, timing.carrier_n)
            start = (k * p) >> 16
            stop = ((k + 1) * p) >> 16
            if w.kind == "off":
                applied.append((start, (0, 0)))
            elif w.kind == "hf":
                level, t = 1, start
                while t == start or t + timing.hf_half_period <= stop:
                    applied.append((t, key_levels(pkt.led_keys, level)))
                    level ^= 1
                    t += timing.hf_half_period
            else:
                for i in range(w.chips):
                    t = (k * p + (i * p) // w.chips) >> 16
                    applied.append((t, key_levels(pkt.led_keys, w.first ^ (i & 1))))
            k += 1
    state: dict[int, tuple[int, int]] = {}
    for t, lev in applied:  # the last application at a tick wins
        state[t] = lev
    rows, prev = [], None
    for t in sorted(state):
        if prev is None or state[t] != prev:
            rows.append((t, *state[t]))
            prev = state[t]
    return pkt.symbols, rows, (k * p) >> 16


def test_vectors_are_fresh():
    stale = [p.name for p, text in outputs(ROOT) if not p.exists() or p.read_text() != text]
    assert stale == [], (
        f"stale vectors (re-baseline deliberately: python -m ringdot.codegen --vectors): {stale}"
    )


def test_vector_set_covers_the_issue():
    cs = cases()
    assert len(cs) >= 60
    assert len({c.name for c in cs}) == len(cs)
    assert {c.coding for c in cs} >= {
        "rupsook",
        "tupsook",
        "upsook",
        "ufsook",
        "lookup",
        "spb",
        "steady",
    }
    assert {1, 5, 9, 16} <= {c.bits for c in cs}
    assert {c.header for c in cs if c.coding == "rupsook"} == {"long", "short"}
    assert {c.led_keys for c in cs} == {"both", "ring", "ring_dot"}
    assert {c.timing.carrier_n for c in cs} >= {3, 4, 5}
    assert {c.timing.hf_half_period for c in cs} >= {300, 400}
    assert sum(1 for c in cs if c.timing.symbol_period_q16 % 65536) >= 50
    assert all(c.packets >= 10 for c in cs)
    on_disk = {p.stem for p in VEC_DIR.glob("*.vec")}
    assert on_disk == {c.name for c in cs}, "unexpected or missing .vec files"


@pytest.mark.parametrize("case", cases(), ids=lambda c: c.name)
def test_vector_matches_literal_spec(case):
    head, edges, end = parse_vec(VEC_DIR / f"{case.name}.vec")
    t = Timing(
        clock_hz=float(head["clock_hz"]),
        symbol_period_q16=int(head["symbol_period_q16"]),
        carrier_n=int(head["carrier_n"]),
        hf_half_period=int(head["hf_half_period"]),
    )
    symbols, rows, ref_end = reference_edges(
        head["coding"],
        int(head["id"]),
        int(head["bits"]),
        head["header"],
        head["led_keys"],
        t,
        int(head["packets"]),
    )
    assert head["symbols"] == symbols
    assert end == ref_end
    assert edges[0][0] == 0
    assert edges == rows
    ticks, levels = packet_edges(
        encode(case.coding, case.beacon_id, case.bits, header=case.header, led_keys=case.led_keys),
        t,
        case.packets,
    )
    assert np.all(np.diff(ticks) > 0) and ticks[-1] < end


@pytest.mark.parametrize("path", sorted(VEC_DIR.glob("*.vec")), ids=lambda p: p.stem)
def test_edges_of_one_led_are_never_closer_than_a_chip_or_an_hf_half_period(path: Path) -> None:
    """A compare-unit port re-arms after each edge: SPEC §4 guarantees a minimum spacing per LED."""
    head, edges, _ = parse_vec(path)
    p = int(head["symbol_period_q16"])
    chips = max(
        (get_coding(head["coding"]).wave(s, int(head["carrier_n"])).chips or 1)
        for s in set(head["symbols"])
    )
    shortest_chip = (p // chips) >> 16
    floor_gap = min(int(head["hf_half_period"]), shortest_chip)
    ticks = np.array([e[0] for e in edges])
    for ch in (1, 2):
        levels = np.array([e[ch] for e in edges])
        change = ticks[1:][levels[1:] != levels[:-1]]
        if len(change) > 1:
            assert np.diff(change).min() >= floor_gap, f"{path.name}: channel {ch}"
