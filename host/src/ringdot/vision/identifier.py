"""Beacon identifier (dissertation §1.4 "Beacon identifier", §4.2; Lookup paper §III-B code
detection).

Every track runs one protocol decoder per coding used in the site
(``ringdot.protocol.make_decoder``), fed with one scalar per frame:

- TUPSOOK carries the data in the blob **area** (X = ring on is the larger blob, the size-ratio rule
  γ of §4.2);
- RUPSOOK and the single-LED codings are fed the summed blob **intensity**. With ring/dot keys this
  is the "ring/dot-weighted" value: X (ring on) integrates the larger LED, so X > Y as with the
  area, but unlike the area the sum stays proportional to the LED's on-fraction during the exposure.
  The area of a thresholded blob saturates (a ring lit for a fifth of the exposure already passes
  the threshold Q), which widens RUPSOOK's unsafe interval λ (eq. 5.13–5.15) at exposure boundaries;
  the linear sum keeps the adaptive threshold (eq. 5.18–5.20) at the 50 % on-fraction;
- beacons that are never dark (``led_keys: ring_dot``, and TUPSOOK) reset their decoders on a frame
  where the track is not seen (an occlusion: the sample cannot be guessed); for single-LED codings
  (``both`` / ``ring``) such a frame is a dark sample and is fed as 0.

Identification:

- **full packet**: the decoder reports an ID; IDs that are not in the site are counted and ignored.
- **prefix**: as soon as the bits received after a header (``decoder.partial_bits()``) are the
  leading bits of exactly one known ID, and there are enough of them that the match is unlikely to
  be a coincidence, the track is identified provisionally; the prefix database is a table per
  prefix length of prefix value -> IDs, built once from the site. A prefix has no framing check:
  after a false header (noise, a reflection, a track that starts mid-packet) its bits are random,
  and k random bits are the prefix of one of N known IDs with probability ≤ N · 2^-k. So a prefix
  names an ID only when 2^k ≥ N · 2^margin, i.e. k ≥ ⌈log2 N + margin⌉ (N: IDs of that coding
  group in the site; margin ``prefix_margin_bits``, default 2: at most 1 in 4 false headers
  becomes a false provisional ID, which the next full packet corrects, whatever the site size).
  Examples with margin 2: 12 IDs → k ≥ 6 (margin 3: 7), 8 IDs → 5, 1 ID → 2, 200 IDs → 10,
  more than 9-bit IDs have: such a site identifies from full packets only. (Margin 3 would need
  all 6 bits of the 8-ID site of tests/test_decode_system.py, which then misses beacons within
  its 2 s with two dropped frames.) ``min_prefix_bits`` replaces the derived value when given.
  Moreover the header must have been seen after the decoder's warm-up. A decoder that handles
  its own warm-up (it has ``warmup_samples``: adaptive RUPSOOK decides no level before its window
  of W samples, eq. 5.18–5.20, is full, and then classifies the first W − 1 samples against that
  window) reports no header before it, so nothing is added by default; for other decoders a
  packet must start ``DEFAULT_WARMUP_SAMPLES`` = 10 samples after creation or a reset. An
  explicit ``warmup_samples`` = n requires the whole header run to start at sample n or later
  (RUPSOOK: ``decoder.header_start()``). No prefix is used (by default) when the site mixes
  codings.
- **confirmation**: an ID counts as confirmed after ``confirm_packets`` full packets agreeing with
  it in a row: no packet of another ID (known or not) between them, and each within
  ``confirm_gap_packets`` packet periods of the one before (:func:`packet_frames`). Votes collected
  over a track's whole life do not confirm: a noise track (three-level noise, a beacon sampled in
  an outage) yields a false packet now and then, and two of them name the same known ID sooner or
  later.
- **conflicts on one track**: every full packet is a vote; the track's ID is the one with most votes
  (a provisional prefix ID has no vote and yields to the first packet that disagrees). Each change
  is reported as an event.
- **two tracks with one ID** (e.g. a mirror reflection, or a split blob): the track with the larger
  fraction of agreeing packets keeps it, ties broken by the brighter track (a reflection is dimmer
  than its beacon), then by the earlier identification; the other shows no ID and the clash is
  reported.
- **frame times and dropped frames**: the frame-rate-adaptive RUPSOOK decoder (the default,
  ``IdentifierConfig.rate_adaptive``) is given every sample with its frame time; it estimates the
  beacon's symbol rate as the camera clock sees it (eq. 5.3–5.4, 5.23) and places each sample at
  its phase, so a dropped frame or an occluded sample is a gap in the times and nothing is reset.
  The run-length RUPSOOK rules and the one-sample-per-symbol codings assume one sample per frame
  period, so those decoders are reset on a dropped frame reported by the frame source (the IDs
  already found are kept; the tracker bridges the gap with its prediction).
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

from ringdot.errors import RingdotError
from ringdot.protocol.decoder import make_decoder
from ringdot.protocol.registry import get_coding
from ringdot.protocol.timing import DEFAULT_FPS
from ringdot.vision.tracker import Track

QUALITY_SAMPLES = 64
"""Aperture samples a track's signal quality is measured over (about two packets)."""
DEFAULT_WARMUP_SAMPLES = 10
"""Warm-up for decoders that do not report their own (``warmup_samples``), about one window W."""


class Decoder(Protocol):
    """What the identifier needs from a ``ringdot.protocol`` decoder."""

    def push(self, x: float) -> list[Any]: ...

    def partial_bits(self) -> list[int] | None: ...

    def reset(self) -> None: ...


def prefix_bits_needed(n_ids: int, margin_bits: float = 2.0) -> int:
    """Shortest prefix k with 2^k ≥ ``n_ids`` · 2^``margin_bits``: k random bits then match the
    prefix of one of the ``n_ids`` known IDs with probability ≤ 2^-margin (union bound)."""
    if n_ids < 1:
        raise RingdotError("prefix rule: expected at least one known ID")
    # round away float noise of log2 (2^k exactly equal to the bound is enough)
    return max(1, math.ceil(round(math.log2(n_ids) + margin_bits, 9)))


DecoderFactory = Callable[..., Decoder]


@dataclass(frozen=True)
class CodingGroup:
    """The beacons of a site that share one coding configuration, and their IDs (the known-ID
    database).
    """

    coding: str
    bits: int
    header: str = "long"
    led_keys: str = "ring_dot"
    ids: frozenset[int] = frozenset()
    fps: float | None = None
    """Nominal camera frame rate the beacons' timing is designed for (None: the coding default)."""
    symbol_period_s: float | None = None
    """The beacons' nominal symbol period T_B (None: the coding's design for ``fps``)."""
    hf_period_s: float | None = None
    """Period of the beacons' HF header (UPSOOK/UFSOOK, eq. 3.4), None: unknown."""
    exposure_s: float | None = None
    """The camera's exposure S (None: unknown); with ``hf_period_s`` it sets how far apart HF
    header samples may be (:func:`ringdot.protocol.upsook.header_spread`)."""

    @property
    def always_visible(self) -> bool:
        """The beacon never goes dark (ring/dot keys): a frame without its blob is an occlusion, not
        data.
        """
        return get_coding(self.coding).always_visible or self.led_keys == "ring_dot"

    @property
    def signal(self) -> str:
        """Per-frame scalar fed to the decoder: ``"area"`` or ``"intensity"``."""
        return get_coding(self.coding).signal

    @property
    def key(self) -> tuple[str, int, str, str]:
        return (self.coding, self.bits, self.header, self.led_keys)


def packet_frames(group: CodingGroup) -> float:
    """Frames between two packets of one beacon of ``group`` at the nominal rate: each frame
    advances the sampled point of the packet by T_CAM/T_sym symbols modulo M (RUPSOOK: c, eq.
    5.3–5.4; UPSOOK/TUPSOOK: 1; UFSOOK: ½), so a packet of M symbols takes M / that frames."""
    fps = group.fps or DEFAULT_FPS
    coding = get_coding(group.coding)
    m = coding.packet_length(group.bits, group.header)
    period = group.symbol_period_s
    if period is None:
        period = coding.design_timing(fps, group.bits, group.header, None, None)[0]
    advance = (1.0 / (fps * period)) % m
    if advance < 1e-6 or m - advance < 1e-6:  # a frame-synchronous design: one sample per packet
        return float(m)
    return m / min(advance, m - advance)


class PrefixDatabase:
    """Known IDs of one coding group indexed by their leading bits (MSB first, as transmitted)."""

    def __init__(self, ids: Iterable[int], bits: int) -> None:
        self.bits = bits
        self.ids = frozenset(int(i) for i in ids)
        self._table: list[dict[int, list[int]]] = []
        for length in range(bits + 1):
            table: dict[int, list[int]] = {}
            for i in sorted(self.ids):
                table.setdefault(i >> (bits - length), []).append(i)
            self._table.append(table)

    def matches(self, prefix: list[int]) -> list[int]:
        """IDs whose first ``len(prefix)`` bits equal ``prefix`` (empty when longer than the ID)."""
        if len(prefix) > self.bits:
            return []
        value = 0
        for b in prefix:
            value = (value << 1) | (1 if b else 0)
        return self._table[len(prefix)].get(value, [])

    def unique(self, prefix: list[int]) -> int | None:
        m = self.matches(prefix)
        return m[0] if len(m) == 1 else None


@dataclass(frozen=True)
class IdentifierConfig:
    confirm_packets: int = 2
    """k: full packets agreeing with an ID in a row before it counts as confirmed."""
    confirm_gap_packets: float = 2.5
    """Largest distance, in packet periods (:func:`packet_frames`), between two packets of one
    confirmation chain: one packet lost to a bit error or an occlusion may lie between them."""
    use_prefix: bool = True
    """Identify from a unique prefix before the full packet (known-ID database)."""
    prefix_with_mixed_codings: bool = False
    """Allow prefix identification when the site uses more than one coding. Off by default:
    every track runs every coding's decoder, and a decoder fed another coding's signal finds false
    headers now and then; a prefix has no framing check to catch that (a full packet has header,
    footer, length and Manchester checks), so with mixed codings only full packets identify."""
    min_prefix_bits: int | None = None
    """Shortest prefix accepted for a provisional identification. None: derived per coding group
    from the site, ``prefix_bits_needed(len(ids), prefix_margin_bits)`` (12 IDs → 6 bits)."""
    prefix_margin_bits: float = 2.0
    """Margin of the derived prefix rule 2^k ≥ N · 2^margin: at most 2^-margin of the false headers
    yield a false provisional ID."""
    warmup_samples: int | None = None
    """A prefix counts only for a packet whose header run started at least this many samples after
    the decoder was created or reset. None: 0 for a decoder that handles its own warm-up (has a
    ``warmup_samples`` attribute, as adaptive RUPSOOK: W − 1 samples during which it decides
    nothing), else ``DEFAULT_WARMUP_SAMPLES``. Full packets are not affected (their framing is
    checked). (Requiring RUPSOOK headers to start after its W − 1 = 9 warm-up samples delays the
    first fix of the 4 s demo render of tests/test_demo_run_cli.py by 8 frames and showed no false
    ID it would have prevented.)"""
    decoder_confirm: int = 1
    """Consecutive packets the protocol decoder itself needs before it reports an ID. The identifier
    confirms IDs on its own (``confirm_packets``) and shows an ID from the first valid packet, so 1.
    """
    decoder_options: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments for ``make_decoder`` (e.g. ``window=10, gamma=1.25``)."""
    aperture_signal: bool = True
    """Intensity codings are fed each track's integrated intensity in a fixed aperture
    (:mod:`ringdot.vision.aperture`, computed by the pipeline) in every frame, blob or no blob, so
    a beacon whose dimmer symbols fall below the detection threshold is still decoded. False: the
    blob's own intensity sum (0 / a gap when no blob was found)."""
    rate_adaptive: bool = True
    """RUPSOOK tracks decode with the frame-rate-adaptive decoder
    (:mod:`ringdot.protocol.rate_adaptive`): it measures each beacon's sampling rate from the
    track's samples and frame times, so camera frame-rate errors of a few per cent, beacon clock
    errors and dropped frames (a gap in the times, not a reset) do not stop decoding. It reports
    full packets only (no prefix). False: the run-length decoder of SPEC §6.5.2 with prefix
    identification, which needs SPB within its band (about ±0.2 % frame-rate error at 30 fps)
    and resets on a dropped frame, but can name a beacon within the first packet."""

    def __post_init__(self) -> None:
        if self.confirm_packets < 1:
            raise RingdotError("identifier confirm_packets: expected >= 1")
        if not (math.isfinite(self.confirm_gap_packets) and self.confirm_gap_packets >= 1):
            raise RingdotError("identifier confirm_gap_packets: expected a number >= 1")
        if self.min_prefix_bits is not None and self.min_prefix_bits < 1:
            raise RingdotError("identifier min_prefix_bits: expected >= 1")
        if not (math.isfinite(self.prefix_margin_bits) and self.prefix_margin_bits >= 0):
            raise RingdotError("identifier prefix_margin_bits: expected a number >= 0")
        if self.warmup_samples is not None and self.warmup_samples < 0:
            raise RingdotError("identifier warmup_samples: expected >= 0")


@dataclass
class IdentityEvent:
    """What the identifier reports: identification, confirmation, conflict or duplicate."""

    frame: int
    track: int
    kind: str
    """``"prefix"``, ``"packet"``, ``"confirmed"``, ``"conflict"``, ``"duplicate"``,
    ``"unknown_id"``.
    """
    id: int | None
    other: int | None = None
    """Conflict: the previous ID; duplicate: the track that keeps the ID."""


@dataclass
class DecoderChannel:
    """One decoder of one track, with the bookkeeping the prefix rule needs."""

    decoder: Decoder
    samples: int = 0
    """Samples pushed since creation or the last reset."""
    header_at: int = -1
    """``samples`` when the packet now being received started (its partial bits restarted)."""
    partial_len: int = -1

    def reset(self) -> None:
        self.decoder.reset()
        self.samples = 0
        self.header_at = -1
        self.partial_len = -1


@dataclass
class TrackIdentity:
    """Identification state of one track."""

    track: int
    decoders: dict[tuple, DecoderChannel]
    id: int | None = None
    source: str | None = None
    """``"prefix"`` or ``"packet"``."""
    votes: Counter = field(default_factory=Counter)
    packets: int = 0
    first_frame: int | None = None
    first_t: float | None = None
    shown: bool = True
    """False while another track holds the same ID."""
    brightness: float = 0.0
    """Running mean of the summed intensity over the frames where the track was seen."""
    recent: deque = field(default_factory=lambda: deque(maxlen=QUALITY_SAMPLES))
    """The last aperture intensities (``aperture_signal``)."""
    signal_noise: float = 0.0
    """The aperture's noise σ·(2r + 1) in the latest frame."""

    @property
    def signal_quality(self) -> float:
        """Swing of :attr:`recent` in units of the aperture's noise (an SNR; decoding needs the
        two levels apart by several noise units, about 10 and more is clean)."""
        if len(self.recent) < 2:
            return 0.0
        swing = max(self.recent) - min(self.recent)
        return swing / self.signal_noise if self.signal_noise > 0 else math.inf

    seen_frames: int = 0
    chain_id: int | None = None
    """ID of the latest full packet, and how many packets in a row agreed with it
    (:attr:`chain_len`, the last at frame :attr:`chain_frame`)."""
    chain_len: int = 0
    chain_frame: int = -1
    confirmed_ids: set[int] = field(default_factory=set)
    """IDs confirmed on this track (a chain of ``confirm_packets``)."""

    @property
    def confirmations(self) -> int:
        return self.votes[self.id] if self.id is not None else 0

    @property
    def consistency(self) -> float:
        """Fraction of the track's full packets that agree with its ID (1 before any packet)."""
        return self.confirmations / self.packets if self.packets else 1.0


def _decoded_id(det: Any) -> int:
    return int(det.id if hasattr(det, "id") else det[0])


class Identifier:
    """Per-track decoding and ID bookkeeping; :meth:`update` once per frame, after the tracker."""

    def __init__(
        self,
        groups: Iterable[CodingGroup],
        config: IdentifierConfig | None = None,
        decoder_factory: DecoderFactory | None = None,
    ) -> None:
        self.groups = list(groups)
        if not self.groups:
            raise RingdotError("identifier: the site defines no beacons to identify")
        self.config = config or IdentifierConfig()
        self._factory = decoder_factory or make_decoder
        self._prefix = {g.key: PrefixDatabase(g.ids, g.bits) for g in self.groups}
        self._packet_frames = {g.key: packet_frames(g) for g in self.groups}
        self.prefix_bits: dict[tuple, int] = {
            g.key: (
                self.config.min_prefix_bits
                if self.config.min_prefix_bits is not None
                else prefix_bits_needed(max(1, len(g.ids)), self.config.prefix_margin_bits)
            )
            for g in self.groups
        }
        """Coding group key -> shortest prefix that may name an ID (more than the group's bits:
        prefixes are never used for it)."""
        self._all_ids = frozenset().union(*(g.ids for g in self.groups))
        self._prefix_enabled = self.config.use_prefix and (
            len(self.groups) == 1 or self.config.prefix_with_mixed_codings
        )
        self.states: dict[int, TrackIdentity] = {}
        self._signals: dict[int, float] | None = None
        self.events: list[IdentityEvent] = []
        self.unknown_ids = 0
        self.first_identified: dict[int, tuple[int, float]] = {}
        """ID -> (frame, t) of its first identification on any track. An identification withdrawn by
        a conflict (a wrong prefix) is removed again, so only IDs that held count."""
        self._first_by: dict[int, int] = {}

    # -- bookkeeping -------------------------------------------------------------------------
    def _new_state(self, track: int) -> TrackIdentity:
        decs = {}
        for g in self.groups:
            opts = dict(self.config.decoder_options)
            if self.config.rate_adaptive and g.coding == "rupsook":
                opts["rate_adaptive"] = True
                if g.fps is not None:
                    opts.setdefault("fps", g.fps)
                if g.symbol_period_s is not None:
                    opts.setdefault("symbol_period_s", g.symbol_period_s)
            if get_coding(g.coding).hf_header and g.exposure_s and g.hf_period_s:
                opts.setdefault("exposure_s", g.exposure_s)
                opts.setdefault("hf_period_s", g.hf_period_s)
            try:
                dec = self._factory(
                    g.coding, g.bits, header=g.header, confirm=self.config.decoder_confirm, **opts
                )
            except TypeError:  # a decoder without the ``confirm`` option
                dec = self._factory(g.coding, g.bits, header=g.header, **opts)
            decs[g.key] = DecoderChannel(dec)
        return TrackIdentity(track=track, decoders=decs)

    def reset_decoders(self) -> None:
        """Reset every decoder that counts samples, not time (a dropped frame); a decoder that
        takes frame times (``takes_time``) sees the gap in the times and keeps its state. The IDs
        found so far stay."""
        for st in self.states.values():
            for ch in st.decoders.values():
                if not getattr(ch.decoder, "takes_time", False):
                    ch.reset()

    def forget(self, tracks: Iterable[Track]) -> None:
        for tr in tracks:
            self.states.pop(tr.track_id, None)

    def id_of(self, track: int) -> int | None:
        """The ID shown for a track (None when unidentified or yielding to another track)."""
        st = self.states.get(track)
        return st.id if st is not None and st.shown else None

    # -- per frame ---------------------------------------------------------------------------
    def update(
        self,
        frame: int,
        t: float,
        tracks: Iterable[Track],
        signals: dict[int, float] | None = None,
        signal_noise: dict[int, float] | None = None,
    ) -> None:
        """Feed this frame's scalar of every live track to its decoders and update the IDs.
        ``signals``: track -> aperture intensity (``aperture_signal``), used by the intensity
        codings in place of the blob's sum; ``signal_noise``: track -> the aperture's noise
        (for :attr:`TrackIdentity.signal_quality`)."""
        self._signals = signals if self.config.aperture_signal else None
        live = set()
        for tr in tracks:
            live.add(tr.track_id)
            st = self.states.get(tr.track_id)
            if st is None:
                st = self.states[tr.track_id] = self._new_state(tr.track_id)
            if tr.blob is not None:
                st.seen_frames += 1
                st.brightness += (tr.blob.intensity_sum - st.brightness) / st.seen_frames
            if self._signals is not None and tr.track_id in self._signals:
                st.recent.append(self._signals[tr.track_id])
                st.signal_noise = (signal_noise or {}).get(tr.track_id, 0.0)
            for g in self.groups:
                self._feed(frame, t, st, g, tr)
        for gone in [k for k in self.states if k not in live]:
            del self.states[gone]
        self._resolve_duplicates(frame)

    def _feed(self, frame: int, t: float, st: TrackIdentity, g: CodingGroup, tr: Track) -> None:
        ch = st.decoders[g.key]
        timed = getattr(ch.decoder, "takes_time", False)
        signals = self._signals
        if signals is not None and g.signal == "intensity" and tr.track_id in signals:
            x = signals[tr.track_id]  # sub-threshold: the aperture is read in every frame
        elif tr.blob is None:
            if g.always_visible:
                if not timed:  # a timed decoder sees the missing sample as a gap in the times
                    ch.reset()
                return
            x = 0.0
        else:
            x = float(tr.blob.area) if g.signal == "area" else tr.blob.intensity_sum
        dets = (ch.decoder.push(x, t) if timed else ch.decoder.push(x)) or ()
        ch.samples += 1
        for det in dets:
            did = _decoded_id(det)
            if did not in self._all_ids:
                self._chain(frame, st, None, g)
                self.unknown_ids += 1
                self.events.append(IdentityEvent(frame, st.track, "unknown_id", did))
                continue
            self._chain(frame, st, did, g)
            self._packet(frame, t, st, did)
        if not self._prefix_enabled:
            return
        bits = ch.decoder.partial_bits()
        n = -1 if bits is None else len(bits)
        if n >= 0 and (ch.partial_len < 0 or n < ch.partial_len):
            ch.header_at = ch.samples  # a new packet started
        ch.partial_len = n
        if st.id is None and n >= self.prefix_bits[g.key] and self._after_warmup(ch):
            pid = self._prefix[g.key].unique(list(bits))
            if pid is not None:
                st.id, st.source = pid, "prefix"
                self._identified(frame, t, st, "prefix")

    def _after_warmup(self, ch: DecoderChannel) -> bool:
        """The header of the packet now being received started after the decoder's warm-up."""
        warm = self.config.warmup_samples
        if warm is None:
            warm = 0 if hasattr(ch.decoder, "warmup_samples") else DEFAULT_WARMUP_SAMPLES
        header_start = getattr(ch.decoder, "header_start", None)
        start = header_start() if header_start is not None else ch.header_at - 1
        return start is not None and start >= warm

    def _identified(self, frame: int, t: float, st: TrackIdentity, kind: str) -> None:
        if st.first_frame is None:
            st.first_frame, st.first_t = frame, t
        self.events.append(IdentityEvent(frame, st.track, kind, st.id))
        self._note_first(frame, t, st)

    def _note_first(self, frame: int, t: float, st: TrackIdentity) -> None:
        if st.id is not None and st.id not in self.first_identified:
            self.first_identified[st.id] = (frame, t)
            self._first_by[st.id] = st.track

    def _chain(self, frame: int, st: TrackIdentity, did: int | None, g: CodingGroup) -> None:
        """Extend or restart the track's confirmation chain with a packet of ``did`` (None: an
        unknown ID, which breaks it)."""
        gap = self.config.confirm_gap_packets * self._packet_frames[g.key]
        if did is not None and did == st.chain_id and frame - st.chain_frame <= gap:
            st.chain_len += 1
        else:
            st.chain_id, st.chain_len = did, 1
        st.chain_frame = frame

    def _packet(self, frame: int, t: float, st: TrackIdentity, did: int) -> None:
        st.packets += 1
        st.votes[did] += 1
        if st.id is None:
            st.id, st.source = did, "packet"
            self._identified(frame, t, st, "packet")
        elif did != st.id:
            leader, n = st.votes.most_common(1)[0]
            if st.source == "prefix" or (leader != st.id and n > st.votes[st.id]):
                old = st.id
                st.id, st.source = (did if st.source == "prefix" else leader), "packet"
                self.events.append(IdentityEvent(frame, st.track, "conflict", st.id, other=old))
                if old is not None and self._first_by.get(old) == st.track:
                    del self.first_identified[old], self._first_by[old]
                self._note_first(frame, t, st)
            else:
                self.events.append(IdentityEvent(frame, st.track, "conflict", st.id, other=did))
        else:
            st.source = "packet"
        if (
            st.id == did
            and st.chain_len >= self.config.confirm_packets
            and did not in st.confirmed_ids
        ):
            st.confirmed_ids.add(did)
            self.events.append(IdentityEvent(frame, st.track, "confirmed", did))

    def _resolve_duplicates(self, frame: int) -> None:
        by_id: dict[int, list[TrackIdentity]] = {}
        for st in self.states.values():
            if st.id is not None:
                by_id.setdefault(st.id, []).append(st)
        for bid, sts in by_id.items():
            if len(sts) == 1:
                sts[0].shown = True
                continue
            ranked = sorted(
                sts,
                key=lambda s: (
                    -s.consistency,
                    -s.brightness,
                    s.first_frame if s.first_frame is not None else 1 << 62,
                    s.track,
                ),
            )
            keeper = ranked[0]
            keeper.shown = True
            for s in ranked[1:]:
                if s.shown:
                    self.events.append(
                        IdentityEvent(frame, s.track, "duplicate", bid, other=keeper.track)
                    )
                s.shown = False

    # -- summaries ---------------------------------------------------------------------------
    def measured_spb(self, track: int) -> float | None:
        """Samples per bit (eq. 5.21) of the beacon on ``track`` as its frame-rate-adaptive
        decoder measures it from the track's own samples (the slip of its latest fold), while
        that decoder is locked on the track's ID; None otherwise."""
        st = self.states.get(track)
        if st is None or st.id is None:
            return None
        for ch in st.decoders.values():
            fit = getattr(ch.decoder, "last_fit", None)
            if fit and fit.get("id") == st.id and getattr(ch.decoder, "locked_rate", None):
                spb = fit.get("spb")
                return float(spb) if spb is not None and math.isfinite(spb) else None
        return None

    def confirmed(self, track: int) -> bool:
        st = self.states.get(track)
        return bool(st and st.id is not None and st.id in st.confirmed_ids)

    def counts(self) -> dict[str, int]:
        c = Counter(e.kind for e in self.events)
        return {
            k: int(c.get(k, 0))
            for k in ("prefix", "packet", "confirmed", "conflict", "duplicate", "unknown_id")
        }
