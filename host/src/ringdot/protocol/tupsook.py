"""TUPSOOK (dissertation §4): X/Y keys (ring on / dot on), Manchester 1 = XY, 0 = YX, header/footer
YXXXY.

Encoder: SPEC §3.2. Decoder (size-ratio rule with γ, header/footer checks, inversion): SPEC §6.5.3.
"""

from __future__ import annotations

from collections import deque

from ringdot.errors import RingdotError
from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import Decoder, Detection, default_confirm
from ringdot.protocol.packet import Wave, id_bits

HEADER = "YXXXY"
INVERTED_HEADER = "XYYYX"
MANCHESTER = {1: "XY", 0: "YX"}


def packet_length(bits: int) -> int:
    return len(HEADER) + 2 * bits


def encode_symbols(beacon_id: int, bits: int) -> str:
    return HEADER + "".join(MANCHESTER[x] for x in id_bits(beacon_id, bits))


# ----------------------------------------------------------------------------------------------
# decoder


class TupsookDecoder:
    """Streaming TUPSOOK decoder (dissertation §4.2, SPEC §6.5.3); input: blob area per frame.

    Symbol rule: s_{k−1} > γ s_k → Y, γ s_{k−1} < s_k → X, otherwise the previous symbol (or, with a
    fixed ``threshold``, X when s ≥ threshold). A packet is header, B pairs, footer over 2B + 10
    symbols with header == footer ∈ {YXXXY, XYYYX} (XYYYX flips the bit meaning) and no XX/YY pair.
    With ``check_levels`` the X frames of the packet must all be larger than its Y frames; off by
    default: under motion the blob sizes change within a packet (a close pass), which the γ rule
    of §4.2 tolerates and a global two-level check does not.
    ``confirm`` consecutive identical packets report the ID.
    """

    def __init__(
        self,
        bits: int,
        *,
        gamma: float = 1.25,
        threshold: float | None = None,
        confirm: int | None = None,
        check_levels: bool = False,
    ) -> None:
        if not gamma > 1.0:
            raise RingdotError(f"gamma must be greater than 1, got {gamma!r}")
        self.bits = bits
        self.gamma = float(gamma)
        self.threshold = threshold
        self.m = packet_length(bits)
        self.confirm = default_confirm(self.m, bits) if confirm is None else int(confirm)
        if self.confirm < 1:
            raise RingdotError(f"confirm must be at least 1, got {confirm!r}")
        self.check_levels = check_levels
        self.span = self.m + len(HEADER)  # symbols from a header to the end of the footer
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.prev_area: float | None = None
        self.prev_sym: str | None = None
        self.syms: deque[str] = deque(maxlen=self.span)
        self.areas: deque[float] = deque(maxlen=self.span)
        self.last_id: int | None = None
        self.last_at = -1
        self.streak = 0

    def _symbol(self, s: float) -> str | None:
        if self.threshold is not None:
            return "X" if s >= self.threshold else "Y"
        p = self.prev_area
        if p is None:
            return None
        if p > self.gamma * s:
            return "Y"
        if self.gamma * p < s:
            return "X"
        return self.prev_sym

    def push(self, x: float) -> list[Detection]:
        i = self.index
        self.index += 1
        sym = self._symbol(x)
        self.prev_area = x
        self.prev_sym = sym
        if sym is None:
            self.syms.clear()
            self.areas.clear()
            return []
        self.syms.append(sym)
        self.areas.append(x)
        if len(self.syms) < self.span:
            return []
        tail = "".join(self.syms)
        head = tail[:5]
        if head not in (HEADER, INVERTED_HEADER) or tail[-5:] != head:
            return []
        bid = self._data(tail[5:-5], head == INVERTED_HEADER)
        if bid is None or (self.check_levels and not self._levels_ok(tail)):
            self.streak = 0
            self.last_id = None
            return []
        if self.last_id == bid and self.last_at == i - self.m:
            self.streak += 1
        else:
            self.streak = 1
        self.last_id, self.last_at = bid, i
        return [Detection(bid, i)] if self.streak >= self.confirm else []

    def _data(self, data: str, inverted: bool) -> int | None:
        value = 0
        one, zero = ("YX", "XY") if inverted else ("XY", "YX")
        for k in range(0, len(data), 2):
            pair = data[k : k + 2]
            if pair == one:
                value = (value << 1) | 1
            elif pair == zero:
                value <<= 1
            else:
                return None
        return value

    def _levels_ok(self, tail: str) -> bool:
        xs = [a for a, s in zip(self.areas, tail, strict=False) if s == "X"]
        ys = [a for a, s in zip(self.areas, tail, strict=False) if s == "Y"]
        return min(xs) > max(ys)

    def partial_bits(self) -> list[int] | None:
        tail = "".join(self.syms)
        for start in range(len(tail) - 5, -1, -1):
            head = tail[start : start + 5]
            if head in (HEADER, INVERTED_HEADER):
                data = tail[start + 5 :]
                if len(data) > 2 * self.bits:
                    return None
                n = len(data) // 2
                v = self._data(data[: 2 * n], head == INVERTED_HEADER)
                if v is None:
                    return None
                return [(v >> (n - 1 - k)) & 1 for k in range(n)]
        return None


# ----------------------------------------------------------------------------------------------
# registry entry


def make_decoder(
    bits: int,
    header: str = "long",
    *,
    window: int | None = None,
    gamma: float = 1.25,
    threshold: float | None = None,
    **kw,
) -> Decoder:
    """:class:`TupsookDecoder` (``header`` and ``window`` do not apply to TUPSOOK)."""
    return TupsookDecoder(bits, gamma=gamma, threshold=threshold, **kw)


CODING = Coding(
    name="tupsook",
    symbols=lambda beacon_id, bits, header: encode_symbols(beacon_id, bits),
    # X = ring on, Y = dot on, 2n chips each (SPEC §3.2)
    waves=lambda n: {"X": Wave("chips", 2 * n, 1), "Y": Wave("chips", 2 * n, 0)},
    packet_length=lambda bits, header: packet_length(bits),
    # P = T_CAM (eq. 3.2)
    design_timing=lambda fps, bits, header, spb, n: (1.0 / fps, 4 if n is None else n),
    decoder=make_decoder,
    fixed_led_keys="ring_dot",  # SPEC §3.2: TUPSOOK is defined on the X/Y keys
    default_led_keys="ring_dot",
    always_visible=True,
    signal="area",
)
