"""System tests: rendered fisheye video of 8 beacons -> ringdot.vision pipeline -> identified,
tracked beacons.

The beacons' LED outputs are edge traces from the firmware's native simulator ``beacon-sim`` (the
same C encoder and edge generator as the AVR build), rendered through an equidistant 185° camera
model at 640×480, 60 fps. Scenarios: RUPSOOK with ring/dot keys, RUPSOOK single LED, TUPSOOK; camera
static and moving at 1 m/s with a 90° turn; robustness (noise σ 5 LSB, ±100 µs frame jitter, −0.1 Hz
camera frequency error, one frame in 50 dropped, a partial occlusion, a mirror reflection).

Checked against the renderer's ground truth (projected beacon centres):
- every beacon in view is identified with its correct ID, and no track ever shows a wrong ID;
- identification latency ≤ the worst-case response time of ``ringdot.analysis.rupsook.design``
  (RUPSOOK) or two TUPSOOK packets (one packet per M frames plus the footer, §4) — the latency
  distribution and the time the prefix database saves are printed (``pytest -s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from ringdot.analysis.rupsook import design
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.formats.trace import read_trace
from ringdot.protocol import default_timing, encode
from ringdot.protocol.trace import EdgeTrace
from ringdot.sim.render import Renderer
from ringdot.sim.scene import Mirror, Occluder
from ringdot.sim.trajectory import PathBuilder, Trajectory
from ringdot.vision.identifier import IdentifierConfig
from ringdot.vision.pipeline import Pipeline
from ringdot.vision.sources import IteratorSource
from support.simulators import run_simulator

FPS = 60.0
BITS = 6
WIDTH, HEIGHT = 640, 480
DURATION = 2.0
IDS = [3, 9, 17, 22, 30, 41, 50, 62]
# Large fixtures so that ring and dot are resolved at 640x480 from 2.5 m.
GEOMETRY = {"dot_diameter": 0.10, "ring_inner": 0.16, "ring_outer": 0.30}
MATCH_PX = 10.0  # a track belongs to the nearest projected centre within this distance


def _positions() -> list[list[float]]:
    return [[(k % 4) * 1.6 - 2.4, (k // 4) * 2.0 - 1.0, 3.0] for k in range(len(IDS))]


def beacon_codings(coding: str) -> dict[int, str]:
    """Each beacon's coding; ``"mixed"`` alternates RUPSOOK and TUPSOOK beacons in one site."""
    if coding == "mixed":
        return {i: ("rupsook", "tupsook")[k % 2] for k, i in enumerate(IDS)}
    return dict.fromkeys(IDS, coding)


def make_site(coding: str, led_keys: str):
    codings = beacon_codings(coding)
    return site_from_dict(
        {
            "protocol": {
                "coding": "rupsook" if coding == "mixed" else coding,
                "bits": BITS,
                "header": "long",
                "fps_nominal": FPS,
                "led_keys": led_keys,
            },
            "geometry": GEOMETRY,
            "beacons": [
                {"id": i, "position": p, "coding": codings[i]}
                for i, p in zip(IDS, _positions(), strict=True)
            ],
        }
    )


# --------------------------------------------------------------------------------------- traces
def _beacon_sim_trace(
    coding: str,
    beacon_id: int,
    led_keys: str,
    timing,
    duration: float,
    tmp: Path,
    bits: int = BITS,
) -> EdgeTrace:
    path = tmp / f"{coding}-{led_keys}-{beacon_id}.trace"
    args = [
        "--trace",
        str(path),
        "--duration",
        f"{duration:.6f}",
        "--set",
        f"beacon_id={beacon_id}",
        "--set",
        f"coding={coding}",
        "--set",
        f"bits={bits}",
        "--set",
        "header=long",
        "--set",
        f"led_keys={led_keys}",
        "--set",
        f"symbol_period={timing.symbol_period_q16}",
        "--set",
        f"carrier_n={timing.carrier_n}",
    ]
    run_simulator("beacon-sim", *args, timeout=60)
    return read_trace(path)


def make_traces(
    coding: str, led_keys: str, timing, duration: float, tmp: Path
) -> dict[int, EdgeTrace]:
    """beacon-sim traces of every beacon."""
    return {i: _beacon_sim_trace(coding, i, led_keys, timing, duration, tmp) for i in IDS}


def test_beacon_sim_traces_match_the_python_encoder(tmp_path: Path) -> None:
    """The rendered light comes from the firmware: it must be the SPEC §4 waveform."""
    t0 = np.linspace(0.0, 2.0, 4001)
    for coding, keys in (
        ("rupsook", "ring_dot"),
        ("rupsook", "ring"),
        ("tupsook", "ring_dot"),
    ):
        timing = default_timing(coding, FPS, BITS, "long")
        fw = make_traces(coding, keys, timing, 2.5, tmp_path)
        for i in (IDS[0], IDS[-1]):
            assert fw[i].header["coding"] == coding and int(fw[i].header["id"]) == i
            py = EdgeTrace.from_packet(
                encode(coding, i, BITS, header="long", led_keys=keys), timing
            )
            # t_ns rounding: at most one 62.5 ns tick per edge in a 200 µs exposure.
            assert np.abs(fw[i].on_time(t0, t0 + 2e-4) - py.on_time(t0, t0 + 2e-4)).max() < 1e-3


# ------------------------------------------------------------------------------------- scenarios
def moving_path() -> Trajectory:
    """1 m/s: straight, a 90° left turn on a 0.4 m radius, straight again (heading along the path)."""
    return (
        PathBuilder(-1.0, -0.4, z=0.5)
        .straight(0.8, speed=1.0)
        .turn(math.pi / 2, radius=0.4)
        .straight(0.7)
        .build()
    )


@dataclass(frozen=True)
class Scenario:
    name: str
    coding: str = "rupsook"
    led_keys: str = "ring_dot"
    moving: bool = False
    settings: tuple = ()
    mirrors: tuple = ()
    occluders: tuple = ()
    safe_phases: bool = False
    extra: dict = field(default_factory=dict, hash=False, compare=False)


def _tupsook_phases(timing) -> dict[int, float]:
    """Clock phases away from the chip edges (TUPSOOK has no slip: a beacon whose exposure sits on
    an edge
    stays in the unsafe interval, §3.2.3; real systems rely on clock offsets moving them through).
    """
    chip = timing.symbol_period_s / (2 * timing.carrier_n)
    rng = np.random.default_rng(4)
    return {i: float((rng.integers(0, 8) + 0.5 + rng.uniform(-0.2, 0.2)) * chip) for i in IDS}


def render(scn: Scenario):
    """(frames [(index, t, image)], truths [FrameTruth], site, camera) of a scenario."""
    import tempfile

    site = make_site(scn.coding, scn.led_keys)
    camera = equidistant(WIDTH, HEIGHT, 185.0, fps=FPS, exposure_s=2e-4)
    codings = beacon_codings(scn.coding)
    sources, phases = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for coding in sorted(set(codings.values())):
            timing = default_timing(coding, FPS, BITS, "long")
            traces = make_traces(coding, scn.led_keys, timing, DURATION + 1.0, Path(tmp))
            sources.update({i: traces[i] for i in IDS if codings[i] == coding})
            if scn.safe_phases and coding == "tupsook":
                tp = _tupsook_phases(timing)
                phases.update({i: tp[i] for i in IDS if codings[i] == coding})
    traj = moving_path() if scn.moving else Trajectory.static(0.0, 0.0, 0.5, 0.3, duration=DURATION)
    settings = {"gain": 200.0, "read_noise": 2.0, "black_level": 8.0, "seed": 11}
    settings.update(dict(scn.settings))
    if phases:
        settings["phases"] = phases
    r = Renderer(
        site,
        camera,
        traj,
        sources,
        mirrors=list(scn.mirrors),
        occluders=list(scn.occluders),
        duration=DURATION,
        **settings,
    )
    frames, truths = [], []
    for image, truth in r.frames_with_truth():
        frames.append((truth.frame, truth.t, image))
        truths.append(truth)
    return frames, truths, site, camera


def decode(scn: Scenario, rendered=None, **identifier_kw):
    frames, truths, site, camera = rendered if rendered is not None else render(scn)
    pipe = Pipeline(site, camera, identifier=IdentifierConfig(**identifier_kw))
    fds = list(pipe.run(IteratorSource(frames, fps=FPS)))
    return fds, truths, pipe


def evaluate(fds, truths) -> dict:
    """Compare the identified tracks with the ground truth."""
    wrong: list[tuple] = []
    reflection_shown: list[tuple] = []
    first_ok: dict[int, float] = {}
    identified_before: set[int] = set()
    t0 = truths[0].t
    for fd, truth in zip(fds, truths, strict=True):
        assert fd.frame == truth.frame
        views = [v for v in truth.views if v.in_image and v.kind in ("beacon", "reflection")]
        if not views:
            continue
        pts = np.array([(v.u, v.v) for v in views])
        for r in fd.tracks:
            if r.id is None:
                continue
            d = np.hypot(pts[:, 0] - r.u, pts[:, 1] - r.v)
            j = int(np.argmin(d))
            view = views[j]
            if d[j] > MATCH_PX or view.id != r.id:
                wrong.append((fd.frame, r.track, r.id, view.id, round(float(d[j]), 1)))
                continue
            if view.kind == "reflection":
                if r.id in identified_before:
                    reflection_shown.append((fd.frame, r.track, r.id))
                continue
            first_ok.setdefault(int(r.id), fd.t - t0)
        identified_before |= {r.id for r in fd.tracks if r.id is not None}
    return {"wrong": wrong, "first": first_ok, "reflection_shown": reflection_shown}


def in_view_throughout(truths) -> set[int]:
    """Beacons whose direct image is on the sensor and unoccluded in every frame."""
    ids = set(IDS)
    for truth in truths:
        seen = {v.id for v in truth.views if v.kind == "beacon" and v.in_image and not v.occluded}
        ids &= seen
    return ids


def latency_bound(scn: Scenario, rate_adaptive: bool = False) -> float:
    """Worst-case identification time: the run-length decoder with its prefix database within the
    design's response time (almost two packets, §5.3.4); the frame-rate-adaptive decoder (the
    default) needs its fold to hold every symbol twice, which takes at most two packets plus the
    header run, the design's ``response_time_decoder_s``."""
    if scn.coding == "rupsook":
        key = "response_time_decoder_s" if rate_adaptive else "response_time_s"
        return float(design(FPS, BITS, "long")[key])
    m = (
        5 + 2 * BITS
    )  # TUPSOOK: one symbol per frame; worst case a header just missed + packet + footer
    return 2.0 * m / FPS


NOMINAL = [
    Scenario("rupsook-ringdot-static"),
    Scenario("rupsook-ringdot-moving", moving=True),
    Scenario("rupsook-single-static", led_keys="ring"),
    Scenario("rupsook-single-moving", led_keys="ring", moving=True),
    Scenario("tupsook-static", coding="tupsook", safe_phases=True),
    Scenario("tupsook-moving", coding="tupsook", moving=True, safe_phases=True),
]


@pytest.mark.parametrize("scn", NOMINAL, ids=[s.name for s in NOMINAL])
def test_every_beacon_identified_correctly_within_the_response_time(
    scn: Scenario,
) -> None:
    rendered = render(scn)
    # the default decoders (frame-rate-adaptive RUPSOOK)
    fds, truths, _ = decode(scn, rendered)
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    expected = in_view_throughout(truths)
    assert expected <= set(ev["first"]), f"not identified: {sorted(expected - set(ev['first']))}"
    lat_adaptive = {i: ev["first"][i] for i in expected}
    assert max(lat_adaptive.values()) <= latency_bound(scn, rate_adaptive=True), lat_adaptive

    # the early-ID mode: run-length RUPSOOK decoder with the prefix database
    fds, truths, pipe = decode(scn, rendered, rate_adaptive=False)
    if scn.moving:  # the beacons really move through the image (1 m/s and the turn)
        paths = np.array([[truth.centre_of(i) for i in IDS] for truth in truths], dtype=float)
        travelled = np.hypot(*np.diff(paths, axis=0).transpose(2, 0, 1)).sum(axis=0)
        assert travelled.min() > 60.0
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    expected = in_view_throughout(truths)
    assert len(expected) >= 8
    assert expected <= set(ev["first"]), f"not identified: {sorted(expected - set(ev['first']))}"
    bound = latency_bound(scn)
    lat = {i: ev["first"][i] for i in expected}
    assert max(lat.values()) <= bound, lat

    # The same frames without the prefix database: later or equal, never earlier.
    fds_np, _, _ = decode(scn, rendered, use_prefix=False, rate_adaptive=False)
    ev_np = evaluate(fds_np, truths)
    assert ev_np["wrong"] == []
    saved = {i: ev_np["first"][i] - lat[i] for i in expected if i in ev_np["first"]}
    assert all(s >= -1e-9 for s in saved.values())
    assert np.mean(list(saved.values())) > 0
    vals = np.array(sorted(lat.values()))
    print(
        f"\n{scn.name}: adaptive latency max {max(lat_adaptive.values()):.3f} s; early-ID mode: "
        f"latency s min {vals.min():.3f} median {np.median(vals):.3f} "
        f"max {vals.max():.3f} "
        f"(bound {bound:.3f}); prefix database saves mean {np.mean(list(saved.values())):.3f} s, "
        f"max {max(saved.values()):.3f} s; tracks {pipe.summary()['tracks']}"
    )


ROBUST_NOISY = Scenario(
    "robust-noise-jitter-freq-drops",
    moving=True,
    settings=(
        ("read_noise", 5.0),
        ("jitter_s", 100e-6),
        ("fps_error_hz", -0.1),
        ("drop_frames", frozenset({49, 99})),
    ),
)
ROBUST_SINGLE = Scenario(
    "robust-single-led-noise-drops",
    led_keys="ring",
    moving=True,
    settings=(
        ("read_noise", 5.0),
        ("jitter_s", 100e-6),
        ("fps_error_hz", -0.1),
        ("drop_frames", frozenset({30, 80})),
    ),
)
# Beacon 62 (x = 2.4, y = 1) is about half covered by a beam from 0.3 s to 1.3 s; a mirror wall
# at x = 2.7 mirrors beacon 30 (x = 2.4, y = -1).
ROBUST_SCENE = Scenario(
    "robust-occlusion-reflection",
    moving=True,
    settings=(("gain", 400.0),),
    occluders=(Occluder.horizontal(2.37, 0.5, 3.0, 1.5, 2.95, t_start=0.3, t_end=1.3),),
    mirrors=(
        Mirror(
            point=[2.7, 0.0, 0.0],
            normal=[-1.0, 0.0, 0.0],
            reflectance=0.9,
            ids=frozenset({30}),
        ),
    ),
)


OTHER_CODINGS = [
    ("upsook", 60.0, 6, 1.0),
    ("ufsook", 60.0, 6, 1.5),
    ("lookup", 30.0, 7, 4.0),
]


@pytest.mark.parametrize("coding, fps, bits, duration", OTHER_CODINGS, ids=lambda v: str(v))
def test_other_single_led_codings_identify_without_wrong_ids(
    coding: str, fps: float, bits: int, duration: float, tmp_path: Path
) -> None:
    """UPSOOK, UFSOOK and Lookup beacons (one LED, keys ``both``), static camera, beacon-sim light.
    These codings have unsafe phases (§2.2, §3.2): the beacons' clock phases are put mid-chip."""
    from ringdot.protocol import lookup

    ids = IDS if coding != "lookup" else lookup.valid_ids(bits)[3::7][: len(IDS)]
    site = site_from_dict(
        {
            "protocol": {
                "coding": coding,
                "bits": bits,
                "fps_nominal": fps,
                "led_keys": "both",
            },
            "geometry": GEOMETRY,
            "beacons": [{"id": i, "position": p} for i, p in zip(ids, _positions(), strict=True)],
        }
    )
    camera = equidistant(WIDTH, HEIGHT, 185.0, fps=fps, exposure_s=2e-4)
    timing = default_timing(coding, fps, bits, "long")
    sources = {
        i: _beacon_sim_trace(coding, i, "both", timing, duration + 1.0, tmp_path, bits=bits)
        for i in ids
    }
    chips = 4 * timing.carrier_n if coding == "ufsook" else 2 * timing.carrier_n
    chip = timing.symbol_period_s / chips
    rng = np.random.default_rng(4)
    phases = {i: float((rng.integers(0, 8) + 0.5 + rng.uniform(-0.2, 0.2)) * chip) for i in ids}
    r = Renderer(
        site,
        camera,
        Trajectory.static(0.0, 0.0, 0.5, 0.3, duration=duration),
        sources,
        gain=200.0,
        read_noise=2.0,
        black_level=8.0,
        seed=11,
        phases=phases,
        duration=duration,
    )
    frames, truths = [], []
    for image, truth in r.frames_with_truth():
        frames.append((truth.frame, truth.t, image))
        truths.append(truth)
    pipe = Pipeline(site, camera)
    fds = list(pipe.run(IteratorSource(frames, fps=fps)))
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    assert set(ids) <= set(ev["first"]), sorted(set(ids) - set(ev["first"]))
    assert pipe.summary()["tracks"] == len(ids)  # dark frames bridged (N_INVIS from the coding)
    print(f"\n{coding}: first identification s {sorted(round(v, 3) for v in ev['first'].values())}")


MIXED = Scenario("mixed-rupsook-tupsook-moving", coding="mixed", moving=True, safe_phases=True)


def test_site_with_mixed_codings_has_no_wrong_ids() -> None:
    """4 RUPSOOK and 4 TUPSOOK beacons in one site: each track runs both decoders; a decoder fed the
    other coding's signal must not produce wrong IDs (prefixes are off with mixed codings)."""
    fds, truths, pipe = decode(MIXED)
    assert [(g.coding, len(g.ids)) for g in pipe.groups] == [
        ("rupsook", 4),
        ("tupsook", 4),
    ]
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    assert set(IDS) <= set(ev["first"])
    # Full packets only: the packet is reported when the next header's run of 5 H samples is seen.
    header_run = 5 / FPS
    for i, t in ev["first"].items():
        bound = latency_bound(Scenario("x", coding=beacon_codings("mixed")[i]))
        assert t <= bound + header_run, (i, t)
    assert pipe.summary()["events"]["prefix"] == 0
    print(
        f"\nmixed codings: first identification s {sorted(round(v, 3) for v in ev['first'].values())}"
    )


def test_robust_region_precondition() -> None:
    d = design(FPS, BITS, "long", cam_freq_error_hz=-0.1)
    assert d["spb_min"] < d["spb_real"] < d["spb_max"]


@pytest.mark.parametrize("scn", [ROBUST_NOISY, ROBUST_SINGLE], ids=lambda s: s.name)
def test_no_wrong_ids_under_noise_jitter_frequency_error_and_drops(
    scn: Scenario,
) -> None:
    fds, truths, pipe = decode(scn)
    assert pipe.summary()["dropped"] == 2  # detected from the index gaps
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    expected = in_view_throughout(truths)
    assert expected <= set(ev["first"]), f"not identified: {sorted(expected - set(ev['first']))}"
    print(
        f"\n{scn.name}: first identification s {sorted(round(v, 3) for v in ev['first'].values())}"
    )


def test_no_wrong_ids_with_partial_occlusion_and_a_reflection() -> None:
    fds, truths, pipe = decode(ROBUST_SCENE)
    ev = evaluate(fds, truths)
    assert ev["wrong"] == []
    assert ev["reflection_shown"] == []
    # The reflection really was in the image and detected as a track of its own.
    refl = [v for t in truths for v in t.views if v.kind == "reflection" and v.in_image]
    assert len(refl) > len(truths) // 2
    # Every beacon is identified, the half-covered one included.
    assert set(IDS) <= set(ev["first"])
    s = pipe.summary()
    # The reflection decoded its beacon's ID too; the duplicate went to the real beacon.
    assert s["events"]["duplicate"] >= 1
    print(f"\nocclusion/reflection: events {s['events']}, first {sorted(ev['first'].items())}")
