"""Finding every beacon on a bus, duplicates included, and giving duplicates addresses of their own.

:func:`survey` asks each address, at each serial setting (baud, parity), which serials answer there
(FC 65 SCAN, split where answers collide: serial_ops.find_serials); a beacon whose firmware has no
FC 65 answers exception 01 and is listed without a serial. :func:`recover` keeps the lowest serial
at a shared address and moves every other one to a free address with the serial-addressed,
authenticated SET_ADDRESS (saved on the beacon at once), then checks each beacon answers alone at
its address.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from ringdot import registers as regmap
from ringdot.device import serial_ops
from ringdot.device.modbus_client import BeaconClient
from ringdot.errors import DeviceError

#: every serial setting the firmware supports: the baud enum (100 Bd units) x parity
BAUDS = tuple(v * 100 for v in sorted(regmap.ENUMS["baud"].values()))
PARITIES = ("E", "O", "N")


@dataclass
class AddressFinding:
    """What answered at one address with one serial setting."""

    baud: int
    parity: str
    address: int
    serials: list[bytes] = field(default_factory=list)
    legacy: bool = False  # answered, but without FC 65 (older firmware): serial unknown

    @property
    def duplicate(self) -> bool:
        return len(self.serials) > 1

    def as_dict(self) -> dict[str, Any]:
        return {
            "baud": self.baud,
            "parity": self.parity,
            "address": self.address,
            "serials": [s.hex() for s in self.serials],
            "duplicate": self.duplicate,
            "legacy": self.legacy,
        }


def survey(
    port: str,
    settings: Iterable[tuple[int, str]],
    addresses: Iterable[int],
    timeout: float,
    progress: Callable[[str], None] | None = None,
) -> list[AddressFinding]:
    """Every address that answers, per serial setting, with the serials found there."""
    found: list[AddressFinding] = []
    addrs = list(addresses)
    for baud, parity in settings:
        if progress is not None:
            progress(f"{baud} Bd 8{parity}{2 if parity == 'N' else 1}")
        with BeaconClient(port, baud=baud, parity=parity, timeout=timeout, retries=0) as c:
            for a in addrs:
                answer = serial_ops.scan(c, a)
                if answer.kind == "none":
                    continue
                f = AddressFinding(baud, parity, a)
                if answer.kind == "one" and answer.exception is None:
                    f.serials = [answer.pdu[2:10]]
                elif answer.kind == "one":
                    f.legacy = True
                else:
                    f.serials = serial_ops.find_serials(c, a)
                found.append(f)
    return found


@dataclass
class Move:
    serial: bytes
    old: int
    new: int

    def as_dict(self) -> dict[str, Any]:
        return {"serial": self.serial.hex(), "from": self.old, "to": self.new}


def plan_moves(findings: list[AddressFinding], free_from: int = 1) -> list[Move]:
    """Keep the lowest serial at each shared address; give the others the lowest unused addresses
    (at or above ``free_from``)."""
    used = {f.address for f in findings}
    moves: list[Move] = []
    candidates = (a for a in range(max(1, free_from), 248) if a not in used)
    for f in sorted(findings, key=lambda f: f.address):
        for serial in f.serials[1:]:
            new = next(candidates, None)
            if new is None:
                raise DeviceError("no free Modbus address left for the duplicate beacons")
            moves.append(Move(serial, f.address, new))
    return moves


def recover(
    client: BeaconClient, findings: list[AddressFinding], site_key: bytes | None, free_from: int = 1
) -> list[Move]:
    """Resolve every duplicate address in ``findings`` (one serial setting: the client's)."""
    moves = plan_moves(findings, free_from)
    for m in moves:
        serial_ops.set_address(client, m.old, m.serial, m.new, site_key)
    for f in findings:  # each beacon alone at its address now
        if f.serials:
            left = serial_ops.find_serials(client, f.address)
            if left != f.serials[:1]:
                raise DeviceError(
                    f"address {f.address}: still answered by {[s.hex() for s in left]} after "
                    "recover"
                )
    for m in moves:
        if serial_ops.find_serials(client, m.new) != [m.serial]:
            raise DeviceError(f"beacon {m.serial.hex()} does not answer alone at address {m.new}")
    return moves
