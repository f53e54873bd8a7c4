"""FC 65: the beacon operations addressed by serial number (SPEC §8.7), on a BeaconClient's port.

Several beacons may share one Modbus address (a site reset to address 1, a wrong ``set``); a normal
request to that address then gets several overlapping answers. An FC 65 request names a serial (or,
for SCAN, a serial prefix) and only matching beacons answer, so the host can:

* find every serial behind one address (:func:`find_serials`, a binary search over the prefix like
  CANopen's LSS fastscan): no answer = no such beacon, one clean answer = exactly one, anything else
  (overlapping or back-to-back frames, a bad CRC) = more than one, split the prefix;
* unlock, move to another address or give a key to exactly that beacon, each with a one-time tag.

Raw frames are written to the serial port of the pymodbus client and the answer is read until the
line is silent: pymodbus would take the first of several answers for the only one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ringdot.device import credentials
from ringdot.device.modbus_rtu import EXCEPTION_NAMES, crc_ok, frame
from ringdot.errors import DeviceError

if TYPE_CHECKING:
    from ringdot.device.modbus_client import BeaconClient

FC = 0x41
SCAN, UNLOCK, SET_ADDRESS, SET_KEY = 1, 2, 3, 4
SILENCE_S = 0.03  # the answer is complete after this much silence
MAX_BITS = 64


@dataclass(frozen=True)
class Answer:
    """What came back: nothing, exactly one well-formed frame, or a collision."""

    kind: str  # "none" | "one" | "many"
    pdu: bytes = b""  # the one frame's PDU (function code first), without address and CRC

    @property
    def exception(self) -> int | None:
        return self.pdu[1] if self.kind == "one" and self.pdu[0] & 0x80 else None


@dataclass(frozen=True)
class ScanResult:
    serial: bytes
    nonce: bytes
    key_set: bool
    locked_out: bool


def _split(data: bytes, address: int) -> Answer:
    if not data:
        return Answer("none")
    if len(data) >= 5 and data[0] == address and crc_ok(data):
        pdu = data[1:-2]
        expected = {SCAN: 19, UNLOCK: 10, SET_ADDRESS: 11, SET_KEY: 10}
        if pdu[0] == FC | 0x80 and len(pdu) == 2:
            return Answer("one", pdu)
        if pdu[0] == FC and len(pdu) >= 2 and expected.get(pdu[1]) == len(pdu):
            return Answer("one", pdu)
    return Answer("many")  # overlapping or several frames: more than one beacon answered


def exchange(client: BeaconClient, address: int, pdu: bytes) -> Answer:
    """Send one FC 65 request to ``address``; collect everything until the line is silent."""
    if client._client is None:
        client.open()
    port = client._client.socket
    if port is None:
        raise DeviceError(f"{client.port}: the port is not open")
    try:
        port.reset_input_buffer()
        port.write(frame(address, pdu))
        port.flush()
        data = b""
        deadline = time.monotonic() + client.timeout
        last = None
        while True:
            port.timeout = 0.005
            chunk = port.read(256)
            now = time.monotonic()
            if chunk:
                data += chunk
                last = now
            elif last is not None and now - last >= SILENCE_S:
                break
            elif last is None and now >= deadline:
                break
    except OSError as exc:
        raise DeviceError(f"{client.port}: I/O error during FC 65 ({exc}; port gone?)") from None
    return _split(data, address)


def _check(client: BeaconClient, answer: Answer, what: str) -> bytes:
    if answer.kind == "none":
        raise DeviceError(f"{client.port}: no answer from the beacon while {what}")
    if answer.kind == "many":
        raise DeviceError(f"{client.port}: several beacons answered while {what}")
    if answer.exception is not None:
        code = answer.exception
        reason = {
            3: "wrong key or value",
            6: "locked out after wrong answers (or rate-limited); wait and retry",
            1: "firmware without FC 65",
        }.get(code, EXCEPTION_NAMES.get(code, "?"))
        raise DeviceError(f"{client.port}: {what}: exception {code:02d} ({reason})")
    return answer.pdu


def scan(client: BeaconClient, address: int, bits: int = 0, prefix: bytes = bytes(8)) -> Answer:
    """SCAN: beacons at ``address`` whose serial starts with the first ``bits`` bits of prefix."""
    return exchange(client, address, bytes([FC, SCAN, bits]) + bytes(prefix))


def scan_one(client: BeaconClient, address: int, serial: bytes) -> ScanResult:
    """The nonce and flags of the beacon with ``serial`` at ``address``."""
    pdu = _check(
        client, scan(client, address, MAX_BITS, serial), f"asking {serial.hex()} for a nonce"
    )
    return ScanResult(pdu[2:10], pdu[10:18], bool(pdu[18] & 1), bool(pdu[18] & 2))


def find_serials(client: BeaconClient, address: int) -> list[bytes]:
    """Every serial answering at ``address``: split the prefix wherever answers collide."""
    found: list[bytes] = []
    todo = [(0, 0)]
    while todo:
        bits, value = todo.pop()
        prefix = value.to_bytes(8, "big")
        a = scan(client, address, bits, prefix)
        if a.kind == "none":
            continue
        if a.kind == "one" and a.exception is None:
            found.append(a.pdu[2:10])
            continue
        if a.kind == "one":  # firmware without FC 65 answers 01: it cannot be told apart
            raise DeviceError(
                f"beacon {address}: exception {a.exception:02d} to FC 65 (firmware without serial "
                "addressing?)"
            )
        if bits == MAX_BITS:
            raise DeviceError(f"address {address}: several beacons share serial {prefix.hex()}")
        todo.append((bits + 1, value | (1 << (63 - bits))))
        todo.append((bits + 1, value))
    return sorted(found)


def key_for(site_key: bytes | None, serial: bytes, key_set: bool) -> bytes:
    """The key this beacon checks tags with: its own (from the site key) or the factory key."""
    if not key_set:
        return credentials.factory_key(serial)
    if site_key is None:
        raise DeviceError(
            f"beacon {serial.hex()} has a key: give the site key (--site-key-file or "
            f"${credentials.SITE_KEY_ENV})"
        )
    return credentials.beacon_key(site_key, serial)


def unlock(client: BeaconClient, address: int, serial: bytes, site_key: bytes | None) -> None:
    s = scan_one(client, address, serial)
    key = key_for(site_key, serial, s.key_set)
    t = credentials.tag(key, UNLOCK, serial, s.nonce)
    _check(client, exchange(client, address, bytes([FC, UNLOCK]) + serial + t), "unlocking")


def set_address(
    client: BeaconClient, address: int, serial: bytes, new: int, site_key: bytes | None
) -> None:
    """Move the beacon with ``serial`` from ``address`` to ``new`` (saved, effective at once)."""
    s = scan_one(client, address, serial)
    key = key_for(site_key, serial, s.key_set)
    t = credentials.tag(key, SET_ADDRESS, serial, s.nonce, bytes([new]))
    pdu = bytes([FC, SET_ADDRESS]) + serial + bytes([new]) + t
    _check(client, exchange(client, address, pdu), f"moving {serial.hex()} to address {new}")


def set_key(
    client: BeaconClient,
    address: int,
    serial: bytes,
    site_key: bytes | None,
    new_site_key: bytes | None = None,
) -> None:
    """Give the beacon its key derived from ``new_site_key`` (default: ``site_key``), sent encrypted
    under its current key: the factory key, or the one derived from ``site_key`` (key rotation)."""
    s = scan_one(client, address, serial)
    current = key_for(site_key, serial, s.key_set)
    target = new_site_key if new_site_key is not None else site_key
    if target is None:
        raise DeviceError("setting a beacon key needs a site key")
    new = credentials.beacon_key(target, serial)
    enc = credentials.encrypt_key(current, serial, s.nonce, new)
    t = credentials.tag(current, SET_KEY, serial, s.nonce, enc)
    pdu = bytes([FC, SET_KEY]) + serial + enc + t
    _check(client, exchange(client, address, pdu), f"setting the key of {serial.hex()}")
