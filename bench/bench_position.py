"""Positioning accuracy and speed.

Accuracy next to time (issue 15): RBL (level), RBL + the full-attitude refinement (the default
``position.locate``), SQPnP and PnP-RANSAC on 100 warehouse scenes per beacon count (4, 8, 12, 20,
50 nearest beacons of a 4 m grid under a 6-8 m ceiling; camera tilted 0-2 deg; rays with the
dissertation's error model, eq. 7.1-7.3) with 0 % and 30 % outliers (shuffled identities, §7.3.1;
one outlier is a ray turned by 10-170 deg about the optical axis). Per method: the median over
scenes of the time ratio against cv2.solvePnPRansac on the same scene (> 1: faster than it) and
the median 2D position error.

Speed: RBL batched over frames against cv2.solvePnPRansac, against MEX (thesis: >= 1000x) and
HIAL (thesis: ~500x), all in this process. Thesis figures (Matlab, i7-9750H): RBL 56 us, HIAL
28 ms, MEX 278 ms for 12 beacons.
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


BEACON_COUNTS = (4, 8, 12, 20, 50)
OUTLIER_FRACTIONS = (0.0, 0.3)
SCENES = 100
MAX_TILT_DEG = 2.0


def _cv2_ransac(obj: np.ndarray, img: np.ndarray, threshold: float = 0.02):
    import cv2

    return cv2.solvePnPRansac(obj, img, np.eye(3), None, reprojectionError=threshold)


def _with_outliers(rays: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    from ringdot.sim.montecarlo import shuffle_outliers

    k = int(round(fraction * len(rays)))
    if k == 0:
        return rays
    if k >= 2:
        return shuffle_outliers(rays, k, rng)[0]
    i = rng.integers(len(rays))
    a = rng.choice([-1.0, 1.0]) * math.radians(rng.uniform(10.0, 170.0))
    c, s = math.cos(a), math.sin(a)
    out = rays.copy()
    out[i, :2] = [c * rays[i, 0] - s * rays[i, 1], s * rays[i, 0] + c * rays[i, 1]]
    return out


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def accuracy(report, scenes: int = SCENES) -> None:
    """Median time ratio vs solvePnPRansac and median 2D error per method, beacon count, outliers."""
    from ringdot.position import AngularErrorModel, locate, locate_pnp, locate_rbl
    from ringdot.position.bearings import rays_to_bearings
    from ringdot.sim.montecarlo import hall_scene, perturb_rays

    model = AngularErrorModel()
    threshold = float(model.tolerance(5.0))  # PnP-RANSAC: the inlier tolerance of eq. 7.25
    methods = {
        "RBL": lambda b, r: locate_rbl(b, *rays_to_bearings(r)),
        "RBL+full-attitude": lambda b, r: locate(b, r),
        "SQPnP": lambda b, r: locate_pnp(b, rays=r),
        "PnP-RANSAC": lambda b, r: locate_pnp(b, rays=r, ransac=True, reprojection_error=threshold),
    }
    rng = np.random.default_rng(15)
    for n in BEACON_COUNTS:
        for fraction in OUTLIER_FRACTIONS:
            ratios = {m: [] for m in methods}
            errors = {m: [] for m in methods}
            for _ in range(scenes):
                s = hall_scene(rng, tilt=math.radians(rng.uniform(0.0, MAX_TILT_DEG)), n_beacons=n)
                rays = _with_outliers(perturb_rays(s.rays, s.distance, model, rng), fraction, rng)
                obj = np.ascontiguousarray(s.beacons, dtype=np.float64)
                img = np.ascontiguousarray(rays[:, :2] / rays[:, 2:3], dtype=np.float64)
                _, t_base = _timed(lambda obj=obj, img=img: _cv2_ransac(obj, img, threshold))
                for name, fn in methods.items():
                    pose, t = _timed(lambda fn=fn, s=s, rays=rays: fn(s.beacons, rays))
                    ratios[name].append(t_base / t)
                    err = math.hypot(pose.x - s.camera[0], pose.y - s.camera[1])
                    errors[name].append(err if pose.valid else math.inf)
            for name in methods:
                label = f"{name}, {n} beacons, {int(100 * fraction)} % outliers"
                report.figure(f"{label}: median time ratio", float(np.median(ratios[name])), "x")
                report.figure(
                    f"{label}: median 2D error", 100 * float(np.median(errors[name])), "cm"
                )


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
    from ringdot.position import locate_hial, locate_mex, locate_rbl, locate_rbl_batch

    accuracy(report)
    rng = np.random.default_rng(2024)
    frames = 200
    for n in (4, 12, 50):
        b, az, el, rays = _scene(n, rng)
        obj = np.ascontiguousarray(b, dtype=np.float64)
        img = np.ascontiguousarray(rays[:, :2] / rays[:, 2:3], dtype=np.float64)
        t_pnp = best_time(lambda obj=obj, img=img: _cv2_ransac(obj, img))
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
