"""UFSOOK (dissertation §2): HF header F, SFD = MARK, 1 → MARK ((n − ½) f_CAM), 0 → SPACE (n f_CAM).

Two camera samples per symbol: a MARK's two samples differ, a SPACE's are equal. Encoder: SPEC §3.4;
decoder: SPEC §6.5.5.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import Decoder, Detection
from ringdot.protocol.packet import Wave, bits_to_id

# UFSOOK packets have UPSOOK's symbol sequence (F M, then one symbol per bit); only the waveforms
# and the number of samples per symbol differ (SPEC §3.4)
from ringdot.protocol.upsook import (
    PeriodicHeaderDecoder,
    encode_symbols,
    packet_length,
    periodic_sides,
)

__all__ = ["CODING", "UfsookDecoder", "encode_symbols", "make_decoder", "packet_length"]

# ----------------------------------------------------------------------------------------------
# decoder


class UfsookDecoder(PeriodicHeaderDecoder):
    """Streaming UFSOOK decoder (SPEC §6.5.5): 2 samples per symbol, packet F M d1…dB (2M samples).

    The last ``confirm``·2M + 2 samples must be whole packets: two header samples at the start of
    every packet and at the end, checked with :func:`ringdot.protocol.upsook.periodic_sides`; the
    SFD pair must differ (MARK); a data pair that differs is 1 (MARK), an equal pair 0 (SPACE); all
    packets must agree.
    """

    def __init__(
        self,
        bits: int,
        *,
        threshold: float | None = None,
        confirm: int | None = None,
        margin: float | None = None,
        min_swing: float = 0.0,
        exposure_s: float | None = None,
        hf_period_s: float | None = None,
    ) -> None:
        super().__init__(
            bits,
            threshold=threshold,
            confirm=confirm,
            margin=margin,
            min_swing=min_swing,
            exposure_s=exposure_s,
            hf_period_s=hf_period_s,
        )
        self.n = 2 * self.m  # samples per packet
        self.size = self.confirm * self.n + 2
        self.head_mask = np.zeros(self.size, dtype=bool)
        self.head_mask[:: self.n] = True
        self.head_mask[1 :: self.n] = True
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.buf: deque[float] = deque(maxlen=self.size)
        self.locked_at = -1

    def push(self, x: float) -> list[Detection]:
        i = self.index
        self.index += 1
        self.buf.append(x)
        if len(self.buf) < self.size:
            return []
        buf = self.buf
        lo, hi = min(buf), max(buf)
        r = hi - lo
        tol = self.spread * r
        # cheap pre-checks of the full test below: header pair like the previous one, unlike the SFD
        if abs(x - buf[-2]) > tol or abs(x - buf[-1 - self.n]) > tol:
            return []
        if abs(x - buf[-3]) < self.margin * r or abs(x - buf[2]) < self.margin * r:
            return []
        vals = list(buf)
        near = (self.margin - self.spread) * r
        n = self.n
        if any(abs(v - x) < near for k, v in enumerate(vals) if k % n > 1):
            return []
        w = np.asarray(vals, dtype=np.float64)
        sides = periodic_sides(
            w,
            self.head_mask,
            margin=self.margin,
            strict=self.threshold is None,
            threshold=self.threshold,
            min_swing=self.min_swing,
            spread=self.spread,
        )
        if sides is None or sides[1]:
            return []  # one-sided is impossible: the SFD MARK has one sample on each side
        sides = sides[0]
        bid = None
        for j in range(self.confirm):
            s = sides[j * self.n + 2 : (j + 1) * self.n].tolist()
            if s[0] == s[1]:
                return []  # the SFD must be a MARK
            v = bits_to_id([1 if s[k] != s[k + 1] else 0 for k in range(2, len(s), 2)])
            if bid is None:
                bid = v
            elif v != bid:
                return []
        self.locked_at = i
        return [Detection(int(bid), i)]

    def partial_bits(self) -> list[int] | None:
        if self.locked_at < 0:
            return None
        k = self.index - 1 - self.locked_at
        if not 0 <= k < self.n:
            return None
        recent = list(self.buf)[len(self.buf) - k :] if k else []
        hdr = self.buf[-1 - k]
        ref = hdr if self.threshold is None else self.threshold
        pairs = [(recent[a] >= ref, recent[a + 1] >= ref) for a in range(2, len(recent) - 1, 2)]
        return [1 if p != q else 0 for p, q in pairs]


# ----------------------------------------------------------------------------------------------
# registry entry


def make_decoder(
    bits: int,
    header: str = "long",
    *,
    window: int | None = None,
    gamma: float | None = None,
    threshold: float | None = None,
    **kw,
) -> Decoder:
    """:class:`UfsookDecoder` (``header``, ``window`` and ``gamma`` do not apply)."""
    return UfsookDecoder(bits, threshold=threshold, **kw)


CODING = Coding(
    name="ufsook",
    symbols=lambda beacon_id, bits, header: encode_symbols(beacon_id, bits),
    # MARK at (n − ½) f_CAM, SPACE at n f_CAM over a symbol of 2 T_CAM (SPEC §3.4)
    waves=lambda n: {
        "F": Wave("hf"),
        "M": Wave("chips", 4 * n - 2, 1),
        "S": Wave("chips", 4 * n, 1),
    },
    packet_length=lambda bits, header: packet_length(bits),
    # P = 2 T_CAM: two camera samples per symbol
    design_timing=lambda fps, bits, header, spb, n: (2.0 / fps, 4 if n is None else n),
    decoder=make_decoder,
    # two frames per bit: up to 2B dark frames
    dark_frames=lambda bits: 2 * bits + 3,
)
