"""Positioning speed: RBL (single call and batched over frames) against cv2.solvePnPRansac on
the same scenes, against MEX (thesis: >= 1000x) and HIAL (thesis: ~500x), all in this process.

Thesis figures (Matlab, i7-9750H): RBL 56 us, HIAL 28 ms, MEX 278 ms for 12 beacons.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
try:
    from run import best_time
except ImportError:  # pragma: no cover - run standalone

    def best_time(fn, repeat=5, min_time=0.2):
        best = float("inf")
        for _ in range(repeat):
            n, t0 = 0, time.perf_counter()
            while True:
                fn()
                n += 1
                if time.perf_counter() - t0 >= min_time:
                    break
            best = min(best, (time.perf_counter() - t0) / n)
        return best


def _scene(n: int, rng: np.random.Generator):
    """n ceiling beacons over a 20 m x 20 m area, camera inside, +-0.4 deg noise."""
    from ringdot.position import predict_bearings
    from ringdot.position.backproject import bearings_to_rays

    b = np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(3.0, 5.0, n)])
    cam = np.array([*rng.uniform(-4, 4, 2), 0.5])
    heading = rng.uniform(-math.pi, math.pi)
    az, el = predict_bearings(b, *cam, heading)
    az = az + rng.uniform(-1, 1, n) * math.radians(0.4)
    rays = bearings_to_rays(az, el)
    return b, az, el, rays


def run(report) -> None:
    import cv2
    from ringdot.position import locate_hial, locate_mex, locate_rbl, locate_rbl_batch

    rng = np.random.default_rng(2024)
    frames = 200
    for n in (4, 8, 12, 20, 50):
        b, az, el, rays = _scene(n, rng)
        obj = np.ascontiguousarray(b, dtype=np.float64)
        img = np.ascontiguousarray(rays[:, :2] / rays[:, 2:3], dtype=np.float64)
        cam = np.eye(3)

        def pnp(obj=obj, img=img, cam=cam):
            cv2.solvePnPRansac(obj, img, cam, None, reprojectionError=0.02)

        t_pnp = best_time(pnp)
        t_rbl = best_time(lambda b=b, az=az, el=el: locate_rbl(b, az, el))
        report.compare(
            f"RBL single call, {n} beacons",
            t_rbl,
            t_pnp,
            "solvePnPRansac",
            per="estimate",
        )
        many = az[None, :] + rng.uniform(-1, 1, (frames, n)) * math.radians(0.2)
        t_batch = best_time(lambda b=b, many=many: locate_rbl_batch(b, many), repeat=3) / frames
        report.compare(
            f"RBL batched ({frames} frames), {n} beacons",
            t_batch,
            t_pnp,
            "solvePnPRansac",
            per="estimate",
        )

    b, az, el, rays = _scene(12, rng)
    t_rbl = best_time(lambda: locate_rbl(b, az, el))
    bounds = (-11.0, 11.0, -11.0, 11.0)
    t_mex_full = best_time(
        lambda: locate_mex(b, az, bounds=bounds, step=0.02, coarse_step=None),
        repeat=1,
        min_time=0.0,
    )
    report.compare(
        "RBL vs MEX (exhaustive 2 cm grid, 22 x 22 m), 12 beacons",
        t_rbl,
        t_mex_full,
        "MEX",
        per="estimate",
    )
    t_mex = best_time(lambda: locate_mex(b, az, bounds=bounds), repeat=3)
    report.compare(
        "RBL vs MEX (coarse-to-fine to 2 cm), 12 beacons",
        t_rbl,
        t_mex,
        "MEX c2f",
        per="estimate",
    )
    t_hial = best_time(lambda: locate_hial(b, az, el), repeat=3)
    report.compare("RBL vs HIAL, 12 beacons", t_rbl, t_hial, "HIAL", per="estimate")
    t_nm = best_time(lambda: locate_rbl(b, az, el, refine="nelder-mead"), repeat=3)
    report.compare(
        "RBL LM refinement vs Nelder-Mead, 12 beacons",
        t_rbl,
        t_nm,
        "RBL+Nelder-Mead",
        per="estimate",
    )


if __name__ == "__main__":
    from run import Report

    run(Report())
