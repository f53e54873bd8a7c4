"""``ringdot flash --bus --all``: beacon by beacon, resumable, stops at the first failure (the bus
itself is covered by tests/test_bus_flash.py; here flash_over_bus is replaced)."""

from __future__ import annotations

import json

import pytest
from ringdot.cli.main import main
from ringdot.device import fleet_update
from ringdot.device.app_image import stamp
from ringdot.device.bus_flash import BusFlashResult
from ringdot.device.flash import FlashResult
from ringdot.device.intel_hex import HexImage
from ringdot.errors import DeviceError, FormatError


@pytest.fixture
def firmware(tmp_path):
    path = tmp_path / "fw.hex"
    path.write_text(
        stamp(HexImage("fw.hex", {a: a & 0xFF for a in range(64)}), 0x0102).to_hex_text()
    )
    return path


class FakeBus:
    """Records the addresses flashed; fails the ones in ``broken``."""

    def __init__(self, broken: set[int] = frozenset()) -> None:
        self.broken = set(broken)
        self.flashed: list[int] = []

    def __call__(self, port, address, firmware, **options) -> BusFlashResult:
        self.flashed.append(address)
        if address in self.broken:
            raise DeviceError(f"beacon {address}: the bootloader stopped answering part way")
        flash = FlashResult(port, str(firmware), 64, True, "0x1e950f", 1.0)
        return BusFlashResult(address, flash, "1.2", False, 2.0)


def test_all_in_order_then_a_rerun_skips_the_done(tmp_path, firmware, monkeypatch):
    bus = FakeBus()
    monkeypatch.setattr(fleet_update, "flash_over_bus", bus)
    state = tmp_path / "state.json"
    s = fleet_update.update_all("/dev/bus", [3, 1, 2], firmware, state)
    assert bus.flashed == [3, 1, 2] and s.updated == [3, 1, 2] and s.complete
    doc = json.loads(state.read_text())
    assert sorted(doc["done"]) == ["1", "2", "3"] and doc["done"]["1"]["fw_version"] == "1.2"
    bus.flashed.clear()
    s = fleet_update.update_all("/dev/bus", [3, 1, 2, 4], firmware, state)
    assert bus.flashed == [4] and s.skipped == [3, 1, 2] and s.updated == [4]


def test_stops_at_the_first_failure_and_resumes_with_it(tmp_path, firmware, monkeypatch):
    bus = FakeBus(broken={2})
    monkeypatch.setattr(fleet_update, "flash_over_bus", bus)
    state = tmp_path / "state.json"
    s = fleet_update.update_all("/dev/bus", [1, 2, 3], firmware, state)
    assert bus.flashed == [1, 2] and s.updated == [1] and list(s.failed) == [2]
    assert s.pending == [3] and not s.complete
    assert "part way" in s.as_dict()["failed"]["2"]
    bus.broken.clear()
    bus.flashed.clear()
    s = fleet_update.update_all("/dev/bus", [1, 2, 3], firmware, state)
    assert bus.flashed == [2, 3] and s.skipped == [1] and s.complete


def test_another_image_starts_over_and_a_bad_state_file_is_refused(tmp_path, firmware, monkeypatch):
    bus = FakeBus()
    monkeypatch.setattr(fleet_update, "flash_over_bus", bus)
    state = tmp_path / "state.json"
    fleet_update.update_all("/dev/bus", [1], firmware, state)
    other = tmp_path / "other.hex"
    other.write_text(stamp(HexImage("o.hex", {0: 1, 1: 2}), 0x0103).to_hex_text())
    bus.flashed.clear()
    fleet_update.update_all("/dev/bus", [1], other, state)
    assert bus.flashed == [1]
    state.write_text("{not json")
    with pytest.raises(FormatError, match="state file"):
        fleet_update.update_all("/dev/bus", [1], firmware, state)


def test_cli_all_needs_a_site_with_addresses(tmp_path, firmware, monkeypatch, capsys):
    bus = FakeBus(broken={7})
    monkeypatch.setattr(fleet_update, "flash_over_bus", bus)
    args = ["flash", "--bus", "/dev/bus", "--firmware", str(firmware)]
    assert main([*args, "--all"]) == 2
    assert "--all needs --site" in capsys.readouterr().err
    assert main(["flash", "--port", "/dev/x", "--firmware", str(firmware), "--all"]) == 2
    assert "need --bus" in capsys.readouterr().err
    site = tmp_path / "site.yaml"
    site.write_text(
        "beacons:\n"
        "  - {id: 1, position: [0, 0, 3], address: 5}\n"
        "  - {id: 2, position: [1, 0, 3]}\n"
        "  - {id: 3, position: [2, 0, 3], address: 7}\n"
    )
    assert main([*args, "--all", "--site", str(site), "--json"]) == 2
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["updated"] == [5] and summary["failed"].keys() == {"7"}
    assert "beacon 7 failed" in out.err and out.err.count("ringdot:") == 1
    assert json.loads((tmp_path / "site.yaml.flash-state.json").read_text())["done"].keys() == {"5"}
