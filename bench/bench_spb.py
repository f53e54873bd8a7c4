"""SPB bench estimators: frames needed for ±0.01 (phase fit vs the eq. 5.24 counter) and estimator cost.

Figures are ratios against the counter run in the same process on the same records.
"""

from __future__ import annotations

import numpy as np
from ringdot import sampling
from ringdot.analysis import spb
from ringdot.protocol import default_timing, encode
from ringdot.protocol.trace import EdgeTrace


def _samples(header: str, cam_fps: float, n: int, seed: int) -> np.ndarray:
    timing = default_timing("spb", 30.0, 9, header, spb=3.6)
    trace = EdgeTrace.from_packet(encode("spb", 0, 9, led_keys="both"), timing)
    x, _ = sampling.sample(
        trace, n, cam_fps, exposure_s=100e-6, start_s=0.1 * seed, low=40, high=160,
        noise_sigma=2.0, rng=seed,
    )  # fmt: skip
    return x


def run(report) -> None:
    import time

    fit_frames, count_frames = [], []
    records = []
    for seed, (header, fps) in enumerate(
        [
            ("long", 29.97),
            ("short", 29.97),
            ("long", 30.03),
            ("short", 29.91),
            ("long", 30.0),
        ]
    ):
        x = _samples(header, fps, 2000, seed)
        lv = spb.binarize(x)
        records.append(lv[:600])
        params = spb.fit_params(x)
        fit_frames.append(spb.frames_to_reach(lv, 0.01, "phase_fit", **params) or 2000)
        count_frames.append(spb.frames_to_reach(lv, 0.01, "count") or 2000)
    f, c = float(np.mean(fit_frames)), float(np.mean(count_frames))
    report.figure("spb: frames to ±0.01, phase fit (mean of 5)", f, "frames")
    report.figure("spb: frames to ±0.01, counter eq. 5.24 (mean of 5)", c, "frames")
    report.figure("spb: frame-count ratio counter / phase fit", c / f, "x")

    def timed(fn) -> float:
        t0 = time.perf_counter()
        for lv in records:
            fn(lv)
        return (time.perf_counter() - t0) / len(records)

    report.compare(
        "spb: phase fit on 600 frames", timed(spb.estimate_phase_fit), timed(spb.estimate_count),
        "counter",
    )  # fmt: skip
