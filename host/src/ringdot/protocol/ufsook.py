"""UFSOOK (dissertation §2): HF header F, SFD = MARK, 1 → MARK ((n − ½) f_CAM), 0 → SPACE (n f_CAM).

Two camera samples per symbol: a MARK's two samples differ, a SPACE's are equal. Encoder: SPEC §3.4;
decoder: SPEC §6.5.5.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import Detection, threshold_decoder_factory
from ringdot.protocol.packet import Wave, bits_to_id

# UFSOOK packets have UPSOOK's symbol sequence (F M, then one symbol per bit); only the waveforms
# and the number of samples per symbol differ (SPEC §3.4)
from ringdot.protocol.upsook import (
    PeriodicHeaderDecoder,
    encode_symbols,
    packet_length,
)

__all__ = ["CODING", "UfsookDecoder", "encode_symbols", "make_decoder", "packet_length"]

# ----------------------------------------------------------------------------------------------
# decoder


#: the header level (mean of the header samples) may be off the middle of the data levels by this
# fraction of their distance: the HF header reads half intensity (§2, eq. 3.4)
HEADER_CENTRE = 0.25


#: a data sample closer to Q0 than this fraction of A_H − A_L is ambiguous (it sits in an unsafe
# interval, where read noise picks its side, eq. 2.9, 2.25, 2.39) and rejects the window. UPSOOK's
# three-level check keeps 0.2, which loses up to 1.7 times as many packets; with 0.05 the default
# two-packet confirmation still passes no wrong ID at read noise up to 0.045 (A_H − A_L)
# (host/tests/test_protocol_ufsook_framing.py).
UFSOOK_MARGIN = 0.05


class UfsookDecoder(PeriodicHeaderDecoder):
    """Streaming UFSOOK decoder (SPEC §6.5.5): 2 samples per symbol, packet F M d1…dB (2M samples).

    Framing (§2): the last ``confirm``·2M + 2 samples must be whole packets, a header pair at the
    start of every packet and one at the end (the next packet's header is this one's footer); the
    header samples agree (:func:`ringdot.protocol.upsook.header_spread`) and lie near the middle of
    the data levels. Symbols (§2.2.1): every other sample is ON when above Q (``threshold``, or
    Q0 = (A_L + A_H)/2 of the window's data samples, the threshold §2.2.1 finds best, eq.
    2.12–2.13, 2.25), a pair that differs is a MARK (1), an equal pair a SPACE (0); the SFD pair
    must be a MARK; all packets must agree. Unlike UPSOOK's three-level check no data sample needs
    a margin from the header level or a tight cluster: a MARK sampled near its edges reads between
    the levels, and the pair still decodes whenever its two samples fall on the two sides of Q
    (the unsafe intervals of eq. 2.9 and 2.25 are all that is lost). With a fixed Q, a sample on
    the other side of Q0 than of Q (an outage against an off-centre Q) rejects the window, as in
    UPSOOK. ``margin`` (default ``UFSOOK_MARGIN``): a data sample this close to Q0, relative to
    A_H − A_L, is ambiguous and rejects the window.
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
        if margin is None:
            self.margin = UFSOOK_MARGIN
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
        if r <= self.min_swing or r <= 0.0:
            return []
        tol = self.spread * r
        # cheap pre-check: the footer pair alike, and like the previous header pair
        if abs(x - buf[-2]) > tol or abs(x - buf[-1 - self.n]) > tol:
            return []
        w = np.asarray(buf, dtype=np.float64)
        hv = w[self.head_mask]
        if float(hv.max() - hv.min()) > tol:
            return []
        data = w[~self.head_mask]
        a_l, a_h = float(data.min()), float(data.max())
        q0 = 0.5 * (a_l + a_h)
        if abs(float(hv.mean()) - q0) > HEADER_CENTRE * (a_h - a_l):
            return []
        on = data > q0
        if np.any(np.abs(data - q0) < self.margin * (a_h - a_l)):
            return []
        if self.threshold is not None:
            if np.any((data > self.threshold) != on):
                return []
        per = self.n - 2  # data samples per packet: the SFD pair and B bit pairs
        bid = None
        for j in range(self.confirm):
            s = on[j * per : (j + 1) * per]
            if s[0] == s[1]:
                return []  # the SFD must be a MARK
            v = bits_to_id((s[2::2] != s[3::2]).astype(int).tolist())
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


make_decoder = threshold_decoder_factory(UfsookDecoder)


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
    hf_header=True,
    # two frames per bit: up to 2B dark frames
    dark_frames=lambda bits: 2 * bits + 3,
)
