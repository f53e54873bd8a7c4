"""RUPSOOK packet-error-rate map over SPB × threshold (dissertation §5.3.1, Figure 5.5, eq. 5.22).

For every SPB the beacon timing follows eq. 5.3/5.21; the camera model (eq. 2.3–2.5) samples
``packets`` receptions of one packet, with optional noise, jitter, camera frequency error and
saturation; each threshold Q decodes the same samples with a fixed threshold and single-packet
confirmation. PER = 1 − correct/packets.
"""

from __future__ import annotations

import math

import numpy as np

from ringdot.analysis.rupsook import timing_for
from ringdot.analysis.spb import spb_real
from ringdot.errors import RingdotError
from ringdot.protocol import EdgeTrace, encode
from ringdot.protocol.rupsook import decode_rupsook_batch, packet_length
from ringdot.sampling import sample


def parse_range(text: str, name: str) -> np.ndarray:
    """``a:b:step`` → a, a+step, … ≤ b (inclusive within 1e-9 of a step); a single number is one
    value."""
    try:
        parts = [float(p) for p in text.split(":")]
    except ValueError:
        raise RingdotError(f"--{name}: expected a:b:step, got {text!r}") from None
    if len(parts) == 1:
        return np.array(parts)
    if len(parts) != 3 or not parts[2] > 0 or parts[1] < parts[0]:
        raise RingdotError(f"--{name}: expected a:b:step with a ≤ b and step > 0, got {text!r}")
    a, b, step = parts
    count = int(math.floor((b - a) / step + 1e-9)) + 1
    if count > 100000:
        raise RingdotError(f"--{name}: {count} values is too many")
    return a + step * np.arange(count)


def default_id(bits: int, header: str) -> int:
    """Alternating bits (both data run lengths occur); LSB forced to 1 for the short header."""
    bid = int(("10" * 8)[:bits], 2)
    return bid | 1 if header == "short" else bid


def per_map(
    *,
    bits: int,
    fps: float,
    exposure_s: float,
    low: float,
    high: float,
    spb_values: np.ndarray,
    thresholds: np.ndarray,
    packets: int = 200,
    coding: str = "rupsook",
    header: str = "long",
    beacon_id: int | None = None,
    led_keys: str = "both",
    noise_sigma: float = 0.0,
    jitter_s: float = 0.0,
    cam_freq_error_hz: float = 0.0,
    saturation: float | None = None,
    bit_depth: int | None = None,
    seed: int = 0,
    max_runs: int = 10,
) -> dict[str, list]:
    """PER per (SPB, Q): ``{"spb": [..], "threshold": [..], "per": [[PER per Q] per SPB]}``."""
    if coding != "rupsook":
        raise RingdotError(
            f"per-map is defined for rupsook (SPB is a RUPSOOK parameter), got {coding!r}"
        )
    if int(packets) != packets or packets < 1:
        raise RingdotError(f"packets must be a positive integer, got {packets!r}")
    spb_values = np.asarray(spb_values, dtype=float)
    thresholds = np.asarray(thresholds, dtype=float)
    if spb_values.size == 0 or np.any(~(spb_values > 0)):
        raise RingdotError("SPB values must be positive")
    bid = default_id(bits, header) if beacon_id is None else beacon_id
    pkt = encode("rupsook", bid, bits, header=header, led_keys=led_keys)
    m = packet_length(bits, header)
    rng = np.random.default_rng(seed)
    per = np.ones((spb_values.size, thresholds.size))
    # with an exact frame rate M·SPB/2 is often an integer, and then every reception samples the
    # packet at the
    # same phases; independent runs with random start phases sample the phase space instead
    runs = int(min(packets, max_runs))
    per_run = [packets // runs + (1 if r < packets % runs else 0) for r in range(runs)]
    for i, spb in enumerate(spb_values.tolist()):
        timing = timing_for(fps, bits, header, spb)
        trace = EdgeTrace.from_packet(pkt, timing)
        real = (
            spb_real(spb, fps, packet_length(bits, header), cam_freq_error_hz)["exact"]
            if cam_freq_error_hz
            else spb
        )
        eff = real if math.isfinite(real) and real > 0 else spb
        frames_per_packet = m * max(eff, spb, 1.0) / 2.0
        good = np.zeros(thresholds.size)
        total = 0
        for want in per_run:
            n = int(math.ceil((want + 1.5) * frames_per_packet)) + 8
            x, _ = sample(
                trace,
                n,
                fps,
                exposure_s=exposure_s,
                fps_error_hz=cam_freq_error_hz,
                jitter_s=jitter_s,
                start_s=float(rng.uniform(0.0, 1.0 / fps)),
                low=low,
                high=high,
                noise_sigma=noise_sigma,
                saturation=saturation,
                bit_depth=bit_depth,
                rng=rng,
            )
            # receptions the frames contain: equivalent time n·c·T_B over M·T_B, minus the partial
            # first one
            receptions = max(1, min(want, int(math.floor(n * (2.0 / eff) / m)) - 1))
            total += receptions
            for j, q in enumerate(thresholds.tolist()):
                dets = decode_rupsook_batch(x, bits, header=header, threshold=q, confirm=1)
                good[j] += min(receptions, sum(1 for d in dets if d.id == bid))
        per[i] = 1.0 - good / total
    return {"spb": spb_values.tolist(), "threshold": thresholds.tolist(), "per": per.tolist()}


def plot_per_map(result: dict[str, list], path: str, title: str = "RUPSOOK PER") -> None:
    """Figure 5.5-style image: SPB on x, threshold on y, PER as grey level (black = 0), written as
    PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spb = np.asarray(result["spb"])
    q = np.asarray(result["threshold"])
    per = np.asarray(result["per"])
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=100)

    def edges(v):
        if v.size == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = (v[1:] + v[:-1]) / 2
        return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])

    mesh = ax.pcolormesh(
        edges(spb), edges(q), per.T, cmap="gray", vmin=0.0, vmax=1.0, shading="flat"
    )
    fig.colorbar(mesh, ax=ax, label="PER")
    ax.set_xlabel("samples per bit (SPB)")
    ax.set_ylabel("threshold Q")
    ax.set_title(title)
    fig.tight_layout()
    from ringdot.fileio import save_figure

    try:
        save_figure(fig, path, dpi=fig.dpi)
    finally:
        plt.close(fig)
