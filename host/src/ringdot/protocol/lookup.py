"""Lookup coding (Lookup paper §III-B): 1 = full-power 50 % blink at f_LED, 0 = constant half
brightness.

Packet = header 1110 + the B-bit ID; the header may occur only once in the cyclic packet (SPEC
§3.5). Decoder (three-level classification and a run-length state machine): SPEC §6.5.6.
"""

from __future__ import annotations

import math

from ringdot.errors import RingdotError
from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import (
    Detection,
    Window,
    default_confirm,
    threshold_decoder_factory,
)
from ringdot.protocol.packet import Wave, bits_to_id, id_bits

HEADER = "1110"
#: f_LED = 5.5 · f_CAM (165 Hz at 30 fps, aliasing to f_CAM / 2), 25 LED periods per bit
# (Lookup §III-B)
ALIAS_MULTIPLE = 5.5
DEFAULT_CARRIER_N = 25


def packet_length(bits: int) -> int:
    return len(HEADER) + bits


def header_positions(code: str) -> list[int]:
    """Every rotation offset where the cyclic string ``code`` reads the header."""
    doubled = code + code[: len(HEADER) - 1]
    return [i for i in range(len(code)) if doubled[i : i + len(HEADER)] == HEADER]


def is_valid_id(beacon_id: int, bits: int) -> bool:
    """True when the cyclic packet of ``beacon_id`` contains the header only at its start."""
    code = HEADER + "".join(str(b) for b in id_bits(beacon_id, bits))
    return header_positions(code) == [0]


def valid_ids(bits: int) -> list[int]:
    return [i for i in range(1 << bits) if is_valid_id(i, bits)]


def encode_symbols(beacon_id: int, bits: int) -> str:
    code = HEADER + "".join(str(b) for b in id_bits(beacon_id, bits))
    pos = header_positions(code)
    if pos != [0]:
        extra = [p for p in pos if p != 0]
        raise RingdotError(
            f"Lookup id {beacon_id} ({bits} bits) is invalid: its cyclic code {code} "
            f"contains the header {HEADER} again at position {extra[0]}"
        )
    return code


# ----------------------------------------------------------------------------------------------
# decoder

#: samples per bit at the default timing: f_CAM · carrier_n / f_LED = 25 / 5.5
DEFAULT_SAMPLES_PER_BIT = DEFAULT_CARRIER_N / ALIAS_MULTIPLE


class LookupDecoder:
    """Streaming Lookup decoder (SPEC §6.5.6): state machine over oscillating and constant segments.

    Each sample is classified against the range of the last ``window`` samples: within
    ±``band``·range of the middle → C (constant half brightness, bit 0), above/below → H/L (the
    blinking of bit 1, which aliases to f_CAM/2 and alternates H, L, H, …). A segment of k bits
    lasts k·``samples_per_bit`` ± ``tolerance`` samples; anything else (or a non-alternating
    oscillation) clears the bit history. Whenever a segment ends, the last 4 + B bits are looked
    up at any rotation (:meth:`_lookup`, the paper's rule): the one header in them names the ID.
    A fixed
    ``threshold`` replaces the middle of the range (the half-brightness level) in that rule;
    ``samples_per_bit`` is f_CAM·P (25/5.5 at the default timing).
    """

    def __init__(
        self,
        bits: int,
        *,
        samples_per_bit: float = DEFAULT_SAMPLES_PER_BIT,
        threshold: float | None = None,
        confirm: int | None = None,
        window: int | None = None,
        band: float = 0.25,
        tolerance: float = 1.5,
        min_swing: float = 0.0,
    ) -> None:
        if not samples_per_bit > 2 * tolerance:
            raise RingdotError(
                f"samples_per_bit must exceed twice the tolerance ({2 * tolerance}), "
                f"got {samples_per_bit!r}"
            )
        self.bits = bits
        self.spb = float(samples_per_bit)
        self.threshold = threshold
        self.band = float(band)
        self.tol = float(tolerance)
        self.min_swing = float(min_swing)
        m = packet_length(bits)
        self.confirm = default_confirm(m, bits) if confirm is None else int(confirm)
        if self.confirm < 1:
            raise RingdotError(f"confirm must be at least 1, got {confirm!r}")
        size = window if window is not None else int(math.ceil((bits + 5) * self.spb))
        self.window = Window(size)
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.window.clear()
        self.seg_type = ""  # "O" oscillating, "C" constant, "" none
        self.seg_len = 0
        self.seg_last = ""
        self.history: list[int] = []
        self.bitpos = 0
        self.last: tuple[int, int] | None = None  # (id, bit position of its window's end)
        self.streak = 0

    def _invalidate(self) -> None:
        self.history = []
        self.last = None
        self.streak = 0

    def _close(self) -> bool:
        """Turn the finished segment into bits (or invalidate); True when bits were added."""
        if not self.seg_type:
            return False
        k = int(round(self.seg_len / self.spb))
        if k < 1 or abs(self.seg_len - k * self.spb) > self.tol:
            self._invalidate()
            return False
        bit = 1 if self.seg_type == "O" else 0
        self.history.extend([bit] * k)
        self.bitpos += k
        keep = 2 * (self.bits + 8)
        if len(self.history) > keep:
            del self.history[: len(self.history) - keep]
        return True

    def _lookup(self) -> list[Detection]:
        """The last M = 4 + B bits of the history at any rotation (Lookup §III-B): the header
        occurs once in a valid cyclic packet, so any M consecutive bits name the ID. One detection
        per M new bits (windows of the same bits are not counted twice); ``confirm`` windows whose
        IDs agree, M bits apart, report it."""
        m = packet_length(self.bits)
        h = self.history
        if len(h) < m or (self.last is not None and self.bitpos - self.last[1] < m):
            return []
        code = "".join(str(b) for b in h[-m:])
        pos = header_positions(code)
        if len(pos) != 1:
            return []
        window = h[-m:]
        rot = window[pos[0] :] + window[: pos[0]]
        bid = bits_to_id(rot[len(HEADER) :])
        if not is_valid_id(bid, self.bits):
            return []
        if self.last is not None and self.last[0] == bid and self.bitpos - self.last[1] == m:
            self.streak += 1
        else:
            self.streak = 1
        self.last = (bid, self.bitpos)
        return [Detection(bid, self.index - 1)] if self.streak >= self.confirm else []

    def push(self, x: float) -> list[Detection]:
        self.index += 1
        self.window.push(x)
        lo, hi = self.window.range()
        r = hi - lo
        if r <= self.min_swing:
            cls = "N"
        else:
            mid = (hi + lo) / 2 if self.threshold is None else self.threshold
            if abs(x - mid) < self.band * r:
                cls = "C"
            else:
                cls = "H" if x > mid else "L"
        typ = "O" if cls in ("H", "L") else cls
        out: list[Detection] = []
        if typ == "N":
            self._close()
            self._invalidate()
            self.seg_type, self.seg_len = "", 0
            return out
        if typ == self.seg_type:
            if typ == "O" and cls == self.seg_last:
                self._invalidate()  # blinking must alternate
                self.seg_len = 1
            else:
                self.seg_len += 1
        else:
            if self._close():
                out = self._lookup()
            self.seg_type, self.seg_len = typ, 1
        self.seg_last = cls
        return out

    def partial_bits(self) -> list[int] | None:
        h = self.history
        for start in range(len(h) - 4, -1, -1):
            if h[start : start + 4] == [1, 1, 1, 0]:
                data = h[start + 4 :]
                return data[: self.bits] if len(data) <= self.bits else None
        return None


# ----------------------------------------------------------------------------------------------
# registry entry


def design_timing(
    fps: float, bits: int, header: str, spb: float | None, carrier_n: int | None
) -> tuple[float, int]:
    """P = carrier_n / f_LED with f_LED = 5.5 f_CAM (Lookup §III-B)."""
    n = DEFAULT_CARRIER_N if carrier_n is None else carrier_n
    return n / (ALIAS_MULTIPLE * fps), n


# the Lookup window follows from samples_per_bit, not from the front end's RUPSOOK window
make_decoder = threshold_decoder_factory(LookupDecoder)


CODING = Coding(
    name="lookup",
    symbols=lambda beacon_id, bits, header: encode_symbols(beacon_id, bits),
    # 1 = 50 % blink at f_LED (2n chips), 0 = HF (seen as constant half brightness)
    waves=lambda n: {"1": Wave("chips", 2 * n, 1), "0": Wave("hf")},
    packet_length=lambda bits, header: packet_length(bits),
    design_timing=design_timing,
    decoder=make_decoder,
)
