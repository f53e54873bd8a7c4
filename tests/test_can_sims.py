"""The CAN variant against the `canopen` library's own LSS master and RemoteNode, on beacon-sim's
simulated CAN bus through its SLCAN adapter (python-can's slcan interface on the pty).

Fastscan of 8 blank beacons, node-IDs stored and kept over a power cycle; an SDO round trip of every
commissioning object; the challenge-response unlock; exact SDO abort codes and malformed frames on
the wire; bus faults (error frames, dropped frames, a beacon going bus-off).
"""

from __future__ import annotations

import struct
import time

import can
import canopen
import pytest
from ringdot import canopen_objects as co
from ringdot import registers
from ringdot.device import credentials
from support.builds import ROOT
from support.can_sim import CanSimulator, assign_node_ids, lss_fast, network, wait_for

EDS = str(ROOT / "protocol/gen/beacon.eds")
SERIAL0 = 0x5244000000000001  # beacon-sim --can's default serial of beacon 1


def test_fastscan_finds_8_blank_beacons_and_they_boot_with_their_ids(tmp_path):
    with CanSimulator(8, eeprom=tmp_path / "e.bin") as sim:
        with network(sim.port) as net:
            t0 = time.monotonic()
            found = assign_node_ids(lss_fast(net), first_id=20)
            scan_s = time.monotonic() - t0
            assert sorted(found.values()) == [(SERIAL0 + k) & 0xFFFFFFFF for k in range(8)]
            assert list(found) == list(range(20, 28))
            # each boots at once (boot-up, pre-operational) and answers SDO at its node-ID
            for node_id, serial in found.items():
                node = net.add_node(node_id, EDS)
                assert node.sdo[0x1018][4].raw == serial
        print(f"fastscan + assign + store of 8 beacons: {scan_s:.1f} s")
        sim.restart()  # power cycle: the node-IDs come from EEPROM
        with network(sim.port) as net:
            for node_id, serial in found.items():
                node = net.add_node(node_id, EDS)
                assert node.nmt.wait_for_heartbeat(3) == "PRE-OPERATIONAL"
                assert node.sdo[0x1018][4].raw == serial
                assert (
                    node.sdo[0x2200 + registers.INPUT["serial"].address].raw & 0xFFFFFFFF == serial
                )
            ok, _ = lss_fast(net).fast_scan()
            assert not ok  # nobody is unconfigured any more
            lss = net.lss
            lss.send_switch_state_global(lss.CONFIGURATION_STATE)
            lss.send_switch_state_global(lss.WAITING_STATE)
            # selective switch by the full LSS address finds exactly one of them
            assert lss.send_switch_state_selective(
                co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION, found[23]
            )
            assert lss.inquire_node_id() == 23
            lss.send_switch_state_global(lss.WAITING_STATE)


def _one_node(sim: CanSimulator, net: canopen.Network, node_id: int = 5) -> canopen.RemoteNode:
    assert assign_node_ids(lss_fast(net), node_id) == {node_id: SERIAL0 & 0xFFFFFFFF}
    return net.add_node(node_id, EDS)


def _valid_other_value(name: str) -> int:
    """A value of commissioning register `name` that differs from its default and is accepted."""
    reg = registers.HOLDING[name]
    if reg.enum:
        return next(v for v in sorted(reg.enum.values()) if v != reg.default)
    if reg.default in reg.also:  # e.g. osccal 65535 "keep the factory trim"
        return reg.min
    return reg.default + 1 if reg.default < reg.max else reg.default - 1


def test_sdo_round_trip_of_every_commissioning_object(tmp_path):
    sim = CanSimulator(1, eeprom=tmp_path / "e.bin")
    with sim, network(sim.port) as net:
        node = _one_node(sim, net)
        node.sdo[co.OBJECTS["unlock"].index].raw = registers.UNLOCK_KEY
        assert node.sdo[co.OBJECTS["unlock"].index].raw == 1
        commissioning = [n for n, r in registers.HOLDING.items() if r.unlock and n in co.OBJECTS]
        assert len(commissioning) >= 10
        written = {}
        for name in commissioning:
            obj = node.sdo[co.OBJECTS[name].index]
            assert obj.raw == registers.HOLDING[name].default, name
            written[name] = _valid_other_value(name)
            obj.raw = written[name]
            assert obj.raw == written[name], name
        # staged only: input status says staged differs from live
        status = node.sdo[co.OBJECTS["status"].index].raw
        assert status & registers.ENUMS["status"]["staged_dirty"]
        # the identify duration and the heartbeat are plain objects too
        node.sdo[co.OBJECTS["identify_seconds"].index].raw = 3
        assert node.sdo[co.OBJECTS["identify_seconds"].index].raw == 3
        node.sdo[0x1017].raw = 200
        assert node.sdo[0x1017].raw == 200
        # revert staged to the defaults, then a valid change applied and saved
        for name in commissioning:
            node.sdo[co.OBJECTS[name].index].raw = registers.HOLDING[name].default
        node.sdo[co.OBJECTS["beacon_id"].index].raw = 77
        node.sdo[co.OBJECTS["command"].index].raw = registers.ENUMS["command"]["save"]
        assert node.sdo[co.OBJECTS["config_slot"].index].raw in (1, 2)
        assert node.sdo[co.OBJECTS["unlock"].index].raw == 0  # a save ends the session
    sim.start()  # power cycle
    with sim, network(sim.port) as net2:
        node2 = net2.add_node(5, EDS)
        assert node2.nmt.wait_for_heartbeat(3) == "PRE-OPERATIONAL"
        assert node2.sdo[co.OBJECTS["beacon_id"].index].raw == 77
        assert node2.sdo[co.OBJECTS["status"].index].raw & registers.ENUMS["status"]["from_eeprom"]


def test_challenge_response_unlock_and_beacon_key(tmp_path):
    with CanSimulator(1, eeprom=tmp_path / "e.bin") as sim, network(sim.port) as net:
        node = _one_node(sim, net)
        serial = node.sdo[co.OBJECTS["serial"].index].raw.to_bytes(8, "big")
        nonce_obj = node.sdo[co.OBJECTS["nonce"].index]
        response = node.sdo[co.OBJECTS["unlock_response"].index]
        factory = credentials.factory_key(serial)
        nonce = nonce_obj.raw
        bad = bytearray(credentials.tag(factory, 2, serial, nonce))
        bad[0] ^= 1
        with pytest.raises(canopen.SdoAbortedError) as e:
            response.raw = bytes(bad)
        assert e.value.code == 0x06090030
        nonce = nonce_obj.raw
        response.raw = credentials.tag(factory, 2, serial, nonce)
        assert node.sdo[co.OBJECTS["unlock"].index].raw == 1
        # a beacon key, derived from a site key, replaces the factory key
        site = bytes(range(16))
        key = credentials.beacon_key(site, serial)
        nonce = nonce_obj.raw
        enc = credentials.encrypt_key(factory, serial, nonce, key)
        node.sdo[co.OBJECTS["set_key"].index].raw = enc + credentials.tag(
            factory, 4, serial, nonce, enc
        )
        status = node.sdo[co.OBJECTS["status"].index].raw
        assert status & registers.ENUMS["status"]["key_set"]
        with pytest.raises(canopen.SdoAbortedError) as e:  # the public factory key is gone
            node.sdo[co.OBJECTS["unlock"].index].raw = registers.UNLOCK_KEY
        assert e.value.code == 0x06090030
        nonce = nonce_obj.raw
        response.raw = credentials.tag(key, 2, serial, nonce)
        assert node.sdo[co.OBJECTS["unlock"].index].raw == 1


def test_sdo_abort_codes(tmp_path):
    with CanSimulator(1, eeprom=tmp_path / "e.bin") as sim, network(sim.port) as net:
        node = _one_node(sim, net)
        cases = [
            (lambda: node.sdo.upload(0x3000, 0), 0x06020000),
            (lambda: node.sdo.upload(0x1018, 9), 0x06090011),
            (lambda: node.sdo.download(0x1000, 0, b"\0\0\0\0"), 0x06010002),
            (lambda: node.sdo.upload(co.OBJECTS["command"].index, 0), 0x06010001),
            (lambda: node.sdo.download(co.OBJECTS["beacon_id"].index, 0, b"\1\0"), 0x08000022),
            (lambda: node.sdo.download(co.OBJECTS["beacon_id"].index, 0, b"\1\0\0"), 0x06070010),
            (lambda: node.sdo.download(co.OBJECTS["unlock"].index, 0, b"\1\1"), 0x06090030),
        ]
        for call, code in cases:
            with pytest.raises(canopen.SdoAbortedError) as e:
                call()
            assert e.value.code == code
        node.sdo.download(co.OBJECTS["unlock"].index, 0, struct.pack("<H", registers.UNLOCK_KEY))
        with pytest.raises(canopen.SdoAbortedError) as e:
            node.sdo.download(co.OBJECTS["id_bits"].index, 0, struct.pack("<H", 17))
        assert e.value.code == 0x06090030
        # a config the program check refuses: abort, and an EMCY 0x6300 with the reason
        node.sdo[co.OBJECTS["beacon_id"].index].raw = 600
        with pytest.raises(canopen.SdoAbortedError) as e:
            node.sdo[co.OBJECTS["command"].index].raw = registers.ENUMS["command"]["apply"]
        assert e.value.code == 0x06090030
        assert wait_for(lambda: node.emcy.active)
        err = node.emcy.active[-1]
        perr = registers.ENUMS["program_error"]["id"]
        assert err.code == 0x6300 and err.register == 1
        assert struct.unpack_from("<H", err.data)[0] == registers.ENUMS["error"]["program"] + perr
        assert node.sdo[0x1001].raw == 1


def _raw_request(
    bus: can.BusABC, cob: int, data: bytes, answer_cob: int, wait: float = 1.0
) -> can.Message | None:
    bus.send(can.Message(arbitration_id=cob, data=data, is_extended_id=False))
    deadline = time.monotonic() + wait
    while time.monotonic() < deadline:
        m = bus.recv(0.1)
        if m is not None and m.arbitration_id == answer_cob:
            return m
    return None


def test_malformed_frames_on_the_wire(tmp_path):
    with CanSimulator(1, eeprom=tmp_path / "e.bin") as sim:
        with network(sim.port) as net:
            _one_node(sim, net, 6)
        with can.Bus(
            interface="slcan", channel=sim.port, bitrate=250000, sleep_after_open=0
        ) as bus:
            req, ans = 0x606, 0x586
            # fewer than 8 bytes: no SDO request, no answer
            assert _raw_request(bus, req, bytes([0x40, 0x00, 0x10, 0]), ans) is None
            # unknown command specifier (ccs 7) and block transfer: 0x05040001
            m = _raw_request(bus, req, bytes([0xE0, 0x00, 0x10, 0, 0, 0, 0, 0]), ans)
            assert m is not None and m.data[0] == 0x80
            assert struct.unpack_from("<I", m.data, 4)[0] == 0x05040001
            m = _raw_request(bus, req, bytes([0xC6, 0x00, 0x10, 0, 8, 0, 0, 0]), ans)
            assert struct.unpack_from("<I", m.data, 4)[0] == 0x05040001
            # a segment without a transfer
            m = _raw_request(bus, req, bytes([0x60, 0, 0, 0, 0, 0, 0, 0]), ans)
            assert struct.unpack_from("<I", m.data, 4)[0] == 0x05040001
            # segmented upload of the device name, then a segment with the wrong toggle bit
            m = _raw_request(bus, req, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]), ans)
            assert m.data[0] == 0x41 and m.data[4] == len(co.DEVICE_NAME)
            m = _raw_request(bus, req, bytes([0x70, 0, 0, 0, 0, 0, 0, 0]), ans)
            assert struct.unpack_from("<I", m.data, 4)[0] == 0x05030000
            # a transfer left idle is aborted by the node after its timeout
            m = _raw_request(bus, req, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]), ans)
            assert m.data[0] == 0x41
            m = _raw_request(bus, 0x000, bytes([0x01]), ans, wait=3.0)  # NMT, DLC 1: ignored
            assert m is not None and struct.unpack_from("<I", m.data, 4)[0] == 0x05040000
            # LSS with a short frame or an unknown command specifier: silence
            assert _raw_request(bus, 0x7E5, bytes([0x5E]), 0x7E4) is None
            assert _raw_request(bus, 0x7E5, bytes([0x99] + [0] * 7), 0x7E4) is None
            # the node still serves a well-formed request
            m = _raw_request(bus, req, bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0]), ans)
            assert m.data[0] == 0x43


def test_bus_faults_error_frames_drops_and_bus_off(tmp_path):
    eeprom = tmp_path / "e.bin"
    with CanSimulator(2, eeprom=eeprom) as sim, network(sim.port) as net:
        assert len(assign_node_ids(lss_fast(net), 30)) == 2
    extra = ("--error-every", "5", "--drop-every", "9", "--bus-off", "2:0:3")
    with CanSimulator(2, eeprom=eeprom, extra=extra) as sim, network(sim.port) as net:
        n30, n31 = net.add_node(30, EDS), net.add_node(31, EDS)
        n30.sdo.MAX_RETRIES = 3  # a dropped answer is a timeout: ask again
        for _ in range(20):  # error frames are retried by the bus; dropped answers re-asked
            assert n30.sdo[0x1018][1].raw == co.VENDOR_ID
        with pytest.raises(canopen.SdoCommunicationError):
            n31.sdo.upload(0x1018, 1)  # bus-off: silent
        assert n31.nmt.wait_for_heartbeat(5) == "PRE-OPERATIONAL"  # back after 3 s
        assert n31.sdo[0x1018][1].raw == co.VENDOR_ID
