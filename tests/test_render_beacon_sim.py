"""Firmware -> renderer: beacon-sim edge traces rendered by ``ringdot sim render --traces`` give the
same video as the Python encoders' traces in process (same edges per SPEC §4, same phases)."""

from __future__ import annotations

import numpy as np
from ringdot.camera import equidistant
from ringdot.cli.main import main
from ringdot.formats.camera import write_camera
from ringdot.formats.site import site_from_dict, write_site
from ringdot.formats.trajectory import write_trajectory
from ringdot.protocol import default_timing
from ringdot.sim.frame_writer import read_video
from ringdot.sim.render import Renderer
from ringdot.sim.sources import encoder_sources
from ringdot.sim.trajectory import PathBuilder
from support.simulators import run_simulator

BITS = 9


def test_beacon_sim_traces_render_like_the_python_encoders(tmp_path):
    site = site_from_dict(
        {
            "protocol": {
                "coding": "rupsook",
                "bits": BITS,
                "header": "long",
                "fps_nominal": 30,
            },
            "beacons": [
                {"id": 5, "position": [0.6, 0.0, 2.5], "led_keys": "ring_dot"},
                {"id": 77, "position": [-0.5, 0.4, 2.5], "led_keys": "ring"},
                {
                    "id": 300,
                    "position": [0.0, -0.7, 2.5],
                    "coding": "tupsook",
                    "led_keys": "ring_dot",
                },
            ],
        }
    )
    traces = tmp_path / "traces"
    traces.mkdir()
    for b in site.beacons:
        coding = site.coding_of(b.id)
        timing = default_timing(coding, 30.0, BITS, "long")
        args = ["--trace", str(traces / f"b{b.id}.trace"), "--duration", "2.0"]
        for key, val in [
            ("beacon_id", b.id),
            ("coding", coding),
            ("bits", BITS),
            ("header", "long"),
            ("led_keys", b.led_keys),
            ("symbol_period", timing.symbol_period_q16),
            ("carrier_n", timing.carrier_n),
        ]:
            args += ["--set", f"{key}={val}"]
        run_simulator("beacon-sim", *args, timeout=60)
    cam = equidistant(320, 256, 185.0, fps=30.0, exposure_s=5e-4)
    traj = PathBuilder(0.0, 0.0, z=0.3).straight(0.5, speed=1.0).turn(0.6, radius=0.5).build()
    write_site(site, tmp_path / "site.yaml")
    write_camera(cam, tmp_path / "camera.yaml")
    write_trajectory(traj, tmp_path / "traj.csv")
    args = [
        "sim",
        "render",
        "--site",
        str(tmp_path / "site.yaml"),
        "--camera",
        str(tmp_path / "camera.yaml"),
    ]
    args += [
        "--trajectory",
        str(tmp_path / "traj.csv"),
        "--traces",
        str(traces),
        "--duration",
        "1.0",
    ]
    args += ["--out", str(tmp_path / "v.mkv"), "--gain", "400", "--seed", "9"]
    assert main(args) == 0
    video = read_video(tmp_path / "v.mkv")
    assert len(video) == 30

    r = Renderer(site, cam, traj, encoder_sources(site), gain=400.0, seed=9, duration=1.0)
    expected = [img for _, _, img in r.frames()]
    diff = np.array(
        [np.abs(a.astype(int) - b.astype(int)).max() for a, b in zip(video, expected, strict=True)]
    )
    assert diff.max() <= 1  # identical edges; only float rounding at a pixel's .5 may differ
    sums = np.array([float(img.sum()) for img in video])
    assert sums.max() > 1.2 * sums.min()  # the beacons really blink
