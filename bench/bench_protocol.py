"""Protocol benchmarks: the exact camera model vs naive time stepping, and decoder throughput.

Figures are ratios against baselines measured in the same process (bench/run.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from ringdot.analysis.rupsook import timing_for
from ringdot.protocol import (
    EdgeTrace,
    decode_samples,
    default_timing,
    encode,
    make_decoder,
)
from ringdot.sampling import sample

FPS = 30.0
EXPOSURE = 100e-6


def _timer():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run import best_time

    return best_time


def naive_sample(trace: EdgeTrace, n: int, fps: float, exposure_s: float, dt: float) -> np.ndarray:
    """Reference camera: the exposure integral by fine time stepping (midpoint rule, step ``dt``)."""
    steps = round(exposure_s / dt)
    t_end = np.arange(n) / fps
    offsets = (np.arange(steps) + 0.5) * (exposure_s / steps) - exposure_s
    grid = (t_end[:, None] + offsets[None, :]).ravel()
    lev = trace.level_at(grid).reshape(n, steps, 2).mean(axis=1)
    return 40.0 + 120.0 * lev.mean(axis=1)


def run(report) -> None:
    best_time = _timer()
    pkt = encode("rupsook", 300, 9, led_keys="both")
    trace = EdgeTrace.from_packet(pkt, timing_for(FPS, 9, "long", 3.6))
    n = 20000

    def exact():
        return sample(trace, n, FPS, exposure_s=EXPOSURE, low=40.0, high=160.0)

    def naive():
        return naive_sample(trace, n, FPS, EXPOSURE, dt=1e-6)

    t_exact = best_time(exact, repeat=3)
    t_naive = best_time(naive, repeat=3)
    report.compare(
        "sampling model, exact closed form vs 1 us time steps",
        t_exact,
        t_naive,
        "naive",
        "sample",
        n,
    )
    err = np.max(np.abs(exact()[0] - naive()))
    report.figure("naive 1 us stepping: max error vs exact", float(err), "LSB")

    x = exact()[0]
    reps = 5
    xx = np.tile(x, reps)

    def stream():
        dec = make_decoder("rupsook", 9)
        push = dec.push
        for v in xx.tolist():
            push(v)

    def batch():
        return decode_samples("rupsook", 9, xx)

    t_stream = best_time(stream, repeat=3)
    t_batch = best_time(batch, repeat=3)
    report.figure("rupsook streaming decoder", xx.size / t_stream, "samples/s")
    report.compare(
        "rupsook decoder, vectorized batch vs streaming",
        t_batch,
        t_stream,
        "stream",
        "sample",
        xx.size,
    )

    for coding in ("tupsook", "upsook", "ufsook", "lookup"):
        keys = "ring_dot" if coding == "tupsook" else "both"
        tr = EdgeTrace.from_packet(
            encode(coding, 37, 9, led_keys=keys), default_timing(coding, FPS, 9)
        )
        w = (3.0, 1.0) if keys == "ring_dot" else (1.0, 1.0)
        y = sample(
            tr,
            20000,
            FPS,
            exposure_s=EXPOSURE,
            low=0.0,
            high=160.0,
            weights=w,
            start_s=0.002,
        )[0]

        def stream_other(y=y, coding=coding):
            dec = make_decoder(coding, 9)
            push = dec.push
            for v in y.tolist():
                push(v)

        t = best_time(stream_other, repeat=3)
        report.compare(f"{coding} streaming decoder vs rupsook streaming", t, t_stream * y.size / xx.size,
                       "rupsook", "sample", y.size)  # fmt: skip
