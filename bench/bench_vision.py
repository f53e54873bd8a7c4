"""Vision benchmarks: ROI detector vs the full-frame pipeline, tracker + identifier cost, whole
decode rate.

Frames are drawn directly (ring/dot beacons sampled from their RUPSOOK symbol streams, noise on a
black level), so the figures measure the vision code, not the renderer. OpenCV runs on one thread
("one core").
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from ringdot.vision.detector import Detector, DetectorConfig, full_frame_blobs
from ringdot.vision.identifier import CodingGroup
from ringdot.vision.pipeline import Pipeline


def best_time(fn: Callable[[], object], repeat: int = 5, min_time: float = 0.2) -> float:
    """bench/run.py's timer (imported lazily: bench modules are loaded from their file)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run import best_time as timer

    return timer(fn, repeat=repeat, min_time=min_time)


N_BEACONS = 12
FPS = 120.0
BITS = 8


def _beacon_layout(w: int, h: int, n: int, rng: np.random.Generator) -> np.ndarray:
    cols = 4
    rows = (n + cols - 1) // cols
    pts = []
    for i in range(n):
        r, c = divmod(i, cols)
        pts.append(((c + 0.5) * w / cols, (r + 0.5) * h / rows))
    return np.array(pts) + rng.uniform(-20, 20, (n, 2))


def make_frames(w: int, h: int, n_frames: int, seed: int = 1) -> tuple[list[np.ndarray], list[int]]:
    """Frames of N_BEACONS RUPSOOK ring/dot beacons (X = ring on, Y = dot on), drifting slowly."""
    from ringdot.analysis.rupsook import design
    from ringdot.protocol.rupsook import encode_symbols

    rng = np.random.default_rng(seed)
    t_b = float(design(FPS, BITS, "long")["symbol_period_s"])
    ids = [int(i) for i in rng.choice(2**BITS, N_BEACONS, replace=False)]
    syms = [encode_symbols(i, BITS, "long") for i in ids]
    phase = rng.uniform(0, 1.0, N_BEACONS)
    centres = _beacon_layout(w, h, N_BEACONS, rng)
    vel = rng.uniform(-60, 60, (N_BEACONS, 2))
    noise = [rng.normal(8, 2, (h, w)).clip(0, 255).astype(np.uint8) for _ in range(4)]
    frames = []
    for k in range(n_frames):
        t = k / FPS
        img = noise[k % 4].copy()
        for i in range(N_BEACONS):
            s = syms[i][int((t + phase[i]) / t_b) % len(syms[i])]
            c = tuple(round(float(x)) for x in centres[i] + vel[i] * t)
            if s == "H":
                cv2.circle(img, c, 12, 210, 4)
            else:
                cv2.circle(img, c, 4, 230, -1)
        frames.append(img)
    return frames, ids


def demo_frames(n: int = 4) -> list[np.ndarray]:
    """Frames of the demo warehouse (1280×1024, 12 beacons) from the renderer, Python encoders."""
    from ringdot.demo.run import make_renderer
    from ringdot.demo.scenario import warehouse
    from ringdot.sim.sources import encoder_sources

    scn = warehouse(short=True)
    r = make_renderer(scn, encoder_sources(scn.site))
    step = max(1, len(r) // n)
    return [r.render(i * step)[0] for i in range(n)]


def detector_cases() -> dict[str, np.ndarray]:
    """The frames the detector is timed on: ordinary and worst cases (SPEC of issue 16 item 3)."""
    rng = np.random.default_rng(4)
    demo = demo_frames(2)[1]
    h, w = demo.shape
    noisy = np.clip(demo.astype(np.float64) + rng.normal(0, 10, demo.shape), 0, 255).astype(
        np.uint8
    )
    hot = demo.copy()
    hot[rng.integers(0, h, 1000), rng.integers(0, w, 1000)] = 255
    many = rng.normal(8, 2, (h, w)).clip(0, 255).astype(np.uint8)
    for x, y in zip(rng.uniform(20, w - 20, 400), rng.uniform(20, h - 20, 400), strict=True):
        c = (round(float(x)), round(float(y)))
        if rng.random() < 0.5:
            cv2.circle(many, c, 7, 210, 2)
        else:
            cv2.circle(many, c, 3, 230, -1)
    drawn, _ = make_frames(w, h, 4)
    return {
        "demo frame": demo,
        "drawn 12 beacons": drawn[3],
        "read noise sigma 10": noisy,
        "1000 hot pixels": hot,
        "400 beacons": many,
    }


def _bench_detector(report) -> None:
    """ROI detector vs the full-frame pipeline (same Grana labelling) on every case, interleaved
    (ours, baseline, next case, …, repeated) and in CPU time, so neither side gets a warmer cache
    or a quieter machine; the best of the repetitions counts."""
    cases = detector_cases()
    cfg = DetectorConfig()
    det = Detector(cfg)
    for name, img in cases.items():
        ours_b, base_b = det.detect(img), full_frame_blobs(img, cfg)
        assert len(ours_b) == len(base_b), name
        for x, y in zip(ours_b, base_b, strict=True):
            assert x.area == y.area and abs(x.u - y.u) + abs(x.v - y.v) < 1e-9, name
    best = {name: [np.inf, np.inf] for name in cases}
    reps = 7
    for _ in range(reps):
        for name, img in cases.items():
            for k, fn in enumerate((det.detect, lambda im: full_frame_blobs(im, cfg))):
                t0 = time.process_time()
                n = 0
                while True:
                    fn(img)
                    n += 1
                    dt = time.process_time() - t0
                    if dt >= 0.05:
                        break
                best[name][k] = min(best[name][k], dt / n)
    slower = []
    for name, (ours, base) in best.items():
        det.detect(cases[name])
        path = "full-frame path" if det.last_full_frame else f"{len(det.last_windows)} windows"
        h, w = cases[name].shape
        report.compare(f"detector {w}x{h} {name} ({path})", ours, base, "full-frame", per="frame")
        if ours > 1.1 * base:
            slower.append(name)
    report.figure("detector cases slower than full-frame (>10 %)", len(slower), str(slower))


def _pipeline(ids: list[int], detector_full: bool = False) -> Pipeline:
    group = CodingGroup("rupsook", BITS, "long", "ring_dot", frozenset(ids))
    pipe = Pipeline(groups=[group])
    if detector_full:
        cfg = pipe.detector.config
        pipe.detector.detect = lambda image: full_frame_blobs(image, cfg)  # type: ignore[method-assign]
    return pipe


def _bench_decode(report) -> None:
    w, h = 1280, 1024
    n = 240
    frames, ids = make_frames(w, h, n)

    def run(detector_full: bool) -> tuple[float, Pipeline]:
        pipe = _pipeline(ids, detector_full)
        t0 = time.perf_counter()
        for k, img in enumerate(frames):
            pipe.process(k, k / FPS, img)
        return (time.perf_counter() - t0) / n, pipe

    ours, pipe = min((run(False) for _ in range(2)), key=lambda r: r[0])
    found = set(pipe.identifier.first_identified)
    base, _ = run(True)
    report.compare(
        f"decode {w}x{h} ({len(found)}/{N_BEACONS} ids found)",
        ours,
        base,
        "full-frame pipeline",
        per="frame",
    )
    report.figure(f"decode {w}x{h} frames/s (target >= 120)", 1.0 / ours, "fps")

    # Tracker + identifier alone: the blobs of every frame are precomputed.
    det = Detector()
    blob_lists = [det.detect(img) for img in frames]
    det_time = best_time(lambda: det.detect(frames[5]))

    def track_identify() -> None:
        pipe = _pipeline(ids)
        for k, blobs in enumerate(blob_lists):
            tracks = pipe.tracker.update(k, k / FPS, blobs)
            pipe.identifier.forget(pipe.tracker.purged)
            pipe.identifier.update(k, k / FPS, tracks)

    ti = best_time(track_identify, repeat=3, min_time=0.0) / n
    report.compare(
        f"tracker + identifier, {N_BEACONS} tracks",
        ti,
        det_time,
        "ROI detector",
        per="frame",
    )


def run(report) -> None:
    cv2.setNumThreads(1)
    _bench_detector(report)
    _bench_decode(report)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run import Report

    run(Report())
