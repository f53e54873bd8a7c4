"""The light of a packet: per-LED segments (:func:`packet_waveform`) and the exact LED edges in
timer ticks (:func:`packet_edges`, SPEC §4).

Symbol k starts at S_k = k·P (Q16 ticks); chip i of a c-chip symbol starts at S_k + floor(i·P / c);
a level is applied at floor(t / 65536). HF symbols toggle every H ticks from floor(S_k / 65536)
while before the next symbol's start tick. Because every time is computed from k·P, the run never
drifts.
"""

from __future__ import annotations

import numpy as np

from ringdot.errors import RingdotError
from ringdot.protocol.packet import LedWave, Packet, Segment, key_levels
from ringdot.protocol.registry import get_coding
from ringdot.protocol.timing import Timing

_INT64_SAFE = 1 << 62


def end_tick(packet: Packet, timing: Timing, packets: int) -> int:
    """floor(S_{packets·M} / 65536): the tick where the last of ``packets`` packets ends."""
    return (packets * packet.length * timing.symbol_period_q16) >> 16


def packet_edges(packet: Packet, timing: Timing, packets: int) -> tuple[np.ndarray, np.ndarray]:
    """Edges of ``packets`` repetitions of ``packet`` starting at tick 0.

    Returns ``ticks`` (K,) int64 and ``levels`` (K, 2) uint8 ``[ring, dot]``: the first row is tick
    0, then one row for every tick at which at least one LED changes (levels after the change).
    Several level applications at the same tick collapse into the last one (SPEC §4).
    """
    if isinstance(packets, bool) or int(packets) != packets or packets < 1:
        raise RingdotError(f"packets must be a positive integer, got {packets!r}")
    packets = int(packets)
    p_q16 = timing.symbol_period_q16
    m = packet.length
    if (packets * m + 1) * p_q16 >= _INT64_SAFE:
        raise RingdotError(
            f"{packets} packets of {m} symbols at P={p_q16} overflow the 64-bit tick range"
        )
    h = timing.hf_half_period
    keys = packet.led_keys

    # one packet's template: chip events (symbol index j, Q16 offset, ring, dot) and the HF symbols
    c_sym: list[int] = []
    c_off: list[int] = []
    c_sub: list[int] = []
    c_lev: list[tuple[int, int]] = []
    hf_sym: list[int] = []
    coding = get_coding(packet.coding)
    for j, s in enumerate(packet.symbols):
        w = coding.wave(s, timing.carrier_n)
        if w.kind == "off":
            c_sym.append(j), c_off.append(0), c_sub.append(0), c_lev.append((0, 0))
        elif w.kind == "hf":
            c_sym.append(j), c_off.append(0), c_sub.append(0), c_lev.append(key_levels(keys, 1))
            hf_sym.append(j)
        else:
            for i in range(w.chips):
                c_sym.append(j)
                c_off.append((i * p_q16) // w.chips)
                c_sub.append(i)
                c_lev.append(key_levels(keys, w.first ^ (i & 1)))

    rep = np.arange(packets, dtype=np.int64)[:, None] * m
    k_chip = (rep + np.asarray(c_sym, dtype=np.int64)[None, :]).ravel()
    t_chip = ((k_chip * p_q16) + np.tile(np.asarray(c_off, dtype=np.int64), packets)) >> 16
    sub_chip = np.tile(np.asarray(c_sub, dtype=np.int64), packets)
    lev_chip = np.tile(np.asarray(c_lev, dtype=np.uint8), (packets, 1))

    ks = [k_chip]
    ts = [t_chip]
    subs = [sub_chip]
    levs = [lev_chip]
    if hf_sym:
        k_hf = (rep + np.asarray(hf_sym, dtype=np.int64)[None, :]).ravel()
        start = (k_hf * p_q16) >> 16
        stop = ((k_hf + 1) * p_q16) >> 16
        # toggles j = 1..count satisfy start + (j + 1)·H <= stop: the last HF half period is whole,
        # so the next symbol's edge is never closer than H ticks (SPEC §4)
        count = np.maximum((stop - start) // h - 1, 0)
        jmax = int(count.max()) if count.size else 0
        if jmax > 0:
            j = np.arange(1, jmax + 1, dtype=np.int64)[None, :]
            mask = j <= count[:, None]
            t_hf = (start[:, None] + j * h)[mask]
            k_rep = np.broadcast_to(k_hf[:, None], mask.shape)[mask]
            j_rep = np.broadcast_to(j, mask.shape)[mask]
            hi = np.asarray(key_levels(keys, 1), dtype=np.uint8)
            lo = np.asarray(key_levels(keys, 0), dtype=np.uint8)
            lev_hf = np.where((j_rep & 1)[:, None] == 1, lo[None, :], hi[None, :]).astype(np.uint8)
            ks.append(k_rep)
            ts.append(t_hf)
            subs.append(j_rep + 1_000_000_000)  # after the symbol's chip-0 event
            levs.append(lev_hf)

    k_all = np.concatenate(ks)
    t_all = np.concatenate(ts)
    sub_all = np.concatenate(subs)
    lev_all = np.concatenate(levs)
    order = np.lexsort((sub_all, k_all))
    t_all = t_all[order]
    lev_all = lev_all[order]
    # several applications at one tick: the last one wins
    keep_last = np.ones(t_all.size, dtype=bool)
    keep_last[:-1] = t_all[1:] != t_all[:-1]
    t_all = t_all[keep_last]
    lev_all = lev_all[keep_last]
    # emit only where a level changes (the first row always)
    change = np.ones(t_all.size, dtype=bool)
    change[1:] = np.any(lev_all[1:] != lev_all[:-1], axis=1)
    return t_all[change].astype(np.int64), np.ascontiguousarray(lev_all[change], dtype=np.uint8)


def packet_waveform(packet: Packet, timing: Timing) -> list[Segment]:
    """Per-LED waveform of one packet: one segment per symbol (issue 2, item 3).

    Odd-chip square waves are cut at the symbol end as SPEC §2 says; the edge-exact form is
    :func:`packet_edges`.
    """
    p = timing.symbol_period_s
    coding = get_coding(packet.coding)
    out = []
    for sym in packet.symbols:
        w = coding.wave(sym, timing.carrier_n)
        if w.kind == "off":
            ring = dot = LedWave("const", 0)
        elif w.kind == "hf":
            period = 2 * timing.hf_half_period / timing.clock_hz
            r, d = key_levels(packet.led_keys, 1)
            ring = LedWave("square", r, period)
            dot = LedWave("square", d, period) if packet.led_keys != "ring" else LedWave("const", 0)
        elif w.chips == 1:
            r, d = key_levels(packet.led_keys, w.first)
            ring, dot = LedWave("const", r), LedWave("const", d)
        else:
            period = 2 * p / w.chips
            r, d = key_levels(packet.led_keys, w.first)
            ring = LedWave("square", r, period)
            dot = LedWave("square", d, period) if packet.led_keys != "ring" else LedWave("const", 0)
        out.append(Segment(sym, p, ring, dot))
    return out
