"""Issue 11 on the simulators: every attack of the issue replayed against beacon-sim and beacon-avrsim
(the beacons keep their address, ID and coding; no identify storm; brute force locked out, measured;
saves rate-limited), commissioning killed with SIGKILL at every step (the saved configuration is the
old or the new one, never a foreign mix), ``recover`` on 8 beacons forced to one address, and a site
key that locks writes while pymodbus and mbpoll still read without it (SPEC §8.7, §8.8)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymodbus.client import ModbusSerialClient
from ringdot import registers as regmap
from support.cli import mbpoll_holding, ringdot
from support.modbus_frames import HR, IR, UNLOCK_KEY, crc16, with_crc, write_single
from support.raw_bus import RawBus
from support.simulators import Simulator

KINDS = ["beacon-sim", "beacon-avrsim"]
CMD = regmap.COMMANDS
ERR = regmap.ENUMS["error"]
STATUS = regmap.ENUMS["status"]
ISSUE_RESET_FRAME = bytes.fromhex("0010010000020452440004")  # + CRC: unlock + factory_reset


def exception_of(reply: bytes) -> int | None:
    """The exception code of a reply, None for a normal reply."""
    assert len(reply) >= 5 and crc16(reply) == 0, reply.hex()
    return reply[2] if reply[1] & 0x80 else None


def identity(bus: RawBus, addr: int = 1) -> tuple[int, int, int]:
    return (
        bus.read_hr("modbus_address", addr),
        bus.read_hr("beacon_id", addr),
        bus.read_hr("coding", addr),
    )


@pytest.fixture(params=KINDS)
def sim(request: pytest.FixtureRequest, tmp_path: Path, start_simulator) -> Simulator:
    return start_simulator(request.param, eeprom=tmp_path / "e.eep", realtime=False)


def test_broadcast_site_reset_and_identify_storm_do_nothing(sim: Simulator) -> None:
    """The issue's 13-byte site reset and the two-write identify storm, broadcast."""
    with sim.open_bus() as bus:
        before = identity(bus)
        assert bus.expect_silence(with_crc(ISSUE_RESET_FRAME)) == b""
        assert bus.expect_silence(write_single(0, HR["identify_seconds"], 3600)) == b""
        assert bus.expect_silence(write_single(0, HR["command"], CMD["identify"])) == b""
        assert identity(bus) == before
        assert bus.read_ir("identify_remaining") == 0
        assert not bus.read_ir("status") & STATUS["identify"]
        assert bus.read_ir("config_seq") == 0  # nothing was saved


def test_identify_is_bounded_and_rate_limited(sim: Simulator) -> None:
    with sim.open_bus() as bus:
        assert exception_of(bus.transact(write_single(1, HR["identify_seconds"], 3600))) == 3
        assert exception_of(bus.transact(write_single(1, HR["identify_seconds"], 60))) is None
        assert exception_of(bus.transact(write_single(1, HR["command"], CMD["identify"]))) is None
        assert 0 < bus.read_ir("identify_remaining") <= 60
        # a second one, from anyone without a session, within 10 minutes: busy
        assert exception_of(bus.transact(write_single(1, HR["command"], CMD["identify"]))) == 6
        assert bus.read_ir("last_error") == ERR["rate_limited"]


def test_brute_force_is_locked_out_and_stays_locked_after_a_reset(sim: Simulator) -> None:
    """Wrong unlock values as fast as the bus allows: from the 3rd on each wrong answer blocks
    unlocking for 2^(n-3) s, even for the right value, also after a power cycle."""
    with sim.open_bus() as bus:
        up0 = bus.read_ir("uptime")
        tried = evaluated = 0
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:
            code = exception_of(bus.transact(write_single(1, HR["unlock"], 0x1000 + tried)))
            tried += 1
            assert code in (3, 6)
            evaluated += code == 3
        elapsed = max(1, bus.read_ir("uptime") - up0 + 1)
        # what the back-off allows in `elapsed` beacon seconds: 3 free, then waits 1, 2, 4, ... s
        allowed, t, n = 3, 0, 3
        while True:
            t += 2 ** (n - 3)
            if t > elapsed:
                break
            allowed, n = allowed + 1, n + 1
        rate = tried / 4.0
        print(f"\n{sim.kind}: {tried} wrong unlocks at {rate:.0f}/s, {evaluated} evaluated in "
              f"{elapsed} beacon s (the rule allows {allowed}; 15 in the first hour, then 1/h)")  # fmt: skip
        assert tried > 20 and evaluated <= allowed
        assert bus.read_ir("auth_failures") == evaluated
        assert bus.read_ir("auth_attempts") == tried
        assert bus.read_ir("status") & STATUS["locked_out"]
        # the right value is refused too while locked out
        assert exception_of(bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))) == 6
        assert bus.read_ir("last_error") == ERR["locked_out"]
    sim.restart()  # power cycle: the count is in EEPROM, the wait starts again from boot
    with sim.open_bus() as bus:
        assert bus.read_ir("auth_failures") == evaluated
        assert bus.read_ir("status") & STATUS["locked_out"]
        assert exception_of(bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))) == 6


def test_saves_are_rate_limited_and_an_unchanged_save_writes_nothing(sim: Simulator) -> None:
    """The issue's EEPROM wear-out: 45 saves a second were accepted. Now a burst of 8, then one per
    30 s, and a save of what is stored already costs no EEPROM write."""
    with sim.open_bus() as bus:
        accepted = busy = 0
        t0 = time.monotonic()
        for i in range(20):
            bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))
            bus.transact(write_single(1, HR["beacon_id"], 100 + i))
            code = exception_of(bus.transact(write_single(1, HR["command"], CMD["save"])))
            accepted += code is None
            busy += code == 6
        assert accepted + busy == 20
        assert accepted <= 8 + int((time.monotonic() - t0) / 30) + 1
        assert bus.read_ir("eeprom_wear") == accepted
        wear = bus.read_ir("eeprom_wear")
        saved_id = bus.read_hr("beacon_id")
        for _ in range(5):  # unchanged: accepted, free, nothing written
            bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))
            bus.transact(write_single(1, HR["beacon_id"], saved_id))
            assert exception_of(bus.transact(write_single(1, HR["command"], CMD["save"]))) in (
                None,
                6,
            )
        assert bus.read_ir("eeprom_wear") == wear


# ------------------------------------------------------------------------------------ recover


def test_recover_resolves_eight_beacons_forced_to_one_address(tmp_path: Path) -> None:
    with Simulator(
        "beacon-sim",
        eeprom=tmp_path / "bus.eep",
        count=8,
        extra=("--same-address", "--set", "modbus_address=1"),
        ready_address=None,
    ) as sim:
        common = ("beacon", "--port", sim.port, "--json")
        scan = (*common, "scan", "--baud", "19200", "--parity", "E", "--last", "12")
        res = ringdot(*scan)
        assert res.returncode == 0, res.stderr
        doc = json.loads(res.stdout)
        assert doc["duplicates"] == [1]
        serials = doc["beacons"][0]["serials"]
        assert len(set(serials)) == 8
        t = time.monotonic()
        res = ringdot(*common, "recover", "--last", "12")
        took = time.monotonic() - t
        assert res.returncode == 0, res.stderr
        moves = json.loads(res.stdout)["moves"]
        assert sorted(m["to"] for m in moves) == list(range(2, 9))
        print(f"\nrecover: 8 beacons at address 1 -> 1..8 in {took:.1f} s")
        sim.restart()  # the new addresses are saved (a restarted simulator may get another pty)
        scan = ("beacon", "--port", sim.port, "--json", *scan[4:])
        doc = json.loads(ringdot(*scan).stdout)
        assert doc["duplicates"] == []
        assert sorted(b["address"] for b in doc["beacons"]) == list(range(1, 9))
        assert sorted(s for b in doc["beacons"] for s in b["serials"]) == sorted(serials)


def test_scan_tries_every_baud_and_parity(sim: Simulator) -> None:
    # an answer timeout for a loaded machine (the scan's own 50 ms is for a real bus): beacon-avrsim
    # runs behind the wall clock there, and a late answer would count as no beacon at that setting
    res = ringdot("beacon", "--port", sim.port, "--json", "--timeout", "0.5", "scan", "--last", "2")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["found"] == [1] and doc["duplicates"] == []
    (b,) = doc["beacons"]
    assert len(b["serials"]) == 1
    assert len(doc["settings"]) == 15  # 5 baud rates x 3 parities
    # the pty carries bytes, not bit timing: the beacon answers at (nearly) every setting, surely at
    # its own, and is listed once
    assert "19200 8E" in b["answered_at"]


def test_set_refuses_an_address_that_is_taken(tmp_path: Path) -> None:
    with Simulator("beacon-sim", eeprom=tmp_path / "two.eep", count=2) as sim:
        res = ringdot("beacon", "--port", sim.port, "set", "modbus_address=2")
        assert res.returncode == 2 and "already answers at 2" in res.stderr
        res = ringdot("beacon", "--port", sim.port, "set", "modbus_address=9", "--save")
        assert res.returncode == 0, res.stderr


def test_restart_comms_leaves_listen_only(sim: Simulator) -> None:
    with sim.open_bus() as bus:
        body = bytes([1, 8, 0, 4, 0, 0])
        assert bus.expect_silence(with_crc(body)) == b""
        assert bus.transact(with_crc(bytes([1, 3, 0, 0, 0, 1])), timeout=0.4) == b""
    res = ringdot("beacon", "--port", sim.port, "restart-comms")
    assert res.returncode == 0, res.stderr
    with sim.open_bus() as bus:
        assert not bus.read_ir("status") & STATUS["listen_only"]


# ------------------------------------------------------------------------- site key, clients

SITE = """\
protocol: {coding: rupsook, bits: 9, header: long, fps_nominal: 30}
beacons:
  - {id: 41, position: [0.0, 0.0, 3.0], coding: tupsook}
"""


def test_site_key_locks_writes_and_reads_need_no_key(
    sim: Simulator, tmp_path: Path, monkeypatch
) -> None:
    site, amap, key = tmp_path / "site.yaml", tmp_path / "a.csv", tmp_path / "site.key"
    site.write_text(SITE)
    amap.write_text("1,41\n")
    key.write_text("00112233445566778899aabbccddeeff\n")
    common = ("beacon", "--port", sim.port)
    res = ringdot(*common, "--site-key-file", str(key), "--json", "commission", "--site", str(site),
                  "--map", str(amap))  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["beacons"][0]["key_set"] is True
    with sim.open_bus() as bus:
        assert bus.read_ir("status") & STATUS["key_set"]
        # the published factory unlock no longer works, and counts as a wrong answer
        assert exception_of(bus.transact(write_single(1, HR["unlock"], UNLOCK_KEY))) == 3
        # the issue's site reset, now unicast: refused, nothing changes
        assert exception_of(bus.transact(with_crc(bytes([1]) + ISSUE_RESET_FRAME[1:]))) == 3
        assert bus.read_hr("beacon_id") == 41
    monkeypatch.delenv("RINGDOT_SITE_KEY", raising=False)
    res = ringdot(*common, "set", "beacon_id=42")
    assert res.returncode == 2 and "site key" in res.stderr
    res = ringdot(*common, "--site-key-file", str(key), "set", "beacon_id=42", "--save")
    assert res.returncode == 0, res.stderr
    # key rotation: the old site key stops working, the new one works
    key2 = tmp_path / "site2.key"
    key2.write_text("ffeeddccbbaa99887766554433221100\n")
    res = ringdot(*common, "--site-key-file", str(key), "rekey", "--new-site-key-file", str(key2))
    assert res.returncode == 0, res.stderr
    res = ringdot(*common, "--site-key-file", str(key), "set", "beacon_id=43")
    assert res.returncode == 2 and "wrong key" in res.stderr
    res = ringdot(*common, "--site-key-file", str(key2), "set", "beacon_id=42", "--save")
    assert res.returncode == 0, res.stderr
    # reads need no key: pymodbus and mbpoll
    c = ModbusSerialClient(port=sim.port, baudrate=19200, parity="N", timeout=1.0, retries=2)
    assert c.connect()
    try:
        r = c.read_holding_registers(HR["beacon_id"], count=1, device_id=1)
        assert not r.isError() and r.registers == [42]
        r = c.read_input_registers(IR["serial"], count=4, device_id=1)
        assert not r.isError()
    finally:
        c.close()
    if shutil.which("mbpoll"):
        assert mbpoll_holding(sim.port, 1, HR["beacon_id"], 1) == [42]


# ------------------------------------------------------------------- interrupted commissioning

KILLER = """
import os, signal, sys
from ringdot.device import commission as com
from ringdot.device.modbus_client import BeaconClient
from ringdot.formats.site import read_site

port, site, amap, point = sys.argv[1:5]
kind, _, n = point.partition(":")
n = int(n or 0)
writes = 0
orig = BeaconClient.write_raw

def write_raw(self, name, raw, verify=True):
    global writes
    orig(self, name, raw, verify)
    writes += 1
    if kind == "write" and writes == n:
        os.kill(os.getpid(), signal.SIGKILL)

def on_stage(report):
    if report.stage == kind:
        os.kill(os.getpid(), signal.SIGKILL)

BeaconClient.write_raw = write_raw
targets = com.build_targets(read_site(site), com.load_address_map(amap))
with BeaconClient(port) as c:
    com.commission(c, targets, on_stage)
"""


@pytest.mark.parametrize("kind", KINDS)
def test_sigkill_at_every_step_leaves_old_or_new(kind: str, tmp_path: Path) -> None:
    """Commissioning killed (SIGKILL, no clean-up) at every stage and after every register write;
    then an unrelated ``set led_keys=both --save`` and a power cycle: the saved configuration is
    the old one or the target, each with the unrelated change, never a mix."""
    site, amap, script = tmp_path / "site.yaml", tmp_path / "a.csv", tmp_path / "kill.py"
    site.write_text(SITE)
    amap.write_text("1,41\n")
    script.write_text(KILLER)
    names = ("beacon_id", "coding", "symbol_period", "carrier_n", "hf_half_period")
    points = ["read", *[f"write:{i}" for i in range(1, 6)], "verify", "apply", "save", "check"]
    outcomes = []
    for point in points:
        eeprom = tmp_path / f"{point.replace(':', '_')}.eep"
        with Simulator(kind, eeprom=eeprom, realtime=False) as sim:
            with sim.open_bus() as bus:
                old = {n: bus.read_hr(n) for n in names}
            p = subprocess.run([sys.executable, str(script), sim.port, str(site), str(amap), point],
                               capture_output=True, text=True, timeout=60, env={**os.environ})  # fmt: skip
            assert p.returncode in (-signal.SIGKILL, 0), p.stderr
            res = ringdot("beacon", "--port", sim.port, "set", "led_keys=both", "--save")
            assert res.returncode == 0, res.stderr
            sim.restart()
            with sim.open_bus() as bus:
                got = {n: bus.read_hr(n) for n in names}
                assert bus.read_hr("led_keys") == regmap.ENUMS["led_keys"]["both"]
        new_id = got["beacon_id"] == 41
        if new_id:
            assert got["coding"] == regmap.ENUMS["coding"]["tupsook"], (point, got)
            outcomes.append("new")
        else:
            assert got == old, (point, got, old)
            outcomes.append("old")
    print(f"\n{kind}: kill points {dict(zip(points, outcomes, strict=True))}")
    assert outcomes[0] == "old" and outcomes[-1] == "new"


def test_commission_resumes_an_applied_unsaved_run(tmp_path: Path) -> None:
    """Killed between apply and save: the beacon reports `unsaved`; the next run saves the applied
    target (resume). Killed after a foreign apply: the next run rolls back first."""
    site, amap, script = tmp_path / "site.yaml", tmp_path / "a.csv", tmp_path / "kill.py"
    site.write_text(SITE)
    amap.write_text("1,41\n")
    script.write_text(KILLER)
    with Simulator("beacon-sim", eeprom=tmp_path / "r.eep") as sim:
        p = subprocess.run([sys.executable, str(script), sim.port, str(site), str(amap), "save"],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
        assert p.returncode == -signal.SIGKILL, p.stderr
        with sim.open_bus() as bus:
            assert bus.read_ir("status") & STATUS["unsaved"]
        res = ringdot("beacon", "--port", sim.port, "--json", "commission", "--site", str(site),
                      "--map", str(amap))  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert "saved the applied config" in json.loads(res.stdout)["beacons"][0]["resumed"]
        with sim.open_bus() as bus:
            assert not bus.read_ir("status") & STATUS["unsaved"]
        sim.restart()
        with sim.open_bus() as bus:
            assert bus.read_hr("beacon_id") == 41


@pytest.mark.parametrize("point", ["verify", "save"])
def test_sigterm_undoes_the_run(point: str, tmp_path: Path) -> None:
    """SIGTERM during commissioning: before apply the session is ended (staged values dropped),
    after apply the beacon is reverted to its saved config; then the process ends."""
    site, amap, script = tmp_path / "site.yaml", tmp_path / "a.csv", tmp_path / "term.py"
    site.write_text(SITE)
    amap.write_text("1,41\n")
    script.write_text(KILLER.replace("signal.SIGKILL)", "signal.SIGTERM)"))
    with Simulator("beacon-sim", eeprom=tmp_path / "t.eep") as sim:
        p = subprocess.run([sys.executable, str(script), sim.port, str(site), str(amap), point],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
        assert p.returncode != 0 and "KeyboardInterrupt" in p.stderr, p.stderr
        with sim.open_bus() as bus:
            status = bus.read_ir("status")
            assert not status & (STATUS["unlocked"] | STATUS["staged_dirty"] | STATUS["unsaved"])
            assert bus.read_hr("beacon_id") == regmap.HOLDING["beacon_id"].default
