"""Closed-loop SPB calibration logic against the fake beacon.

The simulated camera samples the program read back over Modbus with the shared camera model (fast;
the real-time simulator run is in tests/test_spb_calibrate_sim.py).
"""

from __future__ import annotations

import json

import pytest
from ringdot import registers as regmap
from ringdot.analysis import spb
from ringdot.cli.main import main
from ringdot.device.modbus_client import BeaconClient
from ringdot.device.spb import calibrate
from ringdot.protocol.rupsook import packet_length
from ringdot.sim.spb_camera import CameraSettings, config_camera


@pytest.fixture
def fake(fake_beacon):
    return fake_beacon((1,))


def _true_protocol_spb(period_q16: int, fps: float, m: int) -> float:
    return spb.expected_protocol_spb(1.0 / fps, period_q16 / 65536.0 / regmap.CLOCK_HZ, m)


@pytest.mark.parametrize("header,target", [("long", 3.6), ("short", 3.4)])
def test_calibration_converges_restores_and_saves(fake, header, target):
    fake.saved[1]["header"] = fake.staged[1]["header"] = regmap.ENUMS["header"][header]
    if header == "short":  # short header needs an ID with LSB 1
        fake.saved[1]["beacon_id"] = fake.staged[1]["beacon_id"] = 5
    m = packet_length(9, header)
    with BeaconClient(fake.port) as c:
        cam = CameraSettings(fps=29.97, noise=2.0)
        result = calibrate(c, config_camera(c, cam), target=target, tolerance=0.02)
    assert result.converged and result.saved
    assert 1 <= len(result.steps) <= 3
    # every step also measured the camera: the beacon clock is the reference, 29.97 fps is found
    assert all(abs(s.camera_fps - 29.97) < 0.003 for s in result.steps)
    assert fake.saved[1]["coding"] == regmap.ENUMS["coding"]["rupsook"]  # restored, not left in spb
    period = fake.saved[1]["symbol_period"]
    assert period == result.final_symbol_period
    assert abs(_true_protocol_spb(period, 29.97, m) - target) <= 0.02
    # before calibration the 29.97 fps camera saw a shifted SPB (eq. 5.23), outside the tolerance
    assert abs(result.steps[0].spb_protocol - target) > 0.02


def test_cli_prints_each_step_and_json(fake, capsys):
    assert (
        main(
            [
                "spb",
                "calibrate",
                "--port",
                fake.port,
                "--sim-camera",
                "fps=29.97",
                "--target",
                "3.6",
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["converged"] and doc["saved"] and doc["steps"][-1]["new_symbol_period"] is None
    assert (
        main(
            [
                "spb",
                "calibrate",
                "--port",
                fake.port,
                "--sim-camera",
                "fps=29.97",
                "--target",
                "3.6",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "step 1:" in out and "saved" in out


def test_not_converging_restores_and_does_not_save(fake, capsys):
    before = dict(fake.saved[1])
    rc = main(
        ["spb", "calibrate", "--port", fake.port, "--sim-camera", "fps=29.9", "--target", "3.6"]
        + ["--tolerance", "0.0001", "--max-steps", "1"]
    )
    assert rc == 2
    assert "nothing was saved" in capsys.readouterr().err
    assert fake.saved[1] == before
    assert fake.live[1]["coding"] == regmap.ENUMS["coding"]["rupsook"]


def test_bad_target_and_missing_port(capsys):
    assert (
        main(
            ["spb", "calibrate", "--port", "/dev/nope", "--sim-camera", "fps=30", "--target", "3.6"]
        )
        == 2
    )
    assert "no such serial port" in capsys.readouterr().err
