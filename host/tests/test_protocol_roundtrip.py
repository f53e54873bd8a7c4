"""Every coding round-trips IDs through the camera model under ideal conditions (issue 2)."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.analysis.rupsook import timing_for
from ringdot.protocol import EdgeTrace, decode_samples, default_timing, encode, make_decoder
from ringdot.protocol.lookup import is_valid_id
from ringdot.sampling import exposure_window, levels_for_keys, sample

FPS = 30.0
KEYS = {
    "rupsook": "ring_dot",
    "tupsook": "ring_dot",
    "upsook": "both",
    "ufsook": "both",
    "lookup": "both",
}
WEIGHTS = {"ring_dot": (3.0, 1.0), "both": (1.0, 1.0), "ring": (1.0, 1.0)}


def simulate(
    coding, bid, bits, *, header="long", keys=None, receptions=5, start_s=0.0123, spb=3.6, **kw
):
    """Samples of ``receptions`` packet receptions of (coding, id) at 30 fps, ideal camera."""
    keys = keys or KEYS[coding]
    pkt = encode(coding, bid, bits, header=header, led_keys=keys)
    if coding == "rupsook":
        timing = timing_for(FPS, bits, header, spb)
        frames_per_packet = pkt.length * spb / 2  # M / c
    else:
        timing = default_timing(coding, FPS, bits)
        frames_per_packet = pkt.length * timing.symbol_period_s * FPS
    trace = EdgeTrace.from_packet(pkt, timing)
    if coding != "rupsook":
        start_s = ideal_start(trace, start_s)
    w = WEIGHTS[keys]
    low, high = levels_for_keys(keys, 40.0, 160.0, w)
    n = int(np.ceil((receptions + 1) * frames_per_packet)) + 2
    x, _ = sample(
        trace, n, FPS, exposure_s=100e-6, low=low, high=high, weights=w, start_s=start_s, **kw
    )
    return x


def ideal_start(trace, seed_s, exposure_s=100e-6):
    """A start time near ``seed_s`` at which no exposure window straddles a carrier edge ("ideal
    conditions": with an exact frame rate the sampling phase never moves, so a phase on an edge
    would stay there)."""
    t_cam = 1.0 / FPS
    k = np.arange(int(np.ceil(2 * trace.period / t_cam)) + 2)
    best = None
    for d in np.linspace(0.0, t_cam, 257)[:-1]:
        t = seed_s + d + k * t_cam
        f = trace.on_time(*exposure_window(t, exposure_s))
        dist = np.min(np.abs(f[..., None] - np.array([0.0, 0.5, 1.0])), axis=-1)
        if np.all(dist < 0.02):
            return seed_s + d
        best = best if best is not None else seed_s
    raise AssertionError("no ideal sampling phase found")


def receptions_for(coding, bid, bits, base):
    """UPSOOK's all-ones ID needs 3·confirm packets (a one-sided window, SPEC §9.4)."""
    from ringdot.protocol import default_confirm

    if coding == "upsook" and bid == (1 << bits) - 1:
        return 3 * default_confirm(bits + 2, bits) + 2
    return base


def expected_detections(coding, bits, receptions):
    from ringdot.protocol import default_confirm
    from ringdot.protocol.program import encode as _enc

    m = _enc(coding, 0 if coding != "rupsook" else 1, bits).length
    return max(1, receptions - default_confirm(m, bits) - 1)


@pytest.mark.parametrize("coding", ["rupsook", "tupsook", "upsook", "ufsook", "lookup"])
def test_every_id_b5(coding):
    bits = 5
    receptions = 6
    for bid in range(1 << bits):
        if coding == "lookup" and not is_valid_id(bid, bits):
            continue
        rec = receptions_for(coding, bid, bits, receptions)
        x = simulate(coding, bid, bits, receptions=rec, start_s=0.003 + 0.0071 * bid)
        ids = [d.id for d in decode_samples(coding, bits, x)]
        assert ids, f"{coding} id {bid}: nothing decoded"
        assert set(ids) == {bid}, f"{coding} id {bid}: decoded {ids}"
        assert len(ids) >= expected_detections(coding, bits, receptions)
        if coding == "rupsook":  # slip sampling: every reception after the confirmation decodes
            assert len(ids) >= receptions - 3


@pytest.mark.parametrize("coding", ["rupsook", "tupsook", "upsook", "ufsook", "lookup"])
@pytest.mark.parametrize("bits", [9, 16])
def test_sample_of_ids_b9_b16(coding, bits):
    rng = np.random.default_rng(bits)
    ids = [0, (1 << bits) - 1] + rng.integers(0, 1 << bits, 6).tolist()
    for bid in ids:
        if coding == "lookup" and not is_valid_id(bid, bits):
            continue
        rec = receptions_for(coding, bid, bits, 4)
        x = simulate(coding, bid, bits, receptions=rec, start_s=float(rng.uniform(0, 0.05)))
        got = {d.id for d in decode_samples(coding, bits, x)}
        assert got == {bid}, f"{coding} B={bits} id {bid}: decoded {got}"


@pytest.mark.parametrize("bid", [1, 21, 31])
def test_rupsook_short_header_and_all_keys(bid):
    for keys in ("both", "ring", "ring_dot"):
        for header in ("long", "short"):
            x = simulate("rupsook", bid, 5, header=header, keys=keys, receptions=5)
            got = [d.id for d in decode_samples("rupsook", 5, x, header=header)]
            assert got and set(got) == {bid}, (keys, header, got)


def test_rupsook_streaming_equals_batch():
    rng = np.random.default_rng(3)
    for bid, header, noise in [
        (37, "long", 0.0),
        (37, "short", 4.0),
        (300, "long", 8.0),
        (511, "short", 12.0),
    ]:
        x = simulate("rupsook", bid, 9, header=header, receptions=8, noise_sigma=noise, rng=rng)
        x = np.concatenate([x, rng.uniform(0, 200, 300), x])
        for thr in (None, 90.0):
            dec = make_decoder("rupsook", 9, header=header, threshold=thr)
            stream = [d for v in x for d in dec.push(float(v))]
            batch = decode_samples("rupsook", 9, x, header=header, threshold=thr)
            assert stream == batch


def test_detection_sample_is_the_completing_sample():
    x = simulate("upsook", 21, 5, receptions=4)
    dets = decode_samples("upsook", 5, x)
    dec = make_decoder("upsook", 5)
    for i, v in enumerate(x):
        for d in dec.push(float(v)):
            assert d.sample == i
    assert dets and all(dets[k + 1].sample - dets[k].sample == 7 for k in range(len(dets) - 1))


@pytest.mark.parametrize("coding", ["rupsook", "tupsook", "upsook", "ufsook", "lookup"])
def test_partial_bits_give_a_prefix(coding):
    bits, bid = 9, 0b101100101
    x = simulate(coding, bid, bits, receptions=4)
    dec = make_decoder(coding, bits)
    want = [(bid >> (bits - 1 - k)) & 1 for k in range(bits)]
    seen = 0
    for v in x:
        dec.push(float(v))
        pb = dec.partial_bits()
        if pb:
            assert pb == want[: len(pb)], (pb, want)
            seen = max(seen, len(pb))
    assert seen >= 3
    dec.reset()
    assert dec.partial_bits() is None


def test_reset_forgets_the_packet():
    x = simulate("rupsook", 21, 5, receptions=5)
    dec = make_decoder("rupsook", 5, confirm=1)
    half = len(x) // 2
    for v in x[:half]:
        dec.push(float(v))
    dec.reset()
    first = next((d for k, v in enumerate(x[half:]) for d in dec.push(float(v))), None)
    assert first is not None and first.id == 21
