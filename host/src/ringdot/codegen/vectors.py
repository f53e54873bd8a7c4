"""Shared protocol test vectors ``protocol/vectors/*.vec`` (SPEC §4, format in
protocol/vectors/README.md).

Each vector is one program (coding, ID, bits, header, keys, timing) with its symbol string and the
exact edge ticks of ``packets`` repetitions. The Python implementation generates them here; the C
core must reproduce every symbol and every tick. ``python -m ringdot.codegen --check`` fails when a
file is stale.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ringdot.analysis.rupsook import timing_for
from ringdot.protocol import Timing, default_timing
from ringdot.protocol.edges import end_tick, packet_edges
from ringdot.protocol.program import encode
from ringdot.protocol.registry import get_coding

PACKETS = 10


@dataclass(frozen=True)
class VectorCase:
    name: str
    coding: str
    beacon_id: int
    bits: int
    header: str
    led_keys: str
    timing: Timing
    packets: int = PACKETS


def _t(
    coding: str,
    fps: float,
    *,
    bits: int = 9,
    header: str = "long",
    carrier_n=None,
    hf=400,
    clock=16e6,
):
    return default_timing(
        coding, fps, bits, header, carrier_n=carrier_n, hf_half_period=hf, clock_hz=clock
    )


def cases() -> list[VectorCase]:
    out: list[VectorCase] = []

    def add(coding, bid, bits, timing, header="long", keys="ring_dot", tag="", packets=PACKETS):
        name = f"{coding}_b{bits}_id{bid}"
        if len(get_coding(coding).headers) > 1:  # the header is part of the packet
            name += f"_{header}"
        name += f"_{keys}"
        if tag:
            name += f"_{tag}"
        out.append(VectorCase(name, coding, bid, bits, header, keys, timing, packets))

    # RUPSOOK: both headers, every key, designs at 30 and 29.97 fps and a few SPB values
    # (fractional Q16)
    rup = [
        (1, 0, "long", "ring_dot", 30.0, 3.6),
        (1, 1, "long", "both", 30.0, 3.6),
        (1, 1, "short", "ring_dot", 29.97, 3.5),
        (5, 0, "long", "ring_dot", 30.0, 3.6),
        (5, 21, "long", "ring", 29.97, 3.5),
        (5, 31, "long", "both", 30.0, 3.8),
        (5, 21, "short", "ring_dot", 30.0, 3.6),
        (5, 31, "short", "both", 29.97, 3.5),
        (9, 37, "long", "ring_dot", 30.0, 3.6),
        (9, 511, "long", "ring_dot", 29.97, 3.5),
        (9, 37, "short", "ring_dot", 30.0, 3.5),
        (9, 341, "short", "ring", 60.0, 3.7),
        (9, 256, "long", "both", 60.0, 3.6),
        (16, 48879, "long", "ring_dot", 30.0, 3.6),
        (16, 48879, "short", "ring_dot", 29.97, 3.5),
        (16, 0, "long", "both", 30.0, 3.6),
        (16, 65535, "long", "ring", 120.0, 3.6),
        (16, 65535, "short", "ring_dot", 120.0, 3.4),
    ]
    for bits, bid, header, keys, fps, spb in rup:
        tag = f"{fps:g}fps_spb{spb:g}".replace(".", "p")
        add("rupsook", bid, bits, timing_for(fps, bits, header, spb), header, keys, tag)

    # TUPSOOK: carrier_n 3/4/5, 30 / 29.97 / 80 fps
    tup = [
        (1, 0, 30.0, 4),
        (1, 1, 29.97, 3),
        (5, 10, 30.0, 4),
        (5, 31, 80.0, 4),
        (9, 37, 29.97, 5),
        (9, 300, 30.0, 4),
        (16, 48879, 30.0, 3),
        (16, 1, 80.0, 5),
    ]
    for bits, bid, fps, n in tup:
        add(
            "tupsook",
            bid,
            bits,
            _t("tupsook", fps, carrier_n=n),
            tag=f"{fps:g}fps_n{n}".replace(".", "p"),
        )

    # UPSOOK / UFSOOK: keys both/ring/ring_dot, hf_half_period 300/400, several frame rates
    ups = [
        (1, 0, "both", 60.0, 4, 400),
        (1, 1, "ring", 120.0, 3, 300),
        (5, 21, "both", 30.0, 4, 400),
        (5, 10, "ring_dot", 60.0, 5, 300),
        (9, 37, "both", 60.0, 4, 400),
        (9, 511, "ring", 120.0, 4, 300),
        (16, 48879, "both", 120.0, 4, 400),
        (16, 0, "ring_dot", 119.88, 3, 300),
    ]
    for coding in ("upsook", "ufsook"):
        for bits, bid, keys, fps, n, hf in ups:
            tag = f"{fps:g}fps_n{n}_hf{hf}".replace(".", "p")
            add(coding, bid, bits, _t(coding, fps, carrier_n=n, hf=hf), keys=keys, tag=tag)

    # Lookup: valid IDs only (SPEC §3.5); short bits so that the HF "0" symbols stay small
    look = [
        (1, 0, "both", 120.0, 5, 400),
        (5, 5, "both", 120.0, 4, 400),
        (5, 31, "ring", 90.0, 5, 300),
        (7, 37, "both", 120.0, 3, 400),
        (9, 37, "ring_dot", 120.0, 3, 300),
        (9, 341, "both", 119.88, 4, 400),
        (16, 40961, "both", 120.0, 3, 400),
        (16, 21845, "ring", 120.0, 3, 300),
    ]
    for bits, bid, keys, fps, n, hf in look:
        tag = f"{fps:g}fps_n{n}_hf{hf}".replace(".", "p")
        add("lookup", bid, bits, _t("lookup", fps, carrier_n=n, hf=hf), keys=keys, tag=tag)

    # service patterns: SPB pattern with odd (long) and even (short header) M designs, steady, off
    for bits, header, fps, spb, keys in [
        (9, "long", 30.0, 3.6, "ring_dot"),
        (9, "short", 30.0, 3.5, "ring_dot"),
        (5, "long", 29.97, 3.5, "both"),
        (16, "short", 60.0, 3.7, "ring"),
    ]:
        tag = f"{header}{bits}_{fps:g}fps_spb{spb:g}".replace(".", "p")
        add("spb", 0, bits, timing_for(fps, bits, header, spb), keys=keys, tag=tag, packets=40)
    for keys in ("both", "ring", "ring_dot"):
        add("steady", 0, 9, timing_for(30.0, 9, "long", 3.6), keys=keys)
    add("off", 0, 9, timing_for(30.0, 9, "long", 3.6), keys="ring_dot")
    add("off", 0, 1, Timing(symbol_period_q16=65536 * 1000 + 12345), keys="both", tag="1000ticks")
    # extra timings: an 8 MHz clock, more carriers and all-zero / all-one IDs
    add("rupsook", 0, 5, timing_for(30.0, 5, "long", 3.6, clock_hz=8e6), tag="8MHz_30fps_spb3p6")
    add("rupsook", 37, 9, timing_for(30.0, 9, "long", 3.55, clock_hz=8e6), keys="both", tag="8MHz")
    add("tupsook", 0, 9, _t("tupsook", 60.0, carrier_n=4), tag="60fps_n4")
    add("upsook", 0, 9, _t("upsook", 60.0, carrier_n=4, hf=400), keys="both", tag="60fps_n4_hf400")
    add(
        "ufsook",
        65535,
        16,
        _t("ufsook", 120.0, carrier_n=3, hf=300),
        keys="both",
        tag="120fps_n3_hf300",
    )
    add(
        "lookup", 0, 7, _t("lookup", 120.0, carrier_n=4, hf=400), keys="both", tag="120fps_n4_hf400"
    )
    return out


def render(case: VectorCase) -> str:
    """The text of one vector file."""
    t = case.timing
    pkt = encode(case.coding, case.beacon_id, case.bits, header=case.header, led_keys=case.led_keys)
    ticks, levels = packet_edges(pkt, t, case.packets)
    clock = int(t.clock_hz)
    if clock != t.clock_hz:
        raise ValueError(f"vector {case.name}: clock_hz must be an integer")
    lines = [
        f"coding {pkt.coding}",
        f"id {pkt.beacon_id}",
        f"bits {pkt.bits}",
        f"header {pkt.header}",
        f"led_keys {pkt.led_keys}",
        f"carrier_n {t.carrier_n}",
        f"hf_half_period {t.hf_half_period}",
        f"symbol_period_q16 {t.symbol_period_q16}",
        f"clock_hz {clock}",
        f"packets {case.packets}",
        f"symbols {pkt.symbols}",
        "edges",
    ]
    lines += [
        f"{int(k)} {int(r)} {int(d)}"
        for k, (r, d) in zip(ticks.tolist(), levels.tolist(), strict=False)
    ]
    lines.append(f"end {end_tick(pkt, t, case.packets)}")
    return "\n".join(lines) + "\n"


#: reference data for the C and Python implementations: rewritten only by ``--vectors``
BASELINE = True


def outputs(root: Path) -> list[tuple[Path, str]]:
    vec_dir = root / "protocol" / "vectors"
    return [(vec_dir / f"{c.name}.vec", render(c)) for c in cases()]
