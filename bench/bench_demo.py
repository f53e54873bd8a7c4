"""Demo pipeline benchmarks on 3 s of the embedded warehouse scenario (rendered once, in memory):

- the whole localiser (vision pipeline + back-projection + bearings + RBL + pose filter) against
  the vision pipeline alone (detector, tracker, identifier): what positioning adds per frame;
- the localiser against real time at the camera's 30 fps (ratio > 1: faster than the camera);
- the renderer against the localiser (rendering is what bounds the demo's run time).

Figures are ratios against baselines measured in the same process (bench/run.py).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from ringdot.demo.run import demo_config, make_renderer
from ringdot.demo.scenario import warehouse
from ringdot.localization import Localizer
from ringdot.sim.sources import encoder_sources
from ringdot.vision.pipeline import Pipeline

SECONDS = 3.0


def _timer():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from run import best_time

    return best_time


def run(report) -> None:
    best_time = _timer()
    sc = dataclasses.replace(warehouse(short=True), duration=SECONDS)
    renderer = make_renderer(sc, encoder_sources(sc.site))
    t0 = time.perf_counter()
    frames = [(tr.frame, tr.t, img) for img, tr in renderer.frames_with_truth()]
    render_s = time.perf_counter() - t0
    n = len(frames)
    cfg = demo_config(sc)

    def localise() -> None:
        loc = Localizer(sc.site, sc.camera, cfg)
        for index, t, img in frames:
            loc.process(index, t, img)

    def vision_only() -> None:
        pipe = Pipeline(
            sc.site,
            sc.camera,
            detector=cfg.detector,
            tracker=cfg.tracker,
            identifier=cfg.identifier,
        )
        for index, t, img in frames:
            pipe.process(index, t, img)

    ours = best_time(localise, repeat=3, min_time=0.0)
    base = best_time(vision_only, repeat=3, min_time=0.0)
    report.compare("demo localiser (vision + RBL + filter)", ours, base, "vision only", "frame", n)
    report.compare(
        "demo localiser vs real time at 30 fps",
        ours,
        n / sc.camera.fps,
        "camera",
        "frame",
        n,
    )
    report.compare(
        "demo render (1280x1024, noise, mirror)",
        render_s,
        ours,
        "localiser",
        "frame",
        n,
    )
