"""``ringdot beacon`` against the firmware simulators over a pty (beacon-sim and beacon-avrsim).

Scan finds every beacon of a ``--count 8`` bus; set/save survive a simulator restart with the same
EEPROM file; mbpoll (Debian) reads the committed values independently; a missing port is one line
and exit 2.
"""

from __future__ import annotations

import json

import pytest
from ringdot import registers as regmap
from ringdot.protocol import default_timing
from support.cli import mbpoll_holding, ringdot, ringdot_process
from support.simulators import Simulator

SIMS = ["beacon-sim", "beacon-avrsim"]


def test_scan_finds_all_eight_on_one_bus(tmp_path):
    with Simulator("beacon-sim", eeprom=tmp_path / "bus.eep", count=8) as sim:
        res = ringdot("beacon", "--port", sim.port, "--json", "scan", "--last", "12")
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["found"] == list(range(1, 9))
        assert all(b.get("fw_version") for b in doc["beacons"])


@pytest.mark.parametrize("kind", SIMS)
def test_set_save_survives_restart_and_mbpoll_agrees(kind, tmp_path):
    eeprom = tmp_path / "beacon.eep"
    with Simulator(kind, eeprom=eeprom) as sim:
        res = ringdot("beacon", "--port", sim.port, "--json", "info")
        assert res.returncode == 0, res.stderr
        info = json.loads(res.stdout)
        assert info["vendor"] == "ringdot" and info["product"] == "beacon"
        assert info["config_layout_version"] == regmap.LAYOUT_VERSION

        res = ringdot(
            "beacon",
            "--port",
            sim.port,
            "set",
            "beacon_id=301",
            "coding=tupsook",
            "fps_nominal=29.97fps",
            # a TUPSOOK symbol lasts one camera frame (SPEC §3.2)
            f"symbol_period={default_timing('tupsook', 29.97, 9).symbol_period_q16}",
            "--save",
        )
        assert res.returncode == 0, res.stderr
        sim.restart()  # same EEPROM file: the saved config must come back
        res = ringdot(
            "beacon",
            "--port",
            sim.port,
            "--json",
            "get",
            "beacon_id",
            "coding",
            "fps_nominal",
        )
        assert res.returncode == 0, res.stderr
        assert json.loads(res.stdout) == {
            "beacon_id": 301,
            "coding": "tupsook",
            "fps_nominal": 2997,
        }

        regs = regmap.HOLDING
        words = mbpoll_holding(sim.port, 1, regs["beacon_id"].address, 3)
        assert words[0] == 301
        assert (
            words[regs["coding"].address - regs["beacon_id"].address]
            == regmap.ENUMS["coding"]["tupsook"]
        )
        assert mbpoll_holding(sim.port, 1, regs["fps_nominal"].address, 1) == [2997]


@pytest.mark.parametrize("kind", SIMS)
def test_refused_values_and_missing_beacon_are_one_line(kind, tmp_path):
    with Simulator(kind, eeprom=tmp_path / "b.eep") as sim:
        res = ringdot("beacon", "--port", sim.port, "set", "id_bits=40")
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
        assert "id_bits=40: expected 1..16" in res.stderr
        res = ringdot("beacon", "--port", sim.port, "--address", "77", "get", "coding")
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
        assert "no answer from beacon 77" in res.stderr
        # identify needs no unlock and returns to the configured coding by itself
        res = ringdot("beacon", "--port", sim.port, "identify", "--seconds", "2")
        assert res.returncode == 0, res.stderr


def test_missing_port_exit_2():
    res = ringdot_process("beacon", "--port", "/dev/ttyUSB-not-there", "info")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "no such serial port" in lines[0]


@pytest.mark.parametrize("kind", SIMS)
def test_client_unlocks_again_after_the_beacon_relocked(kind, tmp_path):
    from ringdot.device.modbus_client import BeaconClient, ModbusExceptionError
    from ringdot.errors import DeviceError

    with Simulator(kind, eeprom=tmp_path / "lock.eep") as sim, BeaconClient(sim.port) as c:
        c.write("beacon_id", 5)
        # the unlock lapses behind the client's back (timeout, another master locked it): the
        # beacon drops what the session staged
        c._write_words(regmap.REGISTERS["unlock"], [0], "locking")
        with pytest.raises(ModbusExceptionError, match="locked"):
            c._write_words(regmap.REGISTERS["beacon_id"], [6], "writing beacon_id=6")
        assert c.read("beacon_id") == 1  # staged is live again: the 5 is gone
        # the client knows it had staged beacon_id in the lost session and says so
        with pytest.raises(DeviceError, match="discarded the values staged"):
            c.write("coding", "tupsook")
        c.write("beacon_id", 7)  # a new session
        assert c.read("beacon_id") == 7
        c.apply()  # nothing staged any more
        c._write_words(regmap.REGISTERS["unlock"], [0], "locking")  # lapses behind its back
        c.write("beacon_id", 8)  # refused as locked, unlocked again, retried, verified
        assert c.read("beacon_id") == 8
