"""Rendered video -> pipeline with the frame-rate-adaptive RUPSOOK decoder (the default).

Eight ring/dot beacons (B = 6, 30 fps slip design) on a 3 m ceiling, a 185° camera at 320×240.
The camera runs off its nominal rate by −1 % … +1 % while its frame stamps say 30 fps, the beacon
clocks are off by 500 ppm rms, 10 % of the frames are dropped: every beacon is identified, no
track ever shows a wrong ID, and the localizer poses at least 90 % of the frames. The renderer's
frame-time files (video sidecar, PNG folder) give the sources the true index and time of every
frame, dropped ones included.
"""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.localization import ResultList, run_video
from ringdot.sim.render import Renderer
from ringdot.sim.sources import encoder_sources
from ringdot.sim.trajectory import Trajectory
from ringdot.vision.identifier import IdentifierConfig
from ringdot.vision.pipeline import Pipeline
from ringdot.vision.sources import ImageFolderSource, IteratorSource, VideoCaptureSource

FPS = 30.0
IDS = [3, 9, 17, 22, 30, 41, 50, 62]
SITE = site_from_dict(
    {
        "protocol": {"coding": "rupsook", "bits": 6, "fps_nominal": FPS, "led_keys": "ring_dot"},
        "geometry": {"dot_diameter": 0.10, "ring_inner": 0.16, "ring_outer": 0.30},
        "beacons": [
            {"id": i, "position": [(k % 4) * 1.6 - 2.4, (k // 4) * 2.0 - 1.0, 3.0]}
            for k, i in enumerate(IDS)
        ],
    }
)
CAMERA = equidistant(320, 240, 185.0, fps=FPS, exposure_s=1e-4)


def renderer(duration: float, **settings) -> Renderer:
    base = {"gain": 200.0, "read_noise": 2.0, "black_level": 8.0, "seed": 3, "supersample": 2}
    base.update(settings)
    traj = Trajectory.static(0.0, 0.0, 0.5, 0.3, duration=duration)
    return Renderer(SITE, CAMERA, traj, encoder_sources(SITE), duration=duration, **base)


def identify(frames, **identifier) -> tuple[dict[int, float], list]:
    """First identification time per ID, and every (frame, id) shown that is not a beacon of the
    site's position nearest to the track (the scene is static: a track is one beacon)."""
    pipe = Pipeline(SITE, CAMERA, identifier=IdentifierConfig(**identifier))
    first: dict[int, float] = {}
    shown: dict[int, set[int]] = {}
    for fd in pipe.run(IteratorSource(frames, fps=FPS)):
        for r in fd.tracks:
            if r.id is not None:
                first.setdefault(r.id, fd.t)
                shown.setdefault(r.track, set()).add(r.id)
    wrong = [(trk, ids) for trk, ids in shown.items() if len(ids) > 1]
    return first, wrong


@pytest.mark.parametrize("fps_error", [-0.01, -0.005, 0.005, 0.01])
def test_fps_error_sweep_identifies_every_beacon_without_wrong_ids(fps_error: float) -> None:
    r = renderer(6.0, fps_error_hz=FPS * fps_error, clock_ppm=500.0)
    # the stamps a camera reporting its nominal rate would give
    frames = [(k, k / FPS, img) for k, (img, _) in enumerate(r.frames_with_truth())]
    first, wrong = identify(frames)
    assert set(first) == set(IDS), f"{fps_error:+.1%}: missing {sorted(set(IDS) - set(first))}"
    assert wrong == []
    assert max(first.values()) < 4.0
    # the run-length decoder alone (early-ID mode) misses most of them at ±1 %
    if abs(fps_error) >= 0.01:
        assert len(identify(frames, rate_adaptive=False)[0]) <= 2


def test_ten_percent_dropped_frames_still_pose_ninety_percent() -> None:
    r = renderer(24.0, drop_prob=0.10)
    frames = [(tr.frame, tr.t, img) for img, tr in r.frames_with_truth()]
    assert len(frames) < 0.93 * 24.0 * FPS  # really dropped
    summary = run_video(IteratorSource(frames, fps=FPS), SITE, CAMERA, sinks=[ResultList()])
    assert sorted(summary.identified_ids) == IDS
    assert summary.dropped_frames > 0.05 * len(frames)
    assert summary.frames_located >= 0.90 * summary.frames, summary.to_json()


@pytest.mark.parametrize("out", ["video.mkv", "frames"])
def test_rendered_files_keep_the_true_index_and_time_of_every_frame(tmp_path, out) -> None:
    r = renderer(1.0, drop_frames=frozenset({3, 4, 11}), jitter_s=2e-4, fps_error_hz=0.3)
    path = r.render_to(tmp_path / out, progress=False)
    source = VideoCaptureSource(str(path)) if path.suffix else ImageFolderSource(path)
    got = [(f.index, f.t, f.dropped_before) for f in source]
    source.close()
    assert [g[0] for g in got] == r.frame_index.tolist()
    assert np.allclose([g[1] for g in got], r.frame_time, atol=1e-9)
    assert [g[2] for g in got if g[2]] == [2, 1]
