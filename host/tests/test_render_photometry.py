"""Renderer photometry: sums = area x gain x exact on-fraction; noise, saturation, blur, traces."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.protocol import default_timing, encode
from ringdot.protocol.trace import EdgeTrace
from ringdot.sampling import sample
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.trajectory import Trajectory

H = 2.0  # beacon height above the camera
GEOM = {"dot_diameter": 0.1, "ring_inner": 0.2, "ring_outer": 0.3}


def overhead_site():
    return site_from_dict({"beacons": [{"id": 1, "position": [0.0, 0.0, H], "geometry": GEOM}]})


def expected_areas(cam):
    """Pixel areas of ring and dot straight overhead, equidistant lens: radius f * atan(r / H)."""
    f = cam.fx
    r = lambda d: f * np.arctan(d / 2 / H)  # noqa: E731
    ring = np.pi * (r(GEOM["ring_outer"]) ** 2 - r(GEOM["ring_inner"]) ** 2)
    dot = np.pi * r(GEOM["dot_diameter"]) ** 2
    return ring, dot


def render_one(source, **kw):
    cam = equidistant(321, 321, 185.0)
    kw.setdefault("fps", 10.0)
    r = Renderer(overhead_site(), cam, Trajectory.static(0, 0, 0, duration=0.5), {1: source}, **kw)
    return cam, r


def test_steady_beacon_sum_is_gain_times_projected_area():
    cam, r = render_one(SteadySource(1.0, 1.0), gain=1000.0, bit_depth=16, supersample=8)
    img, _ = r.render(0)
    ring, dot = expected_areas(cam)
    assert img.dtype == np.uint16
    assert float(img.sum()) == pytest.approx(1000.0 * (ring + dot), rel=3e-3)


@pytest.mark.parametrize("ring_on, dot_on", [(0.25, 1.0), (1.0, 0.0), (0.0, 0.6), (0.5, 0.5)])
def test_sum_scales_with_each_led_on_fraction(ring_on, dot_on):
    cam, r = render_one(SteadySource(ring_on, dot_on), gain=1000.0, bit_depth=16, supersample=8)
    img, _ = r.render(0)
    ring, dot = expected_areas(cam)
    assert float(img.sum()) == pytest.approx(
        1000.0 * (ring_on * ring + dot_on * dot), rel=5e-3, abs=200
    )


def test_on_fraction_of_an_edge_trace_within_the_exposure():
    # ring on during [0.4 ms, 0.65 ms) of each 1 ms exposure at t = k * 0.1 s: 25 %; dot always on
    exposure = 1e-3
    starts = np.arange(5) * 0.1
    t = np.concatenate([[0.0], np.sort(np.concatenate([starts + 0.4e-3, starts + 0.65e-3]))])
    levels = np.array([[0, 1]] + [[1, 1], [0, 1]] * 5)
    trace = EdgeTrace(t, levels)
    cam, r = render_one(
        trace, gain=1000.0, bit_depth=16, supersample=8, phases={1: 0.0}, exposure_s=exposure
    )
    np.testing.assert_allclose(r.fractions(1), [[0.25, 1.0]] * 5, atol=1e-9)
    ring, dot = expected_areas(cam)
    for pos in range(5):
        img, _ = r.render(pos)
        assert float(img.sum()) == pytest.approx(1000.0 * (0.25 * ring + dot), rel=5e-3)


def test_renderer_and_sample_model_share_the_exposure_window():
    # same frame stamps, same trace, no beacon clock offset: the renderer's on-fractions are what
    # ringdot.sampling.sample integrates (one exposure convention, [t, t + S])
    rng = np.random.default_rng(7)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 0.5, 400))])
    trace = EdgeTrace(t, rng.integers(0, 2, (t.size, 2)))
    _, r = render_one(trace, fps=30.0, phases={1: 0.0}, exposure_s=3e-3)
    n = len(r.frame_time)
    ring, stamps = sample(trace, n, 30.0, exposure_s=3e-3, low=0.0, high=1.0, weights=(1.0, 0.0))
    dot, _ = sample(trace, n, 30.0, exposure_s=3e-3, low=0.0, high=1.0, weights=(0.0, 1.0))
    np.testing.assert_allclose(stamps, r.frame_time, atol=1e-12)
    np.testing.assert_allclose(r.fractions(1), np.column_stack((ring, dot)), atol=1e-9)


def test_encoder_trace_brightness_follows_on_time_with_random_phase():
    packet = encode("rupsook", 5, 9, header="long", led_keys="ring_dot")
    trace = EdgeTrace.from_packet(packet, default_timing("rupsook", 30.0, 9, "long"))
    cam = equidistant(321, 321, 185.0, fps=30.0, exposure_s=2e-3)
    r = Renderer(
        overhead_site(),
        cam,
        Trajectory.static(0, 0, 0, duration=1.0),
        {1: trace},
        gain=500.0,
        bit_depth=16,
        seed=4,
    )
    phase = r.clock_phase[1]
    assert 0.0 <= phase < 1.0 / 30.0
    direct = trace.on_time(phase + r.frame_time, phase + r.frame_time + 2e-3)
    np.testing.assert_allclose(r.fractions(1), direct, atol=1e-12)
    ring, dot = expected_areas(cam)
    sums = np.array([r.render(i)[0].sum() for i in range(len(r))], dtype=float)
    predicted = 500.0 * (direct[:, 0] * ring + direct[:, 1] * dot)
    np.testing.assert_allclose(sums, predicted, rtol=0.02, atol=300)
    assert sums.max() > 1.5 * sums.min()  # ring (large) and dot (small) frames differ


def test_saturation_and_bit_depth():
    _, r = render_one(SteadySource(), gain=5000.0)
    img, _ = r.render(0)
    assert img.dtype == np.uint8 and img.max() == 255
    _, r = render_one(SteadySource(), gain=5000.0, bit_depth=10)
    assert r.render(0)[0].max() == 1023
    _, r = render_one(SteadySource(), gain=5000.0, saturation=180)
    assert r.render(0)[0].max() == 180


def test_read_and_shot_noise_levels():
    _, r = render_one(SteadySource(0.0, 0.0), read_noise=5.0, black_level=60.0, seed=1)
    img, _ = r.render(0)
    assert abs(img.mean() - 60.0) < 0.2 and abs(img.std() - 5.0) < 0.2
    # shot noise: variance grows with the signal (flat bright patch in the ring)
    cam, r = render_one(SteadySource(1.0, 0.0), gain=100.0, shot_noise=4.0, seed=2, bit_depth=12)
    quiet = (
        render_one(SteadySource(1.0, 0.0), gain=100.0, bit_depth=12)[1].render(0)[0].astype(float)
    )
    noisy = np.stack([r.render(i)[0].astype(float) for i in range(5)])
    full = quiet == 100.0  # pixels fully inside the ring
    assert full.sum() > 50
    var = (noisy[:, full] - 100.0).var()
    assert var == pytest.approx(400.0, rel=0.15)  # shot_noise * signal = 4 * 100


def test_blur_keeps_energy_and_lowers_the_peak():
    _, sharp = render_one(SteadySource(), gain=1000.0, bit_depth=16)
    _, blurred = render_one(SteadySource(), gain=1000.0, bit_depth=16, blur_sigma=1.5)
    a, b = sharp.render(0)[0], blurred.render(0)[0]
    assert b.max() < a.max()
    assert float(b.sum()) == pytest.approx(float(a.sum()), rel=0.01)


def test_default_frame_is_black_without_beacons():
    _, r = render_one(SteadySource(0.0, 0.0))
    img, _ = r.render(0)
    assert img.shape == (321, 321) and img.max() == 0
