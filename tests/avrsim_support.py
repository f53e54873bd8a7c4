"""Helpers for the beacon-avrsim system tests (tests/test_avrsim_*.py, tests/test_flash_*.py).

The binaries come from ``make firmware`` (``make test`` builds them first). A configuration is put
into an EEPROM image by the native simulator (``beacon-sim --set ...``), which runs the same core
and therefore writes the same A/B config-store layout the AVR build reads.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "firmware" / "build"
AVRSIM = BUILD / "sim" / "beacon-avrsim"
BEACON_SIM = BUILD / "host" / "beacon-sim"
ELF = BUILD / "avr" / "beacon.elf"
FAULTS_ELF = BUILD / "avr" / "beacon-faults.elf"
HEX = BUILD / "avr" / "beacon.hex"
OPTIBOOT = BUILD / "sim" / "optiboot_atmega328.hex"
CLOCK_HZ = 16_000_000


def require_builds(*paths: Path) -> None:
    """Fail (not skip) with a clear message when a firmware artefact is missing."""
    missing = [str(p.relative_to(ROOT)) for p in paths if not p.exists()]
    assert not missing, f"missing build outputs {missing}: run `make firmware` first"


def make_eeprom(path: Path, settings: dict[str, object]) -> Path:
    """An EEPROM image holding ``settings`` (register names, beacon-sim ``--set`` syntax)."""
    require_builds(BEACON_SIM)
    if path.exists():
        path.unlink()
    args = [str(BEACON_SIM), "--eeprom", str(path), "--duration", "0.001"]
    for key, value in settings.items():
        args += ["--set", f"{key}={value}"]
    subprocess.run(args, check=True, capture_output=True, timeout=30)
    assert path.stat().st_size == 1024
    return path


def run_avrsim(args: list[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    require_builds(AVRSIM)
    return subprocess.run(
        [str(AVRSIM), "--quiet", *args],
        check=True,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_beacon_sim(args: list[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    require_builds(BEACON_SIM)
    return subprocess.run(
        [str(BEACON_SIM), *args],
        check=True,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def trace_ticks(path: Path) -> tuple[np.ndarray, np.ndarray, dict[str, str]]:
    """(ticks int64, levels (K, 2), header) of an edge trace, ticks recovered exactly (SPEC §5)."""
    header: dict[str, str] = {}
    rows: list[tuple[int, int, int]] = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            for tok in line[1:].split():
                if "=" in tok:
                    k, v = tok.split("=", 1)
                    header[k] = v
        elif line.strip():
            t, r, d = (int(x) for x in line.split())
            rows.append((t, r, d))
    arr = np.array(rows, dtype=np.int64).reshape(-1, 3)
    clock = float(header.get("clock_hz", CLOCK_HZ))
    ticks = np.rint(arr[:, 0] * clock / 1e9).astype(np.int64)
    return ticks, arr[:, 1:].astype(np.uint8), header


def read_bus_log(path: Path) -> list[tuple[int, str, list[str]]]:
    """Lines of a ``--bus-log`` file as (t_ns, kind, fields)."""
    out = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 2:
            out.append((int(parts[0]), parts[1], parts[2:]))
    return out


def wait_simulated(bus_log: Path, after_last_reset_s: float, timeout_s: float = 60.0) -> None:
    """Wait (wall clock) until a running simulator's bus log shows ``after_last_reset_s`` simulated
    seconds after its last reset (its once-per-second heartbeat lines), however fast it runs."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        events = read_bus_log(bus_log) if bus_log.exists() else []
        resets = [t for t, kind, _ in events if kind == "reset"]
        seconds = [t for t, kind, _ in events if kind == "second"]
        start = resets[-1] if resets else 0
        if seconds and seconds[-1] - start >= after_last_reset_s * 1e9:
            return
        time.sleep(0.2)
    raise AssertionError(f"the simulator did not reach {after_last_reset_s} s after its last reset")
