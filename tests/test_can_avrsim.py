"""The real CAN-variant ELF (build/avr/beacon-can.elf: the core with RD_BUS_CAN and the MCP2515
driver) in beacon-avrsim --can, whose MCP2515 model sits on the simulated SPI, against the
`canopen` library's LSS master and RemoteNode: fastscan finds the blank beacon, the node-ID is
stored and kept over a power cycle, SDO round trip of every commissioning object, abort codes,
and `ringdot beacon --can` commissioning end to end; and eight beacons (eight simavr processes on
the lock-step bus of `--can --count N`): fastscan finds all eight with blank node-IDs, they store
their IDs and boot with them after a power cycle."""

from __future__ import annotations

import json

import canopen
import pytest
from ringdot import canopen_objects as co
from ringdot import registers
from support.builds import ROOT
from support.can_sim import CanSimulator, assign_node_ids, network
from support.cli import ringdot

EDS = str(ROOT / "protocol/gen/beacon.eds")
SERIAL = 0x5244000000000005  # few one bits: each costs the LSS master one answer timeout
AVR = {"kind": "beacon-avrsim", "extra": ("--serial", f"{SERIAL:016x}")}


def _lss(net: canopen.Network) -> canopen.lss.LssMaster:
    net.lss.RESPONSE_TIMEOUT = 0.2  # simavr paced to the wall clock; margin for a loaded CPU
    return net.lss


def test_fastscan_node_id_survives_power_cycle_and_sdo_round_trip(tmp_path):
    sim = CanSimulator(1, eeprom=tmp_path / "e.bin", **AVR)
    with sim, network(sim.port) as net:
        lss = _lss(net)
        ok, ident = lss.fast_scan()
        assert ok and ident == [co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION, SERIAL & 0xFFFFFFFF]
        lss.configure_node_id(9)
        lss.store_configuration()
        lss.send_switch_state_global(lss.WAITING_STATE)
        node = net.add_node(9, EDS)
        node.sdo.RESPONSE_TIMEOUT = 1.0
        assert node.nmt.wait_for_heartbeat(3) == "PRE-OPERATIONAL"
        assert node.sdo[0x1008].raw == co.DEVICE_NAME  # segmented upload through the MCP2515
        assert node.sdo[co.OBJECTS["serial"].index].raw == SERIAL
        node.sdo[co.OBJECTS["unlock"].index].raw = registers.UNLOCK_KEY
        for name, reg in registers.HOLDING.items():
            if not reg.unlock or name not in co.OBJECTS:
                continue
            value = reg.min if reg.default in reg.also else reg.max
            node.sdo[co.OBJECTS[name].index].raw = value
            assert node.sdo[co.OBJECTS[name].index].raw == value, name
        with pytest.raises(canopen.SdoAbortedError) as e:
            node.sdo[co.OBJECTS["id_bits"].index].raw = 17
        assert e.value.code == 0x06090030
        with pytest.raises(canopen.SdoAbortedError) as e:
            node.sdo.upload(0x3000, 0)
        assert e.value.code == 0x06020000
    sim.start()  # power cycle: the node-ID comes from the EEPROM
    with sim, network(sim.port) as net:
        node = net.add_node(9, EDS)
        node.sdo.RESPONSE_TIMEOUT = 1.0
        assert node.nmt.wait_for_heartbeat(3) == "PRE-OPERATIONAL"
        assert node.sdo[0x1018][4].raw == SERIAL & 0xFFFFFFFF
        ok, _ = _lss(net).fast_scan()
        assert not ok


def test_ringdot_commission_over_can(tmp_path, monkeypatch):
    monkeypatch.setenv("RINGDOT_SITE_KEY", "000102030405060708090a0b0c0d0e0f")
    nodes = tmp_path / "nodes.csv"
    nodes.write_text("address,id\n7,57\n")
    sim = CanSimulator(1, eeprom=tmp_path / "e.bin", **AVR)
    with sim:
        can = f"slcan:{sim.port}"
        res = ringdot("beacon", "--can", can, "--timeout", "1", "commission", "--site",
                      str(ROOT / "examples/site.yaml"), "--map", str(nodes), "--json")  # fmt: skip
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["ok"] and doc["assigned"][0]["node_id"] == 7
        assert doc["beacons"][0]["key_set"]
    sim.start()
    with sim:
        res = ringdot("beacon", "--can", f"slcan:{sim.port}", "--address", "7", "--timeout", "1",
                      "info", "--json")  # fmt: skip
        assert res.returncode == 0, res.stderr
        info = json.loads(res.stdout)
        assert info["config"]["beacon_id"] == 57
        assert {"from_eeprom", "key_set"} <= set(info["status_flags"])


def test_fastscan_finds_8_blank_avr_beacons_and_they_boot_with_their_ids(tmp_path):
    """Eight simavr cores on the lock-step bus: every beacon runs the same simulated slices, so
    their identical fastscan answers merge as on a real bus whatever CPU each gets."""
    base = 0x5244000000000000  # LSS serials 0..7
    sim = CanSimulator(8, eeprom=tmp_path / "e.bin", kind="beacon-avrsim",
                       extra=("--serial", f"{base:016x}"))  # fmt: skip
    serials = [(base + k) & 0xFFFFFFFF for k in range(8)]
    with sim:
        with network(sim.port) as net:
            found = assign_node_ids(_lss(net), first_id=20)
            assert sorted(found.values()) == serials
            assert list(found) == list(range(20, 28))
            for node_id, serial in found.items():
                node = net.add_node(node_id, EDS)
                node.sdo.RESPONSE_TIMEOUT = 1.0
                assert node.sdo[0x1018][4].raw == serial
        sim.restart()  # power cycle of the whole bus: the node-IDs come from the EEPROM files
        with network(sim.port) as net:
            for node_id, serial in found.items():
                node = net.add_node(node_id, EDS)
                node.sdo.RESPONSE_TIMEOUT = 1.0
                assert node.nmt.wait_for_heartbeat(3) == "PRE-OPERATIONAL"
                assert node.sdo[0x1018][4].raw == serial
            ok, _ = _lss(net).fast_scan()
            assert not ok  # nobody is unconfigured any more
