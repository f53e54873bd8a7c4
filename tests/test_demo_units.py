"""Pieces of the demo without rendering: the scenario, the beacon-sim command lines of its beacons,
and ``ringdot demo`` input errors. (The localisation pieces: host/tests/test_localization_*.py.)"""

from __future__ import annotations

import numpy as np
from ringdot.cli.main import main
from ringdot.demo.run import beacon_sim_command
from ringdot.demo.scenario import BEACONS, HIDDEN_ID, warehouse


def test_scenario_has_the_required_shape_and_every_beacon_its_own_firmware_config(
    tmp_path,
):
    sc = warehouse()
    assert 10 <= len(sc.site.beacons) <= 12
    pos = sc.site.positions()
    assert pos[:, 2].min() >= 6.0 and pos[:, 2].max() <= 9.0
    assert sc.duration >= 30.0 and sc.camera.fps == 30.0 and sc.camera.field_of_view_deg == 185.0
    assert sc.mirrors and sc.occluders and sc.hidden[0].id == HIDDEN_ID
    speeds = np.hypot(*np.diff(sc.trajectory.xyz[:, :2], axis=0).T) / np.diff(sc.trajectory.t)
    assert np.isclose(speeds.max(), 1.0, atol=1e-6) and (speeds < 1e-9).sum() > 50  # a stop
    short = warehouse(short=True)
    assert short.duration < sc.duration and short.site.ids == sc.site.ids
    cmds = [
        beacon_sim_command(tmp_path / "sim", sc, bid, tmp_path / "t", 2.0) for bid, _ in BEACONS
    ]
    for (bid, _), cmd in zip(BEACONS, cmds, strict=True):
        assert f"beacon_id={bid}" in cmd and "coding=rupsook" in cmd and "--duration" in cmd
    assert len({" ".join(c) for c in cmds}) == len(cmds)


def test_demo_rejects_an_output_path_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["demo", "--short", "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a folder" in err


def test_a_bad_beacon_sim_override_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RINGDOT_BEACON_SIM", str(tmp_path / "no-such-sim"))
    assert main(["demo", "--short", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RINGDOT_BEACON_SIM" in err and "no-such-sim" in err
