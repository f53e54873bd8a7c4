"""Firmware core benchmarks: beacon-sim (the C edge generator and app, run natively) against the Python edge
generator (``ringdot.protocol.packet_edges``) producing the same SPEC §4 edges, and beacon-sim's virtual-time
speed (the simulator polls every beacon's main loop every 100 us of virtual time, which dominates
codings with few edges). Figures are ratios against baselines measured in the same process (bench/run.py)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from ringdot.protocol import default_timing, encode
from ringdot.protocol.edges import packet_edges

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "firmware" / "build" / "host" / "beacon-sim"
CLOCK_HZ = 16_000_000


def _timer():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run import best_time

    return best_time


def _sim_args(coding: str, bid: int, bits: int, keys: str, timing) -> list[str]:
    pairs = {
        "coding": coding,
        "id": bid,
        "bits": bits,
        "led_keys": keys,
        "symbol_period": timing.symbol_period_q16,
        "carrier_n": timing.carrier_n,
    }
    out: list[str] = []
    for k, v in pairs.items():
        out += ["--set", f"{k}={v}"]
    return out


def run(report) -> None:
    subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), str(SIM)], check=True)
    best_time = _timer()
    for coding, bid, bits, keys, seconds in (
        ("rupsook", 37, 9, "ring_dot", 60.0),
        ("lookup", 37, 9, "both", 10.0),
    ):
        timing = default_timing(coding, 30.0, bits, spb=3.6 if coding == "rupsook" else None)
        pkt = encode(coding, bid, bits, led_keys=keys)
        packets = int(seconds * CLOCK_HZ * 65536 // (pkt.length * timing.symbol_period_q16))
        ticks, _ = packet_edges(pkt, timing, packets)
        with tempfile.TemporaryDirectory() as tmp:
            trace = Path(tmp) / "b.trace"
            dur = packets * pkt.length * timing.symbol_period_q16 / 65536 / CLOCK_HZ
            cmd = [str(SIM), "--duration", f"{dur:.6f}", "--trace", str(trace)]
            cmd += _sim_args(coding, bid, bits, keys, timing)

            def sim(cmd=cmd) -> None:
                subprocess.run(cmd, check=True, capture_output=True)

            def python_edges(pkt=pkt, timing=timing, packets=packets) -> None:
                packet_edges(pkt, timing, packets)

            ours = best_time(sim, repeat=3, min_time=0.1)
            base = best_time(python_edges, repeat=3, min_time=0.1)
            report.compare(
                f"beacon-sim {coding} edges + trace ({len(ticks)} edges)",
                ours,
                base,
                "Python packet_edges",
                per="edge",
                work=len(ticks),
            )
            report.figure(f"beacon-sim {coding} virtual s per wall s", dur / ours, "x real time")
    # real-time mode: CPU use of an idle 8-beacon bus on a pty for 2 s (vs the wall time)
    cmd = [str(SIM), "--uart-pty", "--count", "8", "--duration", "2"]
    res = subprocess.run(
        ["/usr/bin/time", "-f", "%U %S %e", *cmd],
        capture_output=True,
        text=True,
        check=True,
    )
    user, system, wall = (float(x) for x in res.stderr.split()[-3:])
    report.figure(
        "beacon-sim --uart-pty --count 8 CPU share while idle",
        (user + system) / wall,
        "of one core",
    )
