"""``ringdot beacon --can slcan:PTY ...`` end to end against beacon-sim --can: commission from a site
file and an address map (LSS assigns the node-IDs, SDO writes, verifies, applies, saves and sets the
key), scan, info, set, identify, recover of a shared node-ID, and one-line exit-2 errors."""

from __future__ import annotations

import json

import canopen
import pytest
from ringdot import canopen_objects as co
from support.builds import ROOT
from support.can_sim import CanSimulator, network
from support.cli import ringdot

SITE = ROOT / "examples" / "site.yaml"
SITE_KEY = "000102030405060708090a0b0c0d0e0f"


def _map(tmp_path, rows: list[tuple[int, int]]):
    path = tmp_path / "nodes.csv"
    path.write_text("address,id\n" + "".join(f"{a},{i}\n" for a, i in rows))
    return str(path)


def _ok(*args: str) -> dict:
    res = ringdot(*args, "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_commission_end_to_end(tmp_path, monkeypatch):
    monkeypatch.setenv("RINGDOT_SITE_KEY", SITE_KEY)
    rows = [(11, 23), (12, 57), (13, 88)]
    with CanSimulator(3, eeprom=tmp_path / "e.bin") as sim:
        can = f"slcan:{sim.port}"
        before = _ok("beacon", "--can", can, "scan")
        assert before["found"] == [] and len(before["unconfigured"]) == 3
        doc = _ok(
            "beacon", "--can", can, "commission", "--site", str(SITE), "--map", _map(tmp_path, rows)
        )
        assert doc["ok"]
        assert [a["node_id"] for a in doc["assigned"]] == [11, 12, 13]
        assert [b["id"] for b in doc["beacons"]] == [23, 57, 88]
        text = ringdot("beacon", "--can", can, "commission", "--site", str(SITE), "--map",
                       _map(tmp_path, rows))  # fmt: skip
        assert text.returncode == 0, text.stderr
        assert text.stdout.splitlines()[0] == "commissioned 3 of 3 beacon(s)"
        assert "already configured" in text.stdout  # a second run changes nothing
        sim.restart()  # power cycle: node-IDs, configuration and keys come from EEPROM
        can = f"slcan:{sim.port}"  # a restarted simulator may get another pty
        after = _ok("beacon", "--can", can, "scan")
        assert after["found"] == [11, 12, 13] and after["unconfigured"] == []
        assert [b["beacon_id"] for b in after["beacons"]] == [23, 57, 88]
        info = _ok("beacon", "--can", can, "--address", "12", "info")
        assert info["config"]["beacon_id"] == 57
        assert {"from_eeprom", "key_set"} <= set(info["status_flags"])
        # set + save with the site key (challenge-response), verified by read-back
        doc = _ok("beacon", "--can", can, "--address", "12", "set", "beacon_id=58", "--save")
        assert doc["saved"] and doc["written"] == {"beacon_id": 58}
        res = ringdot("beacon", "--can", can, "--address", "13", "identify", "--seconds", "2")
        assert res.returncode == 0 and res.stdout.strip() == "node 13: identify done"
        monkeypatch.delenv("RINGDOT_SITE_KEY")
        res = ringdot("beacon", "--can", can, "--address", "12", "set", "beacon_id=59")
        assert res.returncode == 2
        assert res.stderr.strip().endswith(
            "give the site key (--site-key-file or $RINGDOT_SITE_KEY)"
        )


def test_recover_a_shared_node_id(tmp_path):
    with CanSimulator(3, eeprom=tmp_path / "e.bin") as sim:
        can = f"slcan:{sim.port}"
        _ok("beacon", "--can", can, "commission", "--site", str(SITE), "--map",
            _map(tmp_path, [(11, 23), (12, 57), (13, 88)]))  # fmt: skip
        with network(sim.port) as net:  # beacon 3 stores node-ID 11 too (no key: LSS may)
            lss = net.lss
            lss.RESPONSE_TIMEOUT = 0.2
            serial3 = canopen.RemoteNode(13, canopen.ObjectDictionary())
            net.add_node(serial3)
            lss3 = int.from_bytes(serial3.sdo.upload(0x1018, 4), "little")
            assert lss.send_switch_state_selective(co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION, lss3)
            lss.configure_node_id(11)
            lss.store_configuration()
            lss.send_switch_state_global(lss.WAITING_STATE)
            net.send_message(0, bytes([0x82, 13]))
        scan = _ok("beacon", "--can", can, "scan")
        assert scan["duplicates"] == [11]
        doc = _ok("beacon", "--can", can, "recover", "--free-from", "20")
        assert doc["moves"] == [{"serial": f"{lss3:08x}", "old": 11, "new": 20}]
        sim.restart()
        can = f"slcan:{sim.port}"  # a restarted simulator may get another pty
        scan = _ok("beacon", "--can", can, "scan")
        assert scan["duplicates"] == [] and scan["found"] == [11, 12, 20]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--can", "slcan", "scan"], "--can: expected INTERFACE:CHANNEL"),
        (["--can", "slcan:/dev/nonexistent-ringdot", "scan"], "no such device"),
        (["--can", "CAN", "--bitrate", "1000000", "info"], "--bitrate: expected one of"),
        (["--can", "CAN", "--address", "200", "info"], "--address: expected a node-ID 1..127"),
        (["--can", "CAN", "set", "modbus_address=3"], "the CAN variant has no such register"),
        (["--can", "CAN", "--address", "99", "info"], "node 99 does not answer"),
        (["--can", "CAN", "restart-comms"], "is for RS-485 beacons only"),
        (["--can", "CAN", "set", "id_bits=99"], "id_bits"),
    ],
)
def test_errors_are_one_line_exit_2(tmp_path, args, message):
    with CanSimulator(1, eeprom=tmp_path / "e.bin") as sim:
        args = [a.replace("CAN", f"slcan:{sim.port}") if a == "CAN" else a for a in args]
        res = ringdot("beacon", *args)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_sdo_write_refused_by_the_beacon_names_the_abort_and_last_error(tmp_path):
    with CanSimulator(1, eeprom=tmp_path / "e.bin") as sim:
        can = f"slcan:{sim.port}"
        _ok(
            "beacon",
            "--can",
            can,
            "commission",
            "--site",
            str(SITE),
            "--map",
            _map(tmp_path, [(5, 23)]),
        )
        # 600 >= 2^9: staged fine, refused by the program check at apply
        res = ringdot("beacon", "--can", can, "--address", "5", "set", "beacon_id=600", "--apply")
    assert res.returncode == 2
    assert "SDO abort 0x06090030" in res.stderr
    assert "program check refused the config (id)" in res.stderr


def test_recover_a_beacon_with_its_own_key_needs_the_site_key(tmp_path, monkeypatch):
    from ringdot.device.canopen_client import CanopenBeaconClient

    monkeypatch.setenv("RINGDOT_SITE_KEY", SITE_KEY)
    with CanSimulator(2, eeprom=tmp_path / "e.bin") as sim:
        can = f"slcan:{sim.port}"
        doc = _ok("beacon", "--can", can, "commission", "--site", str(SITE), "--map",
                  _map(tmp_path, [(11, 23), (12, 57)]))  # fmt: skip
        assert all(b["key_set"] for b in doc["beacons"])
        # beacon 2 stores node-ID 11 too: with its own key only inside an unlock session
        c = CanopenBeaconClient(can, address=12, site_key=bytes.fromhex(SITE_KEY)).open()
        try:
            lss2 = c.read_raw("lss_serial")
            lss = canopen.lss.LssMaster()
            lss.network = c.network
            lss.RESPONSE_TIMEOUT = 0.2
            c.network.subscribe(lss.LSS_RX_COBID, lss.on_message_received)
            ident = (co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION, lss2)
            assert lss.send_switch_state_selective(*ident)
            lss.configure_node_id(11)
            with pytest.raises(canopen.lss.LssError, match="LSS Error: 255"):
                lss.store_configuration()  # no session: refused
            c.unlock()
            lss.store_configuration()
            lss.send_switch_state_global(lss.WAITING_STATE)
            c.network.send_message(0, bytes([0x82, 12]))
        finally:
            c.close()
        assert _ok("beacon", "--can", can, "scan")["duplicates"] == [11]
        monkeypatch.delenv("RINGDOT_SITE_KEY")
        res = ringdot("beacon", "--can", can, "recover", "--free-from", "30")
        assert res.returncode == 2 and "give the site key" in res.stderr
        assert _ok("beacon", "--can", can, "scan")["duplicates"] == [11]  # moved back, unchanged
        monkeypatch.setenv("RINGDOT_SITE_KEY", SITE_KEY)
        doc = _ok("beacon", "--can", can, "recover", "--free-from", "30")
        assert doc["moves"] == [{"serial": f"{lss2:08x}", "old": 11, "new": 30}]
        sim.restart()
        can = f"slcan:{sim.port}"  # a restarted simulator may get another pty
        scan = _ok("beacon", "--can", can, "scan")
        assert scan["duplicates"] == [] and scan["found"] == [11, 30]
