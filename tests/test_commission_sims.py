"""Commissioning against the firmware simulators: site file + address map → IDs saved and verified;
an interrupted run (port closed, simulator killed mid-sequence) leaves the saved config unchanged
and the beacon transmitting."""

from __future__ import annotations

import json

import pytest
from ringdot import registers as regmap
from ringdot.device import commission as com
from ringdot.device.modbus_client import BeaconClient
from ringdot.formats.site import read_site
from support.cli import mbpoll_holding, ringdot
from support.simulators import Simulator
from support.traces import trace_edges_after, trace_header, wait_trace_edges

SITE = """\
protocol: {coding: rupsook, bits: 9, header: long, fps_nominal: 30}
beacons:
  - {id: 21, position: [0.0, 0.0, 3.0]}
  - {id: 22, position: [2.0, 0.0, 3.0], coding: tupsook}
  - {id: 23, position: [4.0, 0.0, 3.0]}
"""


def _files(tmp_path, csv_text):
    (tmp_path / "site.yaml").write_text(SITE)
    (tmp_path / "addresses.csv").write_text(csv_text)
    return str(tmp_path / "site.yaml"), str(tmp_path / "addresses.csv")


def test_commission_bus_of_three_and_restart(tmp_path):
    site, amap = _files(tmp_path, "address,id,coding\n1,21\n2,22\n3,23,lookup\n")
    with Simulator("beacon-sim", eeprom=tmp_path / "bus.eep", count=3) as sim:
        res = ringdot(
            "beacon",
            "--port",
            sim.port,
            "--json",
            "commission",
            "--site",
            site,
            "--map",
            amap,
        )
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["ok"] and all(b["saved"] for b in doc["beacons"])
        sim.restart()
        for address, bid, coding in (
            (1, 21, "rupsook"),
            (2, 22, "tupsook"),
            (3, 23, "lookup"),
        ):
            words = mbpoll_holding(sim.port, address, regmap.HOLDING["beacon_id"].address, 3)
            assert words[0] == bid
            assert words[2] == regmap.ENUMS["coding"][coding]


@pytest.mark.parametrize("kind", ["beacon-sim", "beacon-avrsim"])
def test_commission_one_beacon(kind, tmp_path):
    site, amap = _files(tmp_path, "1,23\n")
    with Simulator(kind, eeprom=tmp_path / "one.eep") as sim:
        res = ringdot("beacon", "--port", sim.port, "commission", "--site", site, "--map", amap)
        assert res.returncode == 0, res.stderr
        assert "1 of 1" in res.stdout
        sim.restart()
        with BeaconClient(sim.port) as c:
            assert c.read("beacon_id") == 23
            assert c.read("coding") == "rupsook"
            assert c.read_raw("config_slot") != 0  # came from EEPROM


def _saved_config(sim: Simulator) -> dict[str, int]:
    names = [n for n, r in regmap.HOLDING.items() if r.persisted]
    with BeaconClient(sim.port) as c:
        return c.read_many_raw(names)


@pytest.mark.parametrize("how", ["port-closed", "simulator-killed"])
@pytest.mark.parametrize("kind", ["beacon-sim", "beacon-avrsim"])
def test_interrupted_commissioning_keeps_saved_config(kind, how, tmp_path):
    site, amap = _files(tmp_path, "1,22\n")
    trace = tmp_path / "beacon.trace"
    with Simulator(kind, eeprom=tmp_path / "cut.eep", trace=trace) as sim:
        before = _saved_config(
            sim
        )  # factory config (nothing saved yet) is what a reboot would show
        targets = com.build_targets(read_site(site), com.load_address_map(amap), amap)
        client = BeaconClient(sim.port)
        client.open()
        writes = {"n": 0}

        def cut(report: com.BeaconReport) -> None:
            # interrupt after the first register write, in the middle of the sequence
            if report.stage == "write":
                writes["n"] += 1
                if how == "port-closed":
                    client.close()
                    client.port = str(tmp_path / "gone")  # the adapter was unplugged
                else:
                    sim.kill()

        orig = client.write_raw

        def write_then_cut(name, raw, verify=True):
            orig(name, raw, verify)
            if name != "unlock":
                cut(com.BeaconReport(address=1, beacon_id=22, stage="write"))

        client.write_raw = write_then_cut  # type: ignore[method-assign]
        reports = com.commission(client, targets)
        client.close()
        assert writes["n"] >= 1
        assert not reports[0].ok and not reports[0].saved and reports[0].error

        sim.restart()  # power comes back: the beacon boots from its EEPROM
        assert _saved_config(sim) == before
        wait_trace_edges(trace, 100)  # simulated time, not wall time: avrsim may run slowly
        sim.stop()  # the trace file is complete once the simulator has exited
        # still transmitting its old program: edges all through the run after the restart
        assert trace_edges_after(trace, 0) > 100
        assert trace_header(trace)["id"] == str(before["beacon_id"])
