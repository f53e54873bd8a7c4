"""BeaconClient, commissioning and ``ringdot beacon`` against an in-process fake beacon on a pty.

The fake (beacon_fake.py) is only a double for fast, deterministic checks of the host logic; the
system tests in tests/test_beacon_cli_*.py and tests/test_commission_*.py run the same flows against
the firmware simulators.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ringdot import registers as regmap
from ringdot.cli.main import main
from ringdot.device import commission as com
from ringdot.device.modbus_client import BeaconClient, BeaconTimeout, ModbusExceptionError
from ringdot.errors import DeviceError, FormatError, RingdotError


@pytest.fixture
def fake(fake_beacon):
    return fake_beacon((1, 2, 3))


def test_read_write_verify_and_enum_names(fake):
    with BeaconClient(fake.port) as c:
        assert c.read("coding") == "rupsook"
        c.write("coding", "tupsook")
        assert fake.staged[1]["coding"] == regmap.ENUMS["coding"]["tupsook"]
        assert fake.live[1]["coding"] == regmap.ENUMS["coding"]["rupsook"]  # staged until apply
        c.apply()
        assert fake.live[1]["coding"] == regmap.ENUMS["coding"]["tupsook"]
        assert fake.saved[1]["coding"] == regmap.ENUMS["coding"]["rupsook"]
        c.save()
        assert fake.saved[1]["coding"] == regmap.ENUMS["coding"]["tupsook"]


def test_units_are_converted_with_the_register_unit(fake):
    with BeaconClient(fake.port) as c:
        raw = c.write("symbol_period", "1.5ms")
        assert raw == round(1.5e-3 * regmap.CLOCK_HZ * 65536)
        assert fake.staged[1]["symbol_period"] == raw
        assert c.write("fps_nominal", "29.97fps") == 2997
        assert c.write("baud", "19200") == regmap.ENUMS["baud"]["b19200"]


def test_relocks_after_save_and_unlocks_again(fake):
    with BeaconClient(fake.port) as c:
        c.write("beacon_id", 5)
        c.save()
        assert fake.unlocked[1] is False
        c.write("beacon_id", 6)  # must unlock again by itself
        assert fake.staged[1]["beacon_id"] == 6
        c.apply()
        # an unlock that lapsed behind the client's back, with nothing staged since: the write is
        # refused (locked), the client unlocks and retries
        fake.unlocked[1] = False
        c.write("beacon_id", 7)
        assert fake.staged[1]["beacon_id"] == 7


def test_lapsed_session_with_staged_values_is_an_error(fake):
    """The beacon drops what a session staged when it ends: carrying on would save a config
    missing those values, so the client says so instead of unlocking silently."""
    with BeaconClient(fake.port) as c:
        c.write("beacon_id", 6)
        fake.unlocked[1] = False  # lapsed
        with pytest.raises(DeviceError, match=r"discarded the values staged in it \(beacon_id\)"):
            c.write("coding", "tupsook")
        c.write("coding", "tupsook")  # a new session from here on
        assert c.staged_names() == ["coding"]


def test_out_of_range_is_refused_before_sending(fake):
    with BeaconClient(fake.port) as c:
        before = fake.writes
        with pytest.raises(RingdotError, match=r"id_bits=17: expected 1\.\.16"):
            c.write("id_bits", 17)
        with pytest.raises(RingdotError, match="one of off"):
            c.write("coding", "nonsense")
        assert fake.writes == before


def test_exception_names_register_and_last_error(fake):
    with BeaconClient(fake.port) as c:
        c._ensure_unlocked()
        # bypass the local range check to see the beacon's own answer
        with pytest.raises(
            ModbusExceptionError, match=r"exception 03 illegal data value.*range"
        ) as ei:
            c._write_words(regmap.REGISTERS["id_bits"], [0], "writing id_bits=0")
        assert ei.value.code == 3


def test_missing_beacon_is_fast_and_named(fake):
    with BeaconClient(fake.port, address=9) as c:
        # the worst case a missing beacon costs is the configured timeout per try times the tries
        assert c.timeout * (c.retries + 1) < 0.5
        with pytest.raises(BeaconTimeout, match="no answer from beacon 9"):
            c.read("coding")


def test_layout_mismatch_refuses_writes(fake, monkeypatch):
    monkeypatch.setattr(regmap, "LAYOUT_VERSION", regmap.LAYOUT_VERSION + 1)
    with BeaconClient(fake.port) as c:
        with pytest.raises(DeviceError, match="config layout"):
            c.write("beacon_id", 3)
    assert fake.staged[1]["beacon_id"] == 1


def test_device_info(fake):
    with BeaconClient(fake.port, address=2) as c:
        info = c.device_info()
    assert info.vendor == "ringdot" and info.product == "beacon"
    assert info.fw_version == regmap.FW_VERSION
    assert info.config_layout_version == regmap.LAYOUT_VERSION


def test_cli_missing_port_one_line_exit_2(capsys):
    assert main(["beacon", "--port", "/dev/does-not-exist", "info"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such serial port" in err[0]


def test_cli_scan_get_set(fake, capsys):
    scan = ["beacon", "scan", "--port", fake.port, "--baud", "19200", "--parity", "E"]
    assert main([*scan, "--last", "6", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["found"] == [1, 2, 3]
    assert doc["duplicates"] == []
    assert all(b["legacy"] for b in doc["beacons"])  # the fake has no FC 65
    assert (
        main(
            [
                "beacon",
                "--port",
                fake.port,
                "--address",
                "3",
                "set",
                "coding=spb",
                "beacon_id=9",
                "--save",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        fake.saved[3]["coding"] == regmap.ENUMS["coding"]["spb"] and fake.saved[3]["beacon_id"] == 9
    )
    assert (
        main(
            [
                "beacon",
                "--port",
                fake.port,
                "--address",
                "3",
                "--json",
                "get",
                "coding",
                "beacon_id",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out) == {"coding": "spb", "beacon_id": 9}
    assert main(["beacon", "--port", fake.port, "set", "nosuch=1"]) == 2
    assert "unknown register" in capsys.readouterr().err


SITE = """
protocol: {coding: rupsook, bits: 9, header: long, fps_nominal: 30}
beacons:
  - {id: 11, position: [0, 0, 3]}
  - {id: 12, position: [1, 0, 3], coding: tupsook}
  - {id: 13, position: [2, 0, 3]}
"""


def _site(tmp_path: Path, csv_text: str) -> tuple[str, str]:
    s = tmp_path / "site.yaml"
    s.write_text(SITE)
    m = tmp_path / "addresses.csv"
    m.write_text(csv_text)
    return str(s), str(m)


def test_commission_saves_all_and_reports(fake, tmp_path, capsys):
    site, amap = _site(tmp_path, "address,id,coding\n1,11\n2,12\n3,13,lookup\n")
    assert (
        main(["beacon", "--port", fake.port, "--json", "commission", "--site", site, "--map", amap])
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] and [b["address"] for b in doc["beacons"]] == [1, 2, 3]
    assert fake.saved[1]["beacon_id"] == 11 and fake.saved[2]["beacon_id"] == 12
    assert fake.saved[2]["coding"] == regmap.ENUMS["coding"]["tupsook"]
    assert fake.saved[3]["coding"] == regmap.ENUMS["coding"]["lookup"]
    from ringdot.protocol import default_timing

    assert (
        fake.saved[1]["symbol_period"]
        == default_timing("rupsook", 30.0, 9, "long").symbol_period_q16
    )
    assert (
        fake.saved[2]["symbol_period"]
        == default_timing("tupsook", 30.0, 9, "long").symbol_period_q16
    )


def test_commission_interrupted_leaves_saved_config(fake, tmp_path):
    site, amap = _site(tmp_path, "1,11\n")
    saved_before = dict(fake.saved[1])
    # the beacon stops answering after the 2nd accepted write (unlock + the first changed register):
    # mid-sequence, before any apply, whatever the number of registers that differ
    fake.fail_after_writes = fake.writes + 2
    targets = com.build_targets(_load(site), com.load_address_map(amap))
    with BeaconClient(fake.port) as c:
        reports = com.commission(c, targets)
    assert not reports[0].ok and not reports[0].saved
    assert fake.saved[1] == saved_before
    assert fake.live[1] == saved_before  # nothing applied: the beacon transmits its old program


def _load(path: str):
    from ringdot.formats.site import read_site

    return read_site(path)


def test_address_map_errors_name_line(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("1,5\n1,6\n")
    with pytest.raises(FormatError, match=r"a.csv:2: a unique address"):
        com.load_address_map(str(p))
    p.write_text("1,5,zigzag\n")
    with pytest.raises(FormatError, match=r"a.csv:1: a coding"):
        com.load_address_map(str(p))
    site, amap = _site(tmp_path, "1,99\n")
    with pytest.raises(FormatError, match="not"):
        com.build_targets(_load(site), com.load_address_map(amap), amap)


def test_port_error_is_device_error(tmp_path):
    f = tmp_path / "notatty"
    f.write_text("")
    with pytest.raises(DeviceError):
        BeaconClient(str(f)).open().read("coding")


def test_busy_port_is_named(fake):
    import serial

    holder = serial.Serial(fake.port, exclusive=True)
    try:
        with pytest.raises(DeviceError, match="port busy"):
            BeaconClient(fake.port).open()
    finally:
        holder.close()
