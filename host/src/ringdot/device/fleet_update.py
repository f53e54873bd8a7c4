"""``ringdot flash --bus --all``: every beacon of a site, one after the other, resumable.

The state file (JSON, rewritten atomically after each beacon) records which addresses already run
the image (by its trailer CRC); a rerun with the same image skips them. The run stops at the first
beacon that fails: that beacon may be left in its bootloader, which would answer the STK500 bytes
meant for the next one, so it must be flashed (the rerun starts with it) before anything else.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ringdot.device.app_image import check_image
from ringdot.device.bus_flash import BusFlashResult, flash_over_bus
from ringdot.device.flash import load_firmware
from ringdot.errors import DeviceError, FormatError
from ringdot.fileio import write_text
from ringdot.formats._text import read_text

STATE_VERSION = 1


@dataclass
class FleetSummary:
    """What one ``--all`` run did."""

    image_crc: int
    version: str
    updated: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)  # already done by an earlier run
    failed: dict[int, str] = field(default_factory=dict)
    pending: list[int] = field(default_factory=list)  # not tried: the run stopped before them
    results: list[BusFlashResult] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return not self.failed and not self.pending

    def as_dict(self) -> dict[str, Any]:
        return {
            "image_crc": f"0x{self.image_crc:04X}",
            "fw_version": self.version,
            "updated": self.updated,
            "skipped": self.skipped,
            "failed": {str(a): why for a, why in self.failed.items()},
            "pending": self.pending,
            "complete": self.complete,
            "beacons": [r.as_dict() for r in self.results],
        }


def read_state(path: Path, image_crc: int) -> dict[int, dict[str, Any]]:
    """Addresses done with the image ``image_crc`` (an absent file: none; another image: none)."""
    if not path.exists():
        return {}
    try:
        doc = json.loads(read_text(path, 1 << 20))
        if doc.get("version") != STATE_VERSION:
            raise ValueError("version")
        if int(doc["image_crc"], 16) != image_crc:
            return {}
        return {int(a): dict(v) for a, v in doc["done"].items()}
    except (ValueError, KeyError, TypeError, AttributeError):
        raise FormatError(str(path), None, "expected a ringdot flash state file") from None


def write_state(path: Path, image_crc: int, done: dict[int, dict[str, Any]]) -> None:
    doc = {
        "version": STATE_VERSION,
        "image_crc": f"0x{image_crc:04X}",
        "done": {str(a): v for a, v in sorted(done.items())},
    }
    write_text(path, json.dumps(doc, indent=1) + "\n")


def update_all(
    port: str,
    addresses: list[int],
    firmware: str | Path,
    state_path: Path,
    *,
    on_beacon: Callable[[int, int, int], None] | None = None,
    **flash_options: Any,
) -> FleetSummary:
    """Flash ``addresses`` in order (``flash_options`` go to :func:`flash_over_bus`);
    ``on_beacon(index, count, address)`` before each one."""
    trailer = check_image(load_firmware(firmware))
    done = read_state(state_path, trailer.crc)
    summary = FleetSummary(image_crc=trailer.crc, version=trailer.version_text)
    todo = [a for a in addresses if a not in done]
    summary.skipped = [a for a in addresses if a in done]
    for i, address in enumerate(todo):
        if on_beacon:
            on_beacon(i, len(todo), address)
        try:
            result = flash_over_bus(port, address, firmware, **flash_options)
        except DeviceError as exc:
            summary.failed[address] = str(exc)
            summary.pending = todo[i + 1 :]
            break
        summary.results.append(result)
        summary.updated.append(address)
        done[address] = {"fw_version": result.version, "seconds": round(result.seconds, 1)}
        write_state(state_path, trailer.crc, done)
    return summary
