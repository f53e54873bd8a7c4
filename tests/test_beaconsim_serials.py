"""beacon-sim's per-beacon serial numbers and addresses (--serial, --same-address, --count): beacon k
gets serial HEX + k - 1 written into an EEPROM without one, a serial already in the EEPROM stays,
and the consecutive addresses of --count must fit in 1..247 unless --same-address gives them all
beacon 1's address."""

from __future__ import annotations

from pathlib import Path

from support.simulators import Simulator, run_simulator

SERIAL = 0x5244_0000_0000_0A00


def _serials(sim: Simulator, addresses: list[int]) -> list[int]:
    with sim.open_bus() as bus:
        return [bus.read_ir("serial", addr=a) for a in addresses]


def test_serial_counts_up_per_beacon_and_an_eeprom_keeps_its_own(tmp_path: Path) -> None:
    eeprom = tmp_path / "bus.eep"
    extra = ("--serial", f"{SERIAL:016x}")
    with Simulator("beacon-sim", eeprom=eeprom, count=3, extra=extra) as sim:
        assert _serials(sim, [1, 2, 3]) == [SERIAL, SERIAL + 1, SERIAL + 2]
    # a second power-on with another --serial: the serials are the EEPROMs' own now
    with Simulator("beacon-sim", eeprom=eeprom, count=3, extra=("--serial", "77")) as sim:
        assert _serials(sim, [1, 2, 3]) == [SERIAL, SERIAL + 1, SERIAL + 2]


def test_default_serials_differ_per_beacon(tmp_path: Path) -> None:
    with Simulator("beacon-sim", eeprom=tmp_path / "d.eep", count=3) as sim:
        serials = _serials(sim, [1, 2, 3])
    assert len(set(serials)) == 3


def test_count_addresses_must_fit_unless_they_are_shared(tmp_path: Path) -> None:
    args = ("--duration", "0.01", "--count", "2", "--set", "modbus_address=247")
    res = run_simulator("beacon-sim", "--eeprom", str(tmp_path / "a.eep"), *args, check=False)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "beacon-sim: --count: addresses would exceed 247 (see --help)"
    ]
    res = run_simulator(
        "beacon-sim", "--eeprom", str(tmp_path / "b.eep"), *args, "--same-address", check=False
    )
    assert res.returncode == 0, res.stderr
    # a saved first beacon decides where the consecutive addresses start
    run_simulator("beacon-sim", "--eeprom", str(tmp_path / "c.eep.1"), "--duration", "0.01",
                  "--set", "modbus_address=247")  # fmt: skip
    res = run_simulator("beacon-sim", "--eeprom", str(tmp_path / "c.eep"), "--duration", "0.01",
                        "--count", "2", check=False)  # fmt: skip
    assert res.returncode == 2 and "addresses would exceed 247" in res.stderr
