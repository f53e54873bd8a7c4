"""Identifier: prefix database, confirmation, conflicts, duplicate IDs, dropped frames, occlusion
handling.

A scripted decoder stands in for ``ringdot.protocol`` here (the real decoders are exercised by the
system tests in tests/test_decode_*.py): it reads the per-frame scalar as a symbol: 500 = header, 10
/ 11 = bit 0 / 1, anything else is ignored. After ``bits`` bits it reports the ID.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import pytest
from ringdot.vision.detector import Blob
from ringdot.vision.identifier import CodingGroup, Identifier, IdentifierConfig, PrefixDatabase
from ringdot.vision.pipeline import groups_from_site


@dataclass
class Det:
    id: int
    sample: int


class ScriptedDecoder:
    def __init__(self, coding: str, bits: int, *, header: str = "long", **kw) -> None:
        self.bits = bits
        self.partial: list[int] | None = None
        self.n = 0
        self.resets = 0
        self.pushed: list[float] = []

    def push(self, x: float) -> list[Det]:
        self.n += 1
        self.pushed.append(x)
        if x == 500:
            self.partial = []
        elif x in (10, 11) and self.partial is not None:
            self.partial.append(int(x == 11))
            if len(self.partial) == self.bits:
                value = int("".join(map(str, self.partial)), 2)
                self.partial = None
                return [Det(value, self.n)]
        return []

    def partial_bits(self) -> list[int] | None:
        return None if self.partial is None else list(self.partial)

    def reset(self) -> None:
        self.partial = None
        self.resets += 1


def blob_of(x: float, brightness: float | None = None) -> Blob:
    # "intensity" groups read intensity_sum; "area" groups read area.
    return (
        Blob(10.0, 10.0, int(x), float(x), 1.0, 1.0, 10.0, 10.0, (0, 0, 1, 1))
        if brightness is None
        else Blob(10.0, 10.0, int(x), float(x), brightness, 1.0, 10.0, 10.0, (0, 0, 1, 1))
    )


def track(tid: int, x: float | None) -> SimpleNamespace:
    return SimpleNamespace(track_id=tid, blob=None if x is None else blob_of(x))


def symbols(value: int, bits: int) -> list[int]:
    return [500] + [11 if (value >> (bits - 1 - i)) & 1 else 10 for i in range(bits)]


def make(ids, bits=4, led_keys="ring", **cfg) -> Identifier:
    cfg.setdefault("warmup_samples", 0)
    g = CodingGroup("rupsook", bits, "long", led_keys, frozenset(ids))
    return Identifier([g], IdentifierConfig(**cfg), decoder_factory=ScriptedDecoder)


def feed(ident: Identifier, seq, tid: int = 0, start: int = 0) -> int:
    f = start
    for x in seq:
        ident.update(f, f / 30, [track(tid, x)])
        f += 1
    return f


def test_prefix_database_matches_leading_bits() -> None:
    db = PrefixDatabase([0b1010, 0b0110, 0b0111], 4)
    assert db.matches([]) == [0b0110, 0b0111, 0b1010]
    assert db.unique([1]) == 0b1010
    assert db.unique([0, 1]) is None and db.matches([0, 1, 1]) == [0b0110, 0b0111]
    assert db.unique([0, 1, 1, 1]) == 0b0111
    assert db.matches([0, 0]) == [] and db.matches([1, 0, 1, 0, 1]) == []


def test_unique_prefix_identifies_before_the_full_packet() -> None:
    ident = make([0b1010, 0b0110, 0b0111], min_prefix_bits=2)
    feed(ident, symbols(0b1010, 4)[:3])  # header + "10"
    assert ident.id_of(0) == 0b1010
    assert ident.states[0].source == "prefix" and ident.first_identified[0b1010][0] == 2
    assert not ident.confirmed(0)


def test_no_prefix_from_a_packet_that_began_during_warm_up() -> None:
    ident = make([0b1010, 0b0110, 0b0111], min_prefix_bits=2, warmup_samples=5)
    n = feed(ident, [0, 0] + symbols(0b1010, 4)[:3])  # header at sample 3: too early
    assert ident.id_of(0) is None
    n = feed(ident, [0, 0, 0] + symbols(0b1010, 4)[:3], start=n)  # header at sample 11
    assert ident.id_of(0) == 0b1010 and ident.states[0].source == "prefix"


def test_ambiguous_prefix_waits_for_the_distinguishing_bit() -> None:
    ident = make([0b1010, 0b0110, 0b0111], min_prefix_bits=1)
    feed(ident, symbols(0b0111, 4)[:4])  # header + "011": still two candidates
    assert ident.id_of(0) is None
    feed(ident, [11], start=4)
    assert ident.id_of(0) == 0b0111


def test_without_prefix_the_full_packet_is_needed_and_k_packets_confirm() -> None:
    ident = make([0b1010, 0b0110], use_prefix=False, confirm_packets=2)
    n = feed(ident, symbols(0b1010, 4)[:-1])
    assert ident.id_of(0) is None
    n = feed(ident, [10], start=n)
    assert ident.id_of(0) == 0b1010 and not ident.confirmed(0)
    feed(ident, symbols(0b1010, 4), start=n)
    assert ident.confirmed(0)
    assert ident.counts()["confirmed"] == 1


def test_packet_overrides_a_wrong_prefix_and_reports_the_conflict() -> None:
    ident = make([0b1000, 0b0110], min_prefix_bits=1)
    # A corrupted first bit makes the prefix point at 0b1000; the next full packet says 0b0110.
    n = feed(ident, [500, 11])
    assert ident.id_of(0) == 0b1000
    feed(ident, symbols(0b0110, 4), start=n)
    assert ident.id_of(0) == 0b0110
    (c,) = [e for e in ident.events if e.kind == "conflict"]
    assert c.id == 0b0110 and c.other == 0b1000
    # The withdrawn identification does not count as a first identification of 0b1000.
    assert set(ident.first_identified) == {0b0110}


def test_majority_of_packets_decides_conflicting_ids() -> None:
    ident = make([0b1010, 0b0110], use_prefix=False)
    n = feed(ident, symbols(0b1010, 4) * 2)
    n = feed(ident, symbols(0b0110, 4), start=n)
    assert ident.id_of(0) == 0b1010  # 2 votes against 1
    n = feed(ident, symbols(0b0110, 4) * 2, start=n)
    assert ident.id_of(0) == 0b0110  # 3 against 2
    assert sum(e.kind == "conflict" for e in ident.events) == 3


def test_unknown_ids_are_not_assigned() -> None:
    ident = make([0b1010], use_prefix=False)
    feed(ident, symbols(0b0001, 4))
    assert ident.id_of(0) is None and ident.unknown_ids == 1


def test_two_tracks_with_one_id_the_brighter_consistent_one_keeps_it() -> None:
    ident = make([0b1010, 0b0110], use_prefix=False)
    seq = symbols(0b1010, 4) * 2
    for f, x in enumerate(seq):
        real = SimpleNamespace(track_id=1, blob=Blob(0, 0, 5, x, 1, 1, 0, 0, (0, 0, 1, 1)))
        # The reflection sends the same symbols 0.4x as bright: scale back for the
        # scripted decoder is not
        # possible, so it is fed the same code through the area/intensity value with lower
        # brightness history.
        refl = SimpleNamespace(track_id=2, blob=Blob(0, 0, 5, x, 1, 1, 0, 0, (0, 0, 1, 1)))
        ident.update(f, f / 30, [refl, real])
        ident.states[1].brightness, ident.states[2].brightness = 1000.0, 400.0
    assert ident.id_of(1) == 0b1010 and ident.id_of(2) is None
    dup = [e for e in ident.events if e.kind == "duplicate"]
    assert dup and dup[0].track == 2 and dup[0].other == 1
    # When the keeper leaves, the other track shows the ID again.
    ident.update(len(seq), 1.0, [SimpleNamespace(track_id=2, blob=None)])
    assert ident.id_of(2) == 0b1010


def test_inconsistent_track_loses_a_shared_id() -> None:
    ident = make([0b1010, 0b0110], use_prefix=False)
    a = symbols(0b1010, 4) * 3
    b = symbols(0b1010, 4) * 2 + symbols(0b0110, 4)
    for f, (xa, xb) in enumerate(zip(a, b, strict=True)):
        ident.update(f, f / 30, [track(1, xb), track(2, xa)])
    # Track 1 still holds 0b1010 by majority but with 2/3 agreement; track 2 agrees 3/3.
    assert ident.id_of(2) == 0b1010 and ident.id_of(1) is None


def test_dropped_frame_resets_decoders_but_keeps_ids() -> None:
    import numpy as np
    from ringdot.vision.pipeline import Pipeline

    g = CodingGroup("rupsook", 4, "long", "ring", frozenset([0b1010, 0b0110]))
    from ringdot.vision.detector import DetectorConfig

    pipe = Pipeline(
        groups=[g],
        decoder_factory=ScriptedDecoder,
        identifier=IdentifierConfig(use_prefix=False),
        detector=DetectorConfig(threshold=0, gauss_ksize=0, morph_ksize=0),
    )

    def frame(value: int) -> np.ndarray:
        img = np.zeros((60, 60), np.uint8)
        if value:
            # intensity_sum == value needs one pixel of that value: values > 255 as several pixels
            for k in range(value // 250):
                img[30, 10 + k] = 250
            img[30, 10 + value // 250] = value % 250
        return img

    # Use a decoder reading the summed intensity: 500 = two pixels of 250, bits 10/11 single pixels.
    seq = symbols(0b1010, 4)
    fi = 0
    for x in seq:
        pipe.process(fi, fi / 30, frame(x))
        fi += 1
    tid = pipe.tracker.tracks[0].track_id
    assert pipe.identifier.id_of(tid) == 0b1010
    # Half a packet of 0b0110, a gap, and the rest: must not decode as anything.
    part = symbols(0b0110, 4)
    for x in part[:3]:
        pipe.process(fi, fi / 30, frame(x))
        fi += 1
    fi += 1  # one frame lost
    for j, x in enumerate(part[3:]):
        pipe.process(fi, fi / 30, frame(x), dropped_before=1 if j == 0 else 0)
        fi += 1
    dec = pipe.identifier.states[tid].decoders[g.key].decoder
    assert dec.resets == 1
    assert pipe.identifier.states[tid].votes == {0b1010: 1}
    assert pipe.identifier.id_of(tid) == 0b1010
    assert pipe.summary()["dropped"] == 1


def test_area_coded_track_resets_on_occlusion_and_single_led_feeds_zero() -> None:
    area = make([0b1010], led_keys="ring_dot", use_prefix=False)
    feed(area, [500, 11, None, 10, 11, 10])
    dec = area.states[0].decoders[area.groups[0].key].decoder
    assert dec.resets == 1 and area.id_of(0) is None
    dark = make([0b1010], led_keys="ring", use_prefix=False)
    feed(dark, [500, 11, None, 10, 11, 10])
    dec = dark.states[0].decoders[dark.groups[0].key].decoder
    assert dec.pushed[2] == 0.0 and dark.id_of(0) == 0b1010


def test_groups_from_site_uses_protocol_defaults_and_per_beacon_codings() -> None:
    site = SimpleNamespace(
        protocol=SimpleNamespace(coding="rupsook", bits=8, header="long", fps_nominal=30.0),
        beacons=[
            SimpleNamespace(id=1, coding=None),
            SimpleNamespace(id=2, coding="tupsook"),
            SimpleNamespace(id=3, coding={"coding": "rupsook", "led_keys": "ring"}),
            SimpleNamespace(id=4, coding=None),
        ],
    )
    groups = {g.key: g.ids for g in groups_from_site(site)}
    assert groups == {
        ("rupsook", 8, "long", "ring_dot"): {1, 4},
        ("rupsook", 8, "long", "ring"): {3},
        ("tupsook", 8, "long", "ring_dot"): {2},
    }
    sig = {g.key[0] + g.key[3]: (g.signal, g.always_visible) for g in groups_from_site(site)}
    assert sig == {
        "rupsookring_dot": ("intensity", True),
        "rupsookring": ("intensity", False),
        "tupsookring_dot": ("area", True),
    }


def test_config_errors() -> None:
    from ringdot.errors import RingdotError

    with pytest.raises(RingdotError):
        IdentifierConfig(confirm_packets=0)
    with pytest.raises(RingdotError):
        Identifier([], decoder_factory=ScriptedDecoder)


# -- prefix rule (2^k >= N * 2^margin) and decoder warm-up ----------------------------------------

DEMO_IDS = [23, 57, 88, 121, 150, 199, 236, 271, 310, 347, 402, 466]  # the demo site, 9 bits


def test_prefix_bits_needed_follows_the_site_size() -> None:
    from ringdot.errors import RingdotError
    from ringdot.vision.identifier import prefix_bits_needed

    assert prefix_bits_needed(12, 3) == 7  # 2^7 = 128 >= 12 * 8 = 96 > 2^6
    assert prefix_bits_needed(12, 2) == 6 and prefix_bits_needed(12) == 6
    assert prefix_bits_needed(16, 3) == 7  # 2^7 == 16 * 8 exactly is enough
    assert prefix_bits_needed(17, 3) == 8
    assert prefix_bits_needed(8, 2) == 5 and prefix_bits_needed(1, 2) == 2
    assert prefix_bits_needed(1, 0) == 1
    with pytest.raises(RingdotError):
        prefix_bits_needed(0)
    with pytest.raises(RingdotError):
        IdentifierConfig(prefix_margin_bits=-1)


def test_derived_prefix_length_with_twelve_ids_and_margin_three() -> None:
    ident = make(DEMO_IDS, bits=9, prefix_margin_bits=3)
    assert list(ident.prefix_bits.values()) == [7]
    # 271 = 100001111: "1000" is already unique among the 12 IDs, but only 7 bits may name it.
    n = feed(ident, symbols(271, 9)[:7])  # header + 6 bits
    assert PrefixDatabase(DEMO_IDS, 9).unique([1, 0, 0, 0]) == 271
    assert ident.id_of(0) is None
    feed(ident, symbols(271, 9)[7:8], start=n)  # 7th bit
    assert ident.id_of(0) == 271 and ident.states[0].source == "prefix"
    assert list(make(DEMO_IDS, bits=9).prefix_bits.values()) == [6]  # default margin 2


def test_explicit_min_prefix_bits_replaces_the_derived_value() -> None:
    ident = make(DEMO_IDS, bits=9, min_prefix_bits=4, prefix_margin_bits=3)
    assert list(ident.prefix_bits.values()) == [4]
    feed(ident, symbols(271, 9)[:5])
    assert ident.id_of(0) == 271


def test_a_dense_site_identifies_from_full_packets_only() -> None:
    ids = list(range(0, 16, 1))[:12]  # 12 of 16 4-bit IDs: 2^4 < 12 * 4
    ident = make(ids, bits=4)
    assert list(ident.prefix_bits.values()) == [6]
    n = feed(ident, symbols(0b1010, 4)[:-1])  # every bit but the last
    assert ident.id_of(0) is None
    feed(ident, symbols(0b1010, 4)[-1:], start=n)
    assert ident.id_of(0) == 0b1010 and ident.states[0].source == "packet"


class WarmingDecoder(ScriptedDecoder):
    """A scripted decoder that reports its own warm-up and header position, as RUPSOOK does."""

    warmup_samples = 4

    def push(self, x: float) -> list[Det]:
        if x == 500:
            self.head = self.n
        return super().push(x)

    def header_start(self) -> int | None:
        return None if self.partial is None else self.head

    def reset(self) -> None:
        super().reset()
        self.n = 0


def test_warm_up_default_depends_on_the_decoder_and_an_explicit_one_counts_the_header_run() -> None:
    from ringdot.errors import RingdotError
    from ringdot.vision.identifier import DEFAULT_WARMUP_SAMPLES

    g = CodingGroup("rupsook", 4, "long", "ring", frozenset([0b1010, 0b0110, 0b0111]))

    def ident_with(factory, **cfg) -> Identifier:
        return Identifier([g], IdentifierConfig(min_prefix_bits=2, **cfg), decoder_factory=factory)

    # A decoder that handles its own warm-up reports no header before it: nothing is added.
    ident = ident_with(WarmingDecoder)
    feed(ident, symbols(0b1010, 4)[:3])
    assert ident.id_of(0) == 0b1010 and ident.states[0].source == "prefix"
    # Other decoders: a packet must start DEFAULT_WARMUP_SAMPLES samples after creation.
    ident = ident_with(ScriptedDecoder)
    n = feed(ident, [0] * (DEFAULT_WARMUP_SAMPLES - 1) + symbols(0b1010, 4)[:3])
    assert ident.id_of(0) is None
    feed(ident, [0] + symbols(0b1010, 4)[:3], start=n)
    assert ident.id_of(0) == 0b1010
    # Explicit: the header run itself must start at sample n or later (decoder.header_start()).
    ident = ident_with(WarmingDecoder, warmup_samples=4)
    n = feed(ident, [0, 0, 0] + symbols(0b1010, 4)[:3])  # header at index 3
    assert ident.id_of(0) is None
    feed(ident, symbols(0b1010, 4)[3:] + symbols(0b1010, 4)[:1], start=n)  # the full packet
    assert ident.id_of(0) == 0b1010 and ident.states[0].source == "packet"
    ident = ident_with(WarmingDecoder, warmup_samples=4)
    feed(ident, [0, 0, 0, 0] + symbols(0b1010, 4)[:3])  # header at index 4
    assert ident.id_of(0) == 0b1010 and ident.states[0].source == "prefix"
    with pytest.raises(RingdotError):
        IdentifierConfig(warmup_samples=-1)


def test_mirror_track_start_gives_no_provisional_id_with_the_real_decoder() -> None:
    """The demo's track 31 (mirror image of beacon 88): its first intensities made RUPSOOK report a
    false header before its threshold window was full, and the bits after it (1000) were unique to
    271. Even with the lax rules of the time (2 bits, no warm-up) no ID may follow."""
    from ringdot.protocol import make_decoder

    samples = [754, 1081, 926, 951, 2766, 2562, 2761, 2625, 991, 1024, 2819]
    g = CodingGroup("rupsook", 9, "long", "ring_dot", frozenset(DEMO_IDS))
    for cfg in (IdentifierConfig(min_prefix_bits=2, warmup_samples=0), IdentifierConfig()):
        ident = Identifier([g], cfg, decoder_factory=make_decoder)
        for f, x in enumerate(samples):
            tr = SimpleNamespace(track_id=31, blob=blob_of(x))
            ident.update(138 + f, (138 + f) / 30, [tr])
            assert ident.id_of(31) is None
        assert ident.states[31].decoders[g.key].decoder.partial_bits() is None
        assert ident.counts()["prefix"] == 0
