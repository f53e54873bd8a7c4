"""UPSOOK (dissertation §3): HF header F, SFD = MARK, then 1 → MARK, 0 → SPACE; one camera sample
per symbol.

Encoder: SPEC §3.3. Decoder (three-level header detection, SFD comparison eq. 3.5): SPEC §6.5.4.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ringdot.errors import RingdotError
from ringdot.protocol.coding import Coding
from ringdot.protocol.detection import (
    Detection,
    default_confirm,
    threshold_decoder_factory,
)
from ringdot.protocol.packet import Wave, bits_to_id, id_bits


def packet_length(bits: int) -> int:
    return 2 + bits


def encode_symbols(beacon_id: int, bits: int) -> str:
    return "FM" + "".join("M" if x else "S" for x in id_bits(beacon_id, bits))


# ----------------------------------------------------------------------------------------------
# decoder

#: header samples of one window may differ by this fraction of the window's range (plus the HF
# ripple of :func:`header_spread`)
HEADER_SPREAD = 0.1


def header_spread(exposure_s: float | None = None, hf_period_s: float | None = None) -> float:
    """How far apart (fraction of the range) the header samples of a window may be. The HF header
    reads half intensity because f_header ≫ 1/S (eq. 3.4), but an exposure that is not a whole
    number of HF periods integrates a partial period whose share depends on the HF phase: a 50 %
    square wave of period T integrated over S is within ±T/(4S) of its mean, so two header samples
    differ by up to T/(2S) of the swing. That bound is added to ``HEADER_SPREAD`` when the
    exposure and HF period are known, which makes the rule independent of the exposure."""
    if exposure_s and hf_period_s and exposure_s > 0 and hf_period_s > 0:
        return HEADER_SPREAD + hf_period_s / (2.0 * exposure_s)
    return HEADER_SPREAD


#: a cluster (the samples on one side of the header level) may spread over this fraction of the
# range
CLUSTER_SPREAD = 0.25
#: the same with a fixed threshold (a little looser: samples may sit on aligned carrier edges)
FIXED_SPREAD = 0.3


def periodic_sides(
    w: np.ndarray,
    head_mask: np.ndarray,
    *,
    margin: float,
    strict: bool,
    threshold: float | None,
    min_swing: float = 0.0,
    spread: float = HEADER_SPREAD,
) -> tuple[np.ndarray, bool] | None:
    """Three-level check of a window that should hold whole packets (SPEC §6.5.4).

    ``head_mask`` marks the header samples (HF, half intensity). Returns, for every sample, +1 (H)
    or −1 (L) (header samples 0), or None when the window does not look like packets: header samples
    not alike, a non-header sample within ``margin``·range of the header level, the header level not
    centred between the two clusters, or a cluster wider than CLUSTER_SPREAD·range (FIXED_SPREAD
    for two clusters with a fixed threshold; a one-sided window — an all-ones ID — always gets
    CLUSTER_SPREAD). Bits are
    decided against the header level, or against ``threshold`` when given (eq. 3.6). The flag says
    whether all non-header samples were on one side.
    """
    lo, hi = float(w.min()), float(w.max())
    r = hi - lo
    if r <= min_swing or r <= 0.0:
        return None
    hv = w[head_mask]
    if float(hv.max() - hv.min()) > spread * r:
        return None
    f = float(hv.mean())
    others = w[~head_mask]
    d = others - f
    if np.any(np.abs(d) < margin * r):
        return None
    up = others[d > 0]
    dn = others[d < 0]
    if up.size and dn.size:
        mu, md = float(up.mean()), float(dn.mean())
        if abs(f - 0.5 * (mu + md)) > 0.25 * (mu - md):
            return None
        # tight clusters, also with a fixed threshold: the carrier edges of all symbols are aligned
        # (T_CAM = n T_data), so even near an edge the samples take only two values (eq. 3.11–3.12)
        spread = (CLUSTER_SPREAD if strict else FIXED_SPREAD) * r
        if float(up.max() - up.min()) > spread or float(dn.max() - dn.min()) > spread:
            return None
        one_sided = False
    else:
        side = up if up.size else dn
        if float(side.max() - side.min()) > CLUSTER_SPREAD * r:
            return None
        one_sided = True
    sides = np.zeros(w.size, dtype=np.int8)
    sides[~head_mask] = np.where(d > 0, 1, -1)
    if threshold is not None and np.any((others >= threshold) != (d > 0)):
        # A fixed Q (eq. 3.6) far from the header level puts samples taken in an outage (on
        # aligned carrier edges, eq. 3.8–3.12: between the levels) on one side of Q although the
        # three-level classification puts them on both sides of the header; the outage repeats
        # packet after packet with the same bit errors, so such windows would confirm a false ID
        # (mostly the all-ones ID). A bit counts only when both classifications agree.
        return None
    return sides, one_sided


class PeriodicHeaderDecoder:
    """Parameters shared by the UPSOOK and UFSOOK decoders (both packets are F M d1…dB).

    ``threshold`` None means adaptive classification; ``confirm`` packets must agree (default
    :func:`default_confirm`); ``margin`` is the fraction of the window's range a sample must keep
    from the decision level; ``min_swing`` the smallest range accepted as a signal;
    ``exposure_s`` and ``hf_period_s`` (the camera's S, the HF header's period) widen the header
    agreement by the HF ripple (:func:`header_spread`).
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
        self.bits = bits
        self.spread = header_spread(exposure_s, hf_period_s)
        self.m = packet_length(bits)
        self.threshold = threshold
        self.confirm = default_confirm(self.m, bits) if confirm is None else int(confirm)
        if self.confirm < 1:
            raise RingdotError(f"confirm must be at least 1, got {confirm!r}")
        self.margin = (0.2 if threshold is None else 0.02) if margin is None else float(margin)
        self.min_swing = float(min_swing)


class UpsookDecoder(PeriodicHeaderDecoder):
    """Streaming UPSOOK decoder (SPEC §6.5.4): one sample per symbol, packet F M d1…dB.

    The last ``confirm``·M + 1 samples must be ``confirm`` whole packets with header samples every M
    samples (:func:`periodic_sides`); each bit is 1 when its sample is on the same side as the
    packet's SFD sample (eq. 3.5); all packets of the window must carry the same ID. A one-sided
    window (only the all-ones ID gives one: every sample equals the SFD) is ambiguous with two-level
    noise, so it must repeat for ``2·confirm`` consecutive packets before the ID is reported.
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
        self.size = self.confirm * self.m + 1
        self.head_mask = np.zeros(self.size, dtype=bool)
        self.head_mask[:: self.m] = True
        self.reset()

    def reset(self) -> None:
        self.index = 0
        self.buf: deque[float] = deque(maxlen=self.size)
        self.locked_at = -1
        self.one_sided_run = 0

    def push(self, x: float) -> list[Detection]:
        i = self.index
        self.index += 1
        self.buf.append(x)
        if len(self.buf) < self.size:
            return []
        buf = self.buf
        lo, hi = min(buf), max(buf)
        r = hi - lo
        # cheap pre-checks of the test below: header like the last header, unlike its neighbours
        if abs(x - buf[-1 - self.m]) > self.spread * r:
            return []
        if abs(x - buf[-2]) < self.margin * r or abs(x - buf[1]) < self.margin * r:
            return []
        vals = list(buf)
        near = (self.margin - self.spread) * r
        m = self.m
        if any(abs(v - x) < near for k, v in enumerate(vals) if k % m):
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
        if sides is None:
            return []
        sides, one_sided = sides
        if one_sided:
            self.one_sided_run = self.one_sided_run + 1 if self.locked_at == i - self.m else 1
        else:
            self.one_sided_run = 0
        self.locked_at = i
        if one_sided and self.one_sided_run < 2 * self.confirm:
            return []
        bid = None
        for j in range(self.confirm):
            s = sides[j * self.m + 1 : (j + 1) * self.m]
            v = bits_to_id([1 if b == s[0] else 0 for b in s[1:].tolist()])
            if bid is None:
                bid = v
            elif v != bid:
                return []
        return [Detection(int(bid), i)]

    def partial_bits(self) -> list[int] | None:
        if self.locked_at < 0:
            return None
        k = self.index - 1 - self.locked_at  # samples since the last header
        if not 0 <= k < self.m:
            return None
        recent = list(self.buf)[len(self.buf) - k :] if k else []
        hdr = self.buf[-1 - k]
        if k < 2:
            return []
        ref = hdr if self.threshold is None else self.threshold
        sfd = recent[0] >= ref
        return [1 if (v >= ref) == sfd else 0 for v in recent[1:]]


# ----------------------------------------------------------------------------------------------
# registry entry


make_decoder = threshold_decoder_factory(UpsookDecoder)


CODING = Coding(
    name="upsook",
    symbols=lambda beacon_id, bits, header: encode_symbols(beacon_id, bits),
    # F = HF header, MARK / SPACE = 2n chips starting on / off (SPEC §3.3)
    waves=lambda n: {"F": Wave("hf"), "M": Wave("chips", 2 * n, 1), "S": Wave("chips", 2 * n, 0)},
    packet_length=lambda bits, header: packet_length(bits),
    # P = T_CAM (eq. 3.2)
    design_timing=lambda fps, bits, header, spb, n: (1.0 / fps, 4 if n is None else n),
    decoder=make_decoder,
    hf_header=True,
    # a SPACE sampled in its off phase repeats for a run of 0 bits: up to B dark frames
    dark_frames=lambda bits: bits + 3,
)
