"""The shared test support itself: the CRC against its published check value, the missing-build policy,
a simulator that answers when its constructor returns and is reaped when stopped, and the leak check."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.builds import ROOT, require_build
from support.modbus_frames import crc16, frame, read_req
from support.simulators import Simulator, leaked_simulators


def test_crc16_modbus_check_value_and_frame_layout():
    assert crc16(b"123456789") == 0x4B37  # CRC-16/MODBUS check value
    f = frame(1, 4, b"\x00\x00\x00\x02")
    assert f == bytes.fromhex("01 04 00 00 00 02 71 CB")  # CRC low byte first
    assert crc16(f) == 0
    assert read_req(1, 4, 0, 2) == f


def test_missing_build_skips_locally_and_fails_in_ci(monkeypatch):
    missing = ROOT / "firmware" / "build" / "no-such-artefact"
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="no-such-artefact"):
        require_build(missing)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="make -C firmware all"):
        require_build(missing)
    require_build(Path(__file__))  # present: no effect


def test_simulator_answers_on_return_and_is_reaped(tmp_path, beacon_sim):
    sim = beacon_sim(eeprom=tmp_path / "e.eep")
    assert sim.port.startswith("/dev/pts/") and sim.alive()
    with sim.open_bus() as bus:  # no further waiting: the constructor returned once it answered
        assert bus.transact(read_req(1, 4, 0, 1), timeout=1.0)[:3] == bytes([1, 4, 2])
    pid = sim.proc.pid
    assert sim.stop() == 0  # SIGTERM ends beacon-sim cleanly
    assert not Path(f"/proc/{pid}").exists()  # reaped, not a zombie
    assert not sim.alive() and sim.returncode == 0


def test_leak_check_names_and_kills_a_running_simulator(tmp_path):
    sim = Simulator("beacon-sim", eeprom=tmp_path / "e.eep")
    pid = sim.proc.pid
    leaked = leaked_simulators()
    assert len(leaked) == 1 and f"beacon-sim (pid {pid})" in leaked[0]
    assert not Path(f"/proc/{pid}").exists()
    assert leaked_simulators() == []
    sim.stop()  # already reaped by the check: nothing left to do
