"""Small, dim beacons: the project's default fixture (2 cm dot, 8 cm ring) 4–6 m above the default
camera (185°, 1280×1024, 100 µs exposure, 30 fps), eight RUPSOOK beacons with the site's default
9-bit IDs. They are blobs of a few pixels some tens of LSB above the black level, below the old
fixed Q = 40, and their dot-only frames often below any threshold. The detector's noise-adapted
threshold finds them and the identifier decodes each track's aperture intensity in every frame:
at least 7 of 8 are identified within 5 s and no track shows a wrong ID."""

from __future__ import annotations

import numpy as np
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.sim.render import Renderer
from ringdot.sim.sources import encoder_sources
from ringdot.sim.trajectory import Trajectory
from ringdot.vision.detector import DetectorConfig
from ringdot.vision.identifier import IdentifierConfig
from ringdot.vision.pipeline import Pipeline
from ringdot.vision.sources import IteratorSource

FPS = 30.0
IDS = [3, 9, 17, 22, 30, 41, 50, 62]


def scene():
    rng = np.random.default_rng(2)
    # a 4 × 2 grid 2 m apart (beacons must not merge in the image), jittered, 4–6 m high
    grid = np.array([[x, y] for y in (-1.0, 1.0) for x in (-3.0, -1.0, 1.0, 3.0)])
    xy = grid + rng.uniform(-0.4, 0.4, grid.shape)
    z = rng.uniform(4.0, 6.0, len(IDS))
    site = site_from_dict(
        {
            "protocol": {"coding": "rupsook", "fps_nominal": FPS, "led_keys": "ring_dot"},
            "beacons": [
                {"id": i, "position": [float(p[0]), float(p[1]), float(h)]}
                for i, p, h in zip(IDS, xy, z, strict=True)
            ],
        }
    )
    camera = equidistant(1280, 1024, 185.0, fps=FPS, exposure_s=100e-6)
    traj = Trajectory.static(0.0, 0.0, 0.5, 0.3, duration=5.0)
    r = Renderer(
        site,
        camera,
        traj,
        encoder_sources(site),
        duration=5.0,
        gain=200.0,
        read_noise=2.0,
        black_level=8.0,
        seed=3,
        supersample=2,
    )
    frames, truths = [], []
    for image, truth in r.frames_with_truth():
        frames.append((truth.frame, truth.t, image))
        truths.append(truth)
    return site, camera, frames, truths


def test_default_geometry_at_four_to_six_metres_is_identified() -> None:
    site, camera, frames, truths = scene()
    assert site.geometry.dot_diameter == 0.02 and site.geometry.ring_outer == 0.08
    peak = max(int(img.max()) for _, _, img in frames[:30])
    assert peak < 255  # dim: nowhere near saturation
    first: dict[int, float] = {}
    wrong = []
    pipe = Pipeline(site, camera)
    for fd, truth in zip(pipe.run(IteratorSource(frames, fps=FPS)), truths, strict=True):
        views = [v for v in truth.views if v.kind == "beacon" and v.in_image]
        pts = np.array([(v.u, v.v) for v in views])
        for r in fd.tracks:
            if r.id is None:
                continue
            j = int(np.argmin(np.hypot(pts[:, 0] - r.u, pts[:, 1] - r.v)))
            if views[j].id != r.id:
                wrong.append((fd.frame, r.id, views[j].id))
            else:
                first.setdefault(r.id, fd.t)
    assert wrong == []
    assert len(first) >= 7, first
    # the signal quality (aperture swing over its noise) of every identified track
    quality = [st.signal_quality for st in pipe.identifier.states.values() if st.id is not None]
    assert len(quality) >= 7 and min(quality) > 10.0, quality
    assert max(first.values()) <= 5.0
    # the fixed Q = 40 with the blobs' own intensity sums (the previous defaults) misses most
    old = Pipeline(
        site,
        camera,
        detector=DetectorConfig(threshold=40.0),
        identifier=IdentifierConfig(aperture_signal=False),
    )
    found = {r.id for fd in old.run(IteratorSource(frames, fps=FPS)) for r in fd.tracks if r.id}
    assert len(found) <= 4
