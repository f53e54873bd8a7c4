"""RUPSOOK (dissertation §5): Manchester H/L symbols, header LHHHL or HHHL, intentional camera slip.

Encoder: SPEC §3.1. Decoder: adaptive threshold (eq. 5.18–5.20), run lengths → symbols (R1–R3),
header and footer framing, and the confirmation rules of SPEC §6.5.2.
"""

from __future__ import annotations

import numpy as np

from ringdot.analysis.spb import default_spb, slip_symbol_period
from ringdot.errors import RingdotError
from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import Decoder, Detection, Window, default_confirm
from ringdot.protocol.packet import Wave, check_bits, id_bits

LONG_HEADER = "LHHHL"
SHORT_HEADER = "HHHL"
#: Manchester, eq. 5.1
MANCHESTER = {0: "LH", 1: "HL"}


def header_symbols(header: str) -> str:
    if header == "long":
        return LONG_HEADER
    if header == "short":
        return SHORT_HEADER
    raise RingdotError(f"header must be 'long' or 'short', got {header!r}")


def packet_length(bits: int, header: str) -> int:
    """M = N_HEAD + 2B (eq. 5.2)."""
    return len(header_symbols(header)) + 2 * bits


def encode_symbols(beacon_id: int, bits: int, header: str) -> str:
    """Header + Manchester data, MSB first. The short header needs LSB = 1 (data ends with L, SPEC
    §3.1)."""
    head = header_symbols(header)
    b = id_bits(beacon_id, bits)
    if header == "short" and b[-1] != 1:
        raise RingdotError(
            "the short RUPSOOK header needs an ID whose least significant bit is 1 "
            f"(data must end with L); id {beacon_id} ends with 0"
        )
    return head + "".join(MANCHESTER[x] for x in b)


# ----------------------------------------------------------------------------------------------
# decoder

_HEAD_RUN = 5  # R3: at least five H samples are the header's HHH


def _run_symbols(level: int, length: int) -> str:
    """R1/R2: 1–2 samples → one symbol, 3–4 → two (the caller handles ≥ 5)."""
    z = "H" if level else "L"
    return z if length <= 2 else z + z


class _Framer:
    """Symbol-level framing shared by the streaming decoder: header, B Manchester pairs, footer,
    confirmation."""

    def __init__(self, bits: int, header: str, confirm: int, max_length_jitter: int) -> None:
        self.bits = bits
        self.header = header
        self.confirm = confirm
        self.jitter = max_length_jitter
        self.seg: list[str] | None = None  # symbols since the last header
        self.head_at = -1
        self.last: tuple[int, int, int] | None = (
            None  # (id, head index, length) of the previous valid packet
        )
        self.streak = 0

    def reset(self) -> None:
        self.seg = None
        self.last = None
        self.streak = 0

    def symbol(self, s: str, at: int) -> Detection | None:
        if s == "X":
            self.reset()
            return None
        if s != "D":
            if self.seg is not None:
                self.seg.append(s)
                if len(self.seg) > 2 * self.bits + 2:
                    self.seg = None  # too long: not a packet; wait for the next header
                    self.streak = 0
                    self.last = None
            return None
        det = None
        if self.seg is not None:
            bid = parse_segment("".join(self.seg), self.bits, self.header)
            if bid is None:
                self.streak = 0
                self.last = None
            else:
                length = at - self.head_at
                if (
                    self.last is not None
                    and self.last[0] == bid
                    and self.last[1] + self.last[2] == self.head_at
                    and abs(self.last[2] - length) <= self.jitter
                ):
                    self.streak += 1
                else:
                    self.streak = 1
                self.last = (bid, self.head_at, length)
                if self.streak >= self.confirm:
                    det = Detection(bid, at)
        self.seg = []
        self.head_at = at
        return det

    def partial_bits(self) -> list[int] | None:
        if self.seg is None or not self.seg or self.seg[0] != "L":
            return None
        out = []
        data = self.seg[1:]
        for i in range(0, len(data) - 1, 2):
            pair = data[i] + data[i + 1]
            if pair == "HL":
                out.append(1)
            elif pair == "LH":
                out.append(0)
            else:
                return None
            if len(out) == self.bits:
                break
        return out


def parse_segment(seg: str, bits: int, header: str) -> int | None:
    """ID from the symbols between two headers (HEAD_H … HEAD_H), or None.

    long: ``L`` + 2B data + ``L`` (the next header's first L); short: ``L`` + 2B data whose last
    symbol is L.
    """
    n = 2 * bits
    if header == "long":
        if len(seg) != n + 2 or seg[0] != "L" or seg[-1] != "L":
            return None
        data = seg[1:-1]
    else:
        if len(seg) != n + 1 or seg[0] != "L":
            return None
        data = seg[1:]
    value = 0
    for i in range(0, n, 2):
        pair = data[i : i + 2]
        if pair == "HL":
            value = (value << 1) | 1
        elif pair == "LH":
            value <<= 1
        else:
            return None
    if header == "short" and not value & 1:
        return None
    return value


class RupsookDecoder:
    """Streaming RUPSOOK decoder (SPEC §6.5.2).

    Threshold: fixed ``threshold`` Q, or adaptive Q0(k) = (max + min)/2 over the last ``window``
    samples (eq. 5.18–5.20); a sample is H when x ≥ Q (and the window's max − min exceeds
    ``min_swing``). Warm-up: W is chosen so that a full window holds both an L and an H sample
    (§5.2); a window of fewer samples may hold one level only, and its midpoint then splits that
    level's noise (the first samples of a new track could chain into a false ≥ 5 H header). So the
    first W − 1 samples after creation or :meth:`reset` are held back and classified together with
    sample W − 1, all against Q0(W − 1), the threshold of the first full window (which contains
    them); nothing is decided before. Runs: 1–2 → one symbol, 3–4 → two, ≥ 5 H → header
    (reported at the fifth sample), ≥ 5 L → break (R1–R3). Framing: header, L, B Manchester pairs
    (eq. 5.1), [L], next header; ``confirm`` consecutive identical packets whose sample lengths
    differ by at most ``max_length_jitter``.
    """

    def __init__(
        self,
        bits: int,
        header: str = "long",
        *,
        window: int = 10,
        threshold: float | None = None,
        confirm: int | None = None,
        min_swing: float = 0.0,
        max_length_jitter: int = 2,
    ) -> None:
        header_symbols(header)
        self.bits = bits
        self.header = header
        self.threshold = threshold
        self.window = Window(window)
        self.min_swing = float(min_swing)
        m = packet_length(bits, header)
        self.confirm = default_confirm(m, bits) if confirm is None else int(confirm)
        if self.confirm < 1:
            raise RingdotError(f"confirm must be at least 1, got {confirm!r}")
        self.framer = _Framer(bits, header, self.confirm, int(max_length_jitter))
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.window.clear()
        self.held: list[float] = []
        """Warm-up samples not classified yet (the window is not full)."""
        self.run_level = -1
        self.run_len = 0
        self.framer.reset()

    @property
    def warmup_samples(self) -> int:
        """Samples after creation or :meth:`reset` before the first level decision: W − 1 with the
        adaptive threshold, 0 with a fixed one. A header is reported no earlier than this."""
        return 0 if self.threshold is not None else self.window.size - 1

    def _is_high(self, x: float, lo: float, hi: float) -> int:
        if hi - lo <= self.min_swing:
            return 0
        return 1 if x >= (hi + lo) / 2 else 0  # eq. 5.20

    def push(self, x: float) -> list[Detection]:
        if self.threshold is not None:
            return self._step(1 if x >= self.threshold else 0)
        win = self.window
        win.push(x)
        if len(win.buf) < win.size:  # warm-up: no valid Q0 yet (eq. 5.18–5.19 need W samples)
            self.held.append(x)
            return []
        lo, hi = win.range()
        out: list[Detection] = []
        if self.held:
            for h in self.held:
                out += self._step(self._is_high(h, lo, hi))
            self.held = []
        out += self._step(self._is_high(x, lo, hi))
        return out

    def _step(self, lev: int) -> list[Detection]:
        """Advance the run machine (R1–R3) by one classified sample."""
        i = self.index
        self.index += 1
        out: list[Detection] = []
        fr = self.framer
        if lev == self.run_level:
            self.run_len += 1
            if self.run_len == _HEAD_RUN:
                d = fr.symbol("D" if lev else "X", i)
                if d is not None:
                    out.append(d)
            return out
        if self.run_level >= 0 and self.run_len < _HEAD_RUN:
            for s in _run_symbols(self.run_level, self.run_len):
                fr.symbol(s, i)
        self.run_level = lev
        self.run_len = 1
        return out

    def partial_bits(self) -> list[int] | None:
        return self.framer.partial_bits()

    def header_start(self) -> int | None:
        """Index of the first sample of the ≥ 5 H run (the header) that began the packet now being
        received, or None before the first header."""
        if self.framer.seg is None:
            return None
        return self.framer.head_at - (_HEAD_RUN - 1)


def decode_rupsook_batch(
    samples: np.ndarray,
    bits: int,
    *,
    header: str = "long",
    window: int = 10,
    threshold: float | None = None,
    confirm: int | None = None,
    min_swing: float = 0.0,
    max_length_jitter: int = 2,
    with_segments: bool = False,
):
    """Vectorized RUPSOOK decoding with the same rules and results as :class:`RupsookDecoder`.

    With ``with_segments`` also returns the list of (id or None, head index, next head index) of
    every segment between consecutive headers (used by the PER map).
    """
    from numpy.lib.stride_tricks import sliding_window_view

    bits = check_bits(bits)
    header_symbols(header)
    x = np.asarray(samples, dtype=np.float64).reshape(-1)
    m = packet_length(bits, header)
    k_conf = default_confirm(m, bits) if confirm is None else int(confirm)
    if k_conf < 1:
        raise RingdotError(f"confirm must be at least 1, got {confirm!r}")
    n = x.size
    if n == 0:
        return ([], []) if with_segments else []
    if threshold is not None:
        lev = x >= threshold
    else:
        w = int(window)
        if w < 1:
            raise RingdotError(f"window must be a positive integer, got {window!r}")
        if n < w:  # still in the warm-up: nothing is classified (see RupsookDecoder)
            return ([], []) if with_segments else []
        view = sliding_window_view(x, w)
        # the first W − 1 samples use the first full window's range (warm-up)
        hi = np.concatenate([np.full(w - 1, view[0].max()), view.max(axis=1)])
        lo = np.concatenate([np.full(w - 1, view[0].min()), view.min(axis=1)])
        lev = (x >= (hi + lo) / 2) & ((hi - lo) > min_swing)  # eq. 5.18–5.20
    lev = lev.astype(np.int8)
    # runs
    starts = np.flatnonzero(np.concatenate([[1], np.diff(lev) != 0]))
    lengths = np.diff(np.concatenate([starts, [n]]))
    levels = lev[starts]
    ends = starts + lengths  # index of the first sample of the next run (== n for the last run)
    sym_chars: list[str] = []
    sym_idx: list[int] = []
    last = starts.size - 1
    for r, (st, ln, lv, en) in enumerate(
        zip(starts.tolist(), lengths.tolist(), levels.tolist(), ends.tolist(), strict=False)
    ):
        if ln >= _HEAD_RUN:
            sym_chars.append("D" if lv else "X")
            sym_idx.append(st + _HEAD_RUN - 1)
        elif r != last:
            s = _run_symbols(lv, ln)
            sym_chars.extend(s)
            sym_idx.extend([en] * len(s))
    s = "".join(sym_chars)
    idx = np.asarray(sym_idx, dtype=np.int64)
    marks = [i for i, ch in enumerate(s) if ch in "DX"]
    dets: list[Detection] = []
    segs = []
    prev: tuple[int, int, int] | None = None
    streak = 0
    for a, b in zip(marks, marks[1:], strict=False):
        if s[a] == "X":
            prev, streak = None, 0
            continue
        if s[b] == "X":
            prev, streak = None, 0
            continue
        seg = s[a + 1 : b]
        bid = parse_segment(seg, bits, header)
        h0, h1 = int(idx[a]), int(idx[b])
        segs.append((bid, h0, h1))
        if bid is None:
            prev, streak = None, 0
            continue
        length = h1 - h0
        if (
            prev is not None
            and prev[0] == bid
            and prev[1] + prev[2] == h0
            and abs(prev[2] - length) <= max_length_jitter
        ):
            streak += 1
        else:
            streak = 1
        prev = (bid, h0, length)
        if streak >= k_conf:
            dets.append(Detection(bid, h1))
    return (dets, segs) if with_segments else dets


# ----------------------------------------------------------------------------------------------
# registry entry

_WAVES = {"H": Wave("chips", 1, 1), "L": Wave("chips", 1, 0)}


def slip_design_timing(
    fps: float, bits: int, header: str, spb: float | None, carrier_n: int | None
) -> tuple[float, int]:
    """T_B = T_CAM / (M + c), c = 2 / spb (eq. 5.3, 5.21); spb defaults to the c_opt design
    (:func:`ringdot.analysis.spb.default_spb`). The service patterns run at this timing too."""
    m = packet_length(bits, header)
    if spb is None:
        spb = default_spb(fps, m)
    return slip_symbol_period(fps, m, spb), 4 if carrier_n is None else carrier_n


def make_decoder(
    bits: int,
    header: str = "long",
    *,
    window: int = 10,
    gamma: float | None = None,
    threshold: float | None = None,
    **kw,
) -> Decoder:
    """:class:`RupsookDecoder` (``gamma`` is a TUPSOOK parameter, accepted and unused). The
    frame-rate-adaptive decoder: :func:`ringdot.protocol.decoder.make_decoder` with
    ``rate_adaptive=True``."""
    return RupsookDecoder(bits, header, window=window, threshold=threshold, **kw)


CODING = Coding(
    name="rupsook",
    symbols=encode_symbols,
    waves=lambda carrier_n: _WAVES,
    packet_length=packet_length,
    design_timing=slip_design_timing,
    decoder=make_decoder,
    batch_decode=decode_rupsook_batch,
    headers=("long", "short"),
    default_led_keys="ring_dot",
)
