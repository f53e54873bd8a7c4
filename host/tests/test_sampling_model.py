"""Camera model (eq. 2.3–2.5): exact window integrals, timing, noise, saturation, quantization."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.rupsook import timing_for
from ringdot.errors import RingdotError
from ringdot.protocol import EdgeTrace, encode, packet_edges
from ringdot.sampling import exposure_window, frame_times, levels_for_keys, sample


def naive_on_time(trace: EdgeTrace, t0: float, t1: float, steps: int = 20000) -> np.ndarray:
    """Midpoint-rule integration with a fine time step (reference)."""
    ts = t0 + (np.arange(steps) + 0.5) * (t1 - t0) / steps
    return trace.level_at(ts).mean(axis=0)


def random_trace(rng, periodic: bool) -> EdgeTrace:
    t = np.cumsum(rng.uniform(0.001, 0.01, 40))
    t -= t[0]
    lev = rng.integers(0, 2, (40, 2))
    return EdgeTrace(t, lev, period=t[-1] + 0.004 if periodic else None)


@pytest.mark.parametrize("periodic", [False, True])
def test_on_time_equals_fine_integration(periodic):
    rng = np.random.default_rng(1)
    tr = random_trace(rng, periodic)
    t0 = rng.uniform(-0.05, 0.5 if periodic else 0.3, 25)
    t1 = t0 + rng.uniform(1e-4, 0.05, 25)
    got = tr.on_time(t0, t1)
    ref = np.array([naive_on_time(tr, a, b) for a, b in zip(t0, t1, strict=False)])
    assert np.max(np.abs(got - ref)) < 2e-4


def test_periodic_trace_far_from_origin():
    rng = np.random.default_rng(2)
    tr = random_trace(rng, True)
    t0 = rng.uniform(0, tr.period, 50)
    far = t0 + 1000 * tr.period
    assert np.allclose(tr.on_time(t0, t0 + 1e-3), tr.on_time(far, far + 1e-3), atol=1e-8)


def test_frame_stamp_is_the_start_of_the_exposure():
    # dark until 0.5 s, then on: the frame stamped 0.5 − S is dark, 0.5 − S/2 sees half, 0.5 full
    # (window [t, t + S]; eq. 2.3 at its end instant t + S)
    tr = EdgeTrace(np.array([0.0, 0.5]), np.array([[0, 0], [1, 1]]))
    s = 1e-3
    x, t = sample(tr, 3, 1.0, exposure_s=s, start_s=0.5 - s, low=10, high=110)
    assert x[0] == pytest.approx(10.0) and t[0] == pytest.approx(0.5 - s)
    x, _ = sample(tr, 1, 1.0, exposure_s=s, start_s=0.5 - s / 2, low=10, high=110)
    assert x[0] == pytest.approx(60.0)
    x, _ = sample(tr, 1, 1.0, exposure_s=s, start_s=0.5, low=10, high=110)
    assert x[0] == pytest.approx(110.0)


def test_exposure_window_starts_at_the_stamp():
    t = np.array([0.25, 1.0])
    assert np.array_equal(np.stack(exposure_window(t, 0.01)), np.stack((t, t + 0.01)))


def test_weights_and_keys():
    on_ring = EdgeTrace(np.array([0.0]), np.array([[1, 0]]))
    x, _ = sample(on_ring, 2, 30, exposure_s=1e-4, low=0, high=40, weights=(3.0, 1.0))
    assert np.allclose(x, 30.0)
    lo, hi = levels_for_keys("ring_dot", 40.0, 160.0, (3.0, 1.0))
    x_ring, _ = sample(on_ring, 1, 30, exposure_s=1e-4, low=lo, high=hi, weights=(3.0, 1.0))
    on_dot = EdgeTrace(np.array([0.0]), np.array([[0, 1]]))
    x_dot, _ = sample(on_dot, 1, 30, exposure_s=1e-4, low=lo, high=hi, weights=(3.0, 1.0))
    assert x_ring[0] == pytest.approx(160.0) and x_dot[0] == pytest.approx(40.0)
    with pytest.raises(RingdotError):
        levels_for_keys("ring_dot", 40, 160, (1.0, 1.0))


def test_frame_rate_error_and_jitter():
    t = frame_times(1000, 30.0, fps_error_hz=-0.1)
    assert np.allclose(np.diff(t), 1 / 29.9)
    tj = frame_times(5000, 30.0, jitter_s=1e-4, rng=3)
    dev = tj - np.arange(5000) / 30.0
    assert np.max(np.abs(dev)) <= 1e-4 and np.max(np.abs(dev)) > 0.9e-4
    assert abs(dev.mean()) < 1e-5


def test_noise_saturation_quantization():
    tr = EdgeTrace(np.array([0.0]), np.array([[1, 1]]))
    x, _ = sample(tr, 20000, 30, exposure_s=1e-4, low=0, high=100, noise_sigma=5.0, rng=4)
    assert abs(x.mean() - 100) < 0.2 and abs(x.std() - 5) < 0.1
    x, _ = sample(tr, 100, 30, exposure_s=1e-4, low=0, high=400, saturation=255)
    assert np.all(x == 255)
    x, _ = sample(
        tr, 2000, 30, exposure_s=1e-4, low=0, high=100.3, noise_sigma=3, bit_depth=6, rng=5
    )
    assert np.all(x == np.rint(x)) and x.max() <= 63 and x.min() >= 0


def test_periodic_packet_trace_equals_long_exact_trace():
    p = encode("rupsook", 37, 9, led_keys="both")
    t = timing_for(29.97, 9, "long", 3.6)
    periodic = EdgeTrace.from_packet(p, t)
    ticks, levels = packet_edges(p, t, 3100)  # ≈ 101 s
    exact = EdgeTrace.from_edges(ticks, levels, t.clock_hz)
    x1, _ = sample(periodic, 3000, 30.0, exposure_s=1e-4, start_s=0.01, low=0, high=100)
    x2, _ = sample(exact, 3000, 30.0, exposure_s=1e-4, start_s=0.01, low=0, high=100)
    # the periodic extension differs from the floor()-exact run by less than one tick per edge
    assert np.max(np.abs(x1 - x2)) <= 100 * 2 / (16e6 * 1e-4) + 1e-9


def test_bad_sampling_arguments():
    tr = EdgeTrace(np.array([0.0]), np.array([[1, 1]]))
    with pytest.raises(RingdotError, match="exposure"):
        sample(tr, 10, 30, exposure_s=0.0)
    with pytest.raises(RingdotError, match="frame rate"):
        sample(tr, 10, 0.0, exposure_s=1e-4)
    with pytest.raises(RingdotError, match="strictly increasing"):
        EdgeTrace(np.array([0.0, 0.0]), np.array([[1, 1], [0, 0]]))
    with pytest.raises(RingdotError, match="t1 > t0"):
        tr.on_time(np.array([1.0]), np.array([1.0]))
