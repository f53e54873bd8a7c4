"""The firmware build outputs the system tests run, and the one policy for a missing one.

A missing artefact skips the test on a developer's machine (the message says what to build) and fails it
when the environment variable ``CI`` is set (``.ci/run`` runs with ``CI=true``): CI must never pass by
skipping the firmware.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "firmware" / "build"
BEACON_SIM = BUILD / "host" / "beacon-sim"
AVRSIM = BUILD / "sim" / "beacon-avrsim"
ELF = BUILD / "avr" / "beacon.elf"
FAULTS_ELF = BUILD / "avr" / "beacon-faults.elf"
HEX = BUILD / "avr" / "beacon.hex"
OPTIBOOT = BUILD / "sim" / "optiboot_atmega328.hex"
BOOTLOADER = BUILD / "boot" / "bootloader.hex"  # firmware/boot, the RS-485 bootloader
BOOTLOADER_ELF = BUILD / "boot" / "bootloader.elf"
SIMULATORS = {"beacon-sim": BEACON_SIM, "beacon-avrsim": AVRSIM}


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def require_build(*paths: Path) -> None:
    """Skip (locally) or fail (in CI) unless every firmware artefact in ``paths`` exists and, for the
    simulators, is executable."""
    missing = [
        str(p.relative_to(ROOT))
        for p in paths
        if not p.is_file() or (p in SIMULATORS.values() and not os.access(p, os.X_OK))
    ]
    if not missing:
        return
    message = f"missing firmware build outputs {missing}: run `make -C firmware all`"
    if in_ci():
        pytest.fail(message, pytrace=False)
    pytest.skip(message)


def simulator_path(kind: str) -> Path:
    """The binary of ``kind`` ("beacon-sim" or "beacon-avrsim"), under the missing-build policy."""
    path = SIMULATORS[kind]
    require_build(path)
    return path
