"""``ringdot protocol encode|decode``: symbols of a program; IDs from samples (SPEC §3, §6.5)."""

from __future__ import annotations

import argparse

from ringdot.cli.main import print_json
from ringdot.cli.outputs import writes
from ringdot.errors import ConfigError, RingdotError


def register(reg) -> None:
    from ringdot.protocol import CODINGS, ID_CODINGS, LED_KEYS

    p = reg.subcommand("protocol", "encode", "print the symbol string of a beacon program", _encode)
    p.add_argument("--coding", required=True, choices=CODINGS)
    p.add_argument("--bits", type=int, required=True, help="ID bits B (1..16)")
    p.add_argument("--id", type=int, default=0, dest="beacon_id", help="beacon ID (0 <= ID < 2^B)")
    p.add_argument("--header", choices=("long", "short"), default="long", help="RUPSOOK header")
    p.add_argument("--led-keys", choices=LED_KEYS, default="ring_dot")
    p.add_argument(
        "--fps", type=float, default=30.0, help="camera frame rate the timing is derived from"
    )
    p.add_argument(
        "--spb", type=float, default=None, help="RUPSOOK samples per bit (default: c_opt design)"
    )
    p.add_argument("--carrier-n", type=int, default=None, help="carrier multiple n")
    p.add_argument(
        "--trace",
        metavar="FILE",
        default=None,
        help="also write the edge trace of --packets packets",
    )
    p.add_argument("--packets", type=int, default=10, help="packets in --trace (default 10)")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    d = reg.subcommand(
        "protocol", "decode", "decode beacon IDs from a per-frame samples file", _decode
    )
    d.add_argument("--coding", required=True, choices=ID_CODINGS)
    d.add_argument("--bits", type=int, required=True, help="ID bits B (1..16)")
    d.add_argument("--header", choices=("long", "short"), default="long", help="RUPSOOK header")
    d.add_argument(
        "--samples", required=True, metavar="FILE", help="samples file (one value per line)"
    )
    d.add_argument(
        "--threshold", type=float, default=None, help="fixed threshold Q (default: adaptive)"
    )
    d.add_argument("--window", type=int, default=10, help="adaptive threshold window W (RUPSOOK)")
    d.add_argument("--gamma", type=float, default=1.25, help="TUPSOOK size ratio")
    d.add_argument(
        "--confirm", type=int, default=None, help="consecutive identical packets required"
    )
    d.add_argument("--samples-per-bit", type=float, default=None, help="Lookup samples per bit")
    d.add_argument("--json", action="store_true", help="machine-readable output")


@writes("--trace")
def _encode(args: argparse.Namespace) -> int:
    from ringdot.formats.trace import write_trace
    from ringdot.protocol import default_timing, encode, end_tick, packet_edges
    from ringdot.protocol.trace import EdgeTrace

    pkt = encode(args.coding, args.beacon_id, args.bits, header=args.header, led_keys=args.led_keys)
    out = {
        "symbols": pkt.symbols,
        "coding": pkt.coding,
        "id": pkt.beacon_id,
        "bits": pkt.bits,
        "header": pkt.header,
        "led_keys": pkt.led_keys,
        "M": pkt.length,
    }
    if args.trace is not None:
        if args.packets < 1:
            raise RingdotError(f"--packets must be at least 1, got {args.packets}")
        if not args.fps > 0:
            raise ConfigError(f"--fps: expected a positive frame rate, got {args.fps}")
        try:
            timing = default_timing(
                args.coding,
                args.fps,
                args.bits,
                args.header,
                spb=args.spb,
                carrier_n=args.carrier_n,
            )
        except OverflowError:  # a symbol period too long for the beacon's tick counters
            raise ConfigError(f"--fps {args.fps}: the symbol timing is out of range") from None
        ticks, levels = packet_edges(pkt, timing, args.packets)
        hdr = {
            "coding": pkt.coding,
            "id": str(pkt.beacon_id),
            "bits": str(pkt.bits),
            "header": pkt.header,
            "led_keys": pkt.led_keys,
            "symbol_period_q16": str(timing.symbol_period_q16),
            "carrier_n": str(timing.carrier_n),
            "hf_half_period": str(timing.hf_half_period),
            "packets": str(args.packets),
            "end_tick": str(end_tick(pkt, timing, args.packets)),
        }
        trace = EdgeTrace.from_edges(ticks, levels, timing.clock_hz, header=hdr)
        write_trace(args.trace, trace, timing.clock_hz)
        out["trace"] = args.trace
        out["symbol_period_q16"] = timing.symbol_period_q16
        out["edges"] = int(ticks.size)
    if args.json:
        print_json(out)
    else:
        print(pkt.symbols)
    return 0


def _decode(args: argparse.Namespace) -> int:
    from ringdot.formats.samples import read_samples
    from ringdot.protocol import decode_samples

    values, fps = read_samples(args.samples)
    # every decoder takes header, window and gamma and ignores those that are not its own
    kw: dict = {
        "threshold": args.threshold,
        "header": args.header,
        "window": args.window,
        "gamma": args.gamma,
    }
    if args.confirm is not None:
        kw["confirm"] = args.confirm
    if args.samples_per_bit is not None and args.coding == "lookup":  # a Lookup-only keyword
        kw["samples_per_bit"] = args.samples_per_bit
    dets = decode_samples(args.coding, args.bits, values, **kw)
    if args.json:
        print_json(
            {
                "decoded": [{"id": d.id, "sample": d.sample} for d in dets],
                "samples": int(values.size),
                "fps": fps,
            }
        )
    else:
        for d in dets:
            t = f"  t={d.sample / fps:.3f}s" if fps else ""
            print(f"sample {d.sample}  id {d.id}{t}")
        if not dets:
            print("no packet decoded")
    return 0
