"""Decoding range per fixture geometry (ringdot.analysis.decoding_range, ``ringdot analyze
decoding-range``): the photometric model agrees with the renderer's integrated intensity, the range
scales with the fixture size and shrinks off axis, and the CLI prints the table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from ringdot.analysis.decoding_range import decoding_range
from ringdot.camera import equidistant
from ringdot.cli.main import main
from ringdot.formats.site import site_from_dict
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.trajectory import Trajectory
from ringdot.vision.aperture import aperture_sum

CAMERA = equidistant(1280, 1024, 185.0, fps=30.0, exposure_s=100e-6)
DEFAULT = (0.02, 0.06, 0.08)


def test_model_pixel_area_matches_the_rendered_ring() -> None:
    """Ring lit, dot dark, 5 m straight above: Σ(raw − black) = gain · ring area in pixels."""
    site = site_from_dict({"beacons": [{"id": 1, "position": [0.0, 0.0, 5.5]}]})
    r = Renderer(
        site,
        CAMERA,
        Trajectory.static(0.0, 0.0, 0.5, 0.0, duration=0.2),
        {1: SteadySource(ring=1.0, dot=0.0)},
        duration=0.2,
        gain=200.0,
        black_level=8.0,
        bit_depth=16,
    )
    image, truth = r.render(0)
    (view,) = [v for v in truth.views if v.kind == "beacon"]
    measured = aperture_sum(image, view.u, view.v, 6, 8.0)
    ring = math.pi * (0.08**2 - 0.06**2) / 4
    model = 200.0 * ring * CAMERA.fx**2 / 5.0**2
    assert measured == pytest.approx(model, rel=0.10)  # measured 7.6 % above the model


def test_range_scales_with_the_fixture_and_falls_off_axis() -> None:
    base = decoding_range(*DEFAULT, CAMERA.fx)
    big = decoding_range(*(2 * np.array(DEFAULT)), CAMERA.fx)
    assert big["range_m"] == pytest.approx(2 * base["range_m"])  # area ∝ size², signal ∝ 1/d²
    angles = [decoding_range(*DEFAULT, CAMERA.fx, angle_deg=a)["range_m"] for a in (0, 30, 60, 80)]
    assert angles == sorted(angles, reverse=True)
    noisy = decoding_range(*DEFAULT, CAMERA.fx, read_noise=8.0)
    assert noisy["range_m"] == pytest.approx(base["range_m"] / 2)  # decode limit ∝ 1/sqrt(noise)
    # the default fixture reaches beyond the 4-6 m ceilings of tests/test_vision_default_geometry
    assert decoding_range(*DEFAULT, CAMERA.fx, angle_deg=60)["range_m"] > 6.0


def test_cli_prints_the_range_table(capsys) -> None:
    assert main(["analyze", "decoding-range"]) == 0
    out = capsys.readouterr().out
    assert "dot 2 cm, ring 6-8 cm" in out and "range m" in out
    assert main(["analyze", "decoding-range", "--json", "--read-noise", "4"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["angle_deg"] for r in doc["rows"]] == [0.0, 30.0, 60.0, 80.0]
    assert main(["analyze", "decoding-range", "--gain", "-1"]) == 2
