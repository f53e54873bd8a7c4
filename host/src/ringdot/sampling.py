"""Global-shutter camera model (dissertation §2.1, eq. 2.3–2.5), vectorized and exact.

Exposure convention (shared with :mod:`ringdot.sim.render`, see :func:`exposure_window`): the time
stamp t_n of a frame is the *start* of its exposure, and the frame integrates the light over
[t_n, t_n + S]. Eq. 2.3 labels the same integral by its end instant t_0 = t_n + S. The light of a
beacon is piecewise constant (an :class:`EdgeTrace`), so the integral is exact:
:meth:`EdgeTrace.on_time` gives each LED's on-fraction of every window at once. The scalar is

    x_n = low + (high − low) · (w_ring · f_ring + w_dot · f_dot) / (w_ring + w_dot) + noise_n

(``low``: both LEDs dark; ``high``: both fully on; ``weights``: each LED's contribution, e.g. blob
areas), then saturated at ``saturation`` and quantized to ``bit_depth`` bits. Frame n is taken at
start_s + n / (fps + fps_error_hz) + jitter_n with jitter_n uniform in [−jitter_s, jitter_s].
"""

from __future__ import annotations

import numpy as np

from ringdot.errors import RingdotError
from ringdot.protocol.trace import EdgeTrace


def frame_times(
    n_frames: int,
    fps: float,
    *,
    fps_error_hz: float = 0.0,
    jitter_s: float = 0.0,
    start_s: float = 0.0,
    rng=None,
) -> np.ndarray:
    """Time stamps (starts of the exposure windows) of ``n_frames`` frames."""
    if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 0:
        raise RingdotError(f"n_frames must be a non-negative integer, got {n_frames!r}")
    f = fps + fps_error_hz
    if not (fps > 0 and f > 0):
        raise RingdotError(f"frame rate must be positive, got fps={fps} with error {fps_error_hz}")
    if jitter_s < 0:
        raise RingdotError(f"jitter_s must not be negative, got {jitter_s}")
    t = start_s + np.arange(int(n_frames), dtype=np.float64) / f
    if jitter_s > 0:
        t = t + np.random.default_rng(rng).uniform(-jitter_s, jitter_s, t.size)
    return t


def exposure_window(t, exposure_s: float):
    """The exposure window ``(t0, t1)`` of frames stamped ``t`` (scalar or array).

    The one convention of the host's camera models (SPEC §6 camera model): a frame's time stamp is
    the start of its exposure, the window is ``[t, t + S]`` (global shutter, every pixel at once).
    """
    return t, t + exposure_s


def levels_for_keys(
    led_keys: str, a_low: float, a_high: float, weights: tuple[float, float] = (1.0, 1.0)
) -> tuple[float, float]:
    """(low, high) of :func:`sample` that make logical 0 read ``a_low`` and logical 1 read
    ``a_high``.

    ``both``: as given; ``ring``: only the ring lights; ``ring_dot``: logical 1 = ring (X), 0 = dot
    (Y), which needs w_ring ≠ w_dot.
    """
    wr, wd = weights
    w = wr + wd
    if led_keys == "both":
        return a_low, a_high
    if led_keys == "ring":
        if wr <= 0:
            raise RingdotError("ring keys need a positive ring weight")
        return a_low, a_low + (a_high - a_low) * w / wr
    if led_keys == "ring_dot":
        if wr == wd:
            raise RingdotError(
                "ring_dot keys need different ring and dot weights (X and Y must differ)"
            )
        # a_high = low + span·wr/w, a_low = low + span·wd/w
        span = (a_high - a_low) * w / (wr - wd)
        low = a_low - span * wd / w
        return low, low + span
    raise RingdotError(f"unknown led_keys {led_keys!r}")


def sample(
    trace: EdgeTrace,
    n_frames: int,
    fps: float,
    *,
    exposure_s: float,
    fps_error_hz: float = 0.0,
    jitter_s: float = 0.0,
    start_s: float = 0.0,
    low: float = 0.0,
    high: float = 255.0,
    weights: tuple[float, float] = (1.0, 1.0),
    noise_sigma: float = 0.0,
    saturation: float | None = None,
    bit_depth: int | None = None,
    rng=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Camera samples of ``trace`` (eq. 2.3–2.5): returns (samples (N,), frame time stamps (N,)),
    frame n exposing :func:`exposure_window` of its time stamp."""
    if not exposure_s > 0:
        raise RingdotError(f"exposure_s must be positive, got {exposure_s!r}")
    wr, wd = (float(w) for w in weights)
    if wr < 0 or wd < 0 or wr + wd <= 0:
        raise RingdotError(f"weights must be non-negative with a positive sum, got {weights!r}")
    if noise_sigma < 0:
        raise RingdotError(f"noise_sigma must not be negative, got {noise_sigma}")
    gen = np.random.default_rng(rng)
    t = frame_times(
        n_frames, fps, fps_error_hz=fps_error_hz, jitter_s=jitter_s, start_s=start_s, rng=gen
    )
    if t.size == 0:
        return np.zeros(0), t
    frac = trace.on_time(*exposure_window(t, exposure_s))
    x = low + (high - low) * (frac[:, 0] * wr + frac[:, 1] * wd) / (wr + wd)
    if noise_sigma > 0:
        x = x + gen.normal(0.0, noise_sigma, x.size)
    if saturation is not None:
        x = np.minimum(x, saturation)
    if bit_depth is not None:
        if int(bit_depth) != bit_depth or not 1 <= bit_depth <= 32:
            raise RingdotError(f"bit_depth must be an integer in 1..32, got {bit_depth!r}")
        x = np.clip(np.rint(x), 0, 2 ** int(bit_depth) - 1)
    return x, t
