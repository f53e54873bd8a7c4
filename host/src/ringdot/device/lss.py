"""LSS master (CiA 305) for the CAN beacons: find the ones without a node-ID, give node-IDs, and
untangle node-IDs that several beacons share.

The LSS address of a beacon is its identity object 0x1018: vendor, product, revision (known from
:mod:`ringdot.canopen_objects`) and the low 32 bits of its serial. Fastscan therefore confirms the
three known parts in one step each and scans only the serial (33 steps; an answer is awaited only
where a 0 bit is tried), and a beacon found stays in LSS configuration state, where it no longer
answers fastscan, until the scan of the whole bus is over: so a scan lists every unconfigured
beacon without changing any. Frames go through the ``canopen`` Network (COB-IDs 0x7E5/0x7E4).
"""

from __future__ import annotations

import queue
import struct
import time
from dataclasses import dataclass
from typing import Any

from ringdot import canopen_objects as co
from ringdot.errors import DeviceError

LSS_TX, LSS_RX = 0x7E5, 0x7E4
CS_SWITCH_GLOBAL, CS_CONFIGURE_NODE_ID, CS_STORE = 0x04, 0x11, 0x17
CS_SELECTIVE, CS_SELECTIVE_ANSWER = 0x40, 0x44
CS_FASTSCAN, CS_IDENTIFY_SLAVE = 0x51, 0x4F
CS_INQUIRE_NODE_ID = 0x5E
WAITING, CONFIGURATION = 0, 1
STORE_ERRORS = {1: "store not supported", 2: "EEPROM failed"}


@dataclass(frozen=True, order=True)
class LssAddress:
    vendor: int
    product: int
    revision: int
    serial: int  # the low 32 bits of the beacon serial

    def as_dict(self) -> dict[str, str]:
        return {
            "vendor": f"0x{self.vendor:08X}",
            "product": f"0x{self.product:08X}",
            "revision": f"0x{self.revision:08X}",
            "serial": f"{self.serial:08x}",
        }


KNOWN = (co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION)
FASTSCAN_ATTEMPTS = 3  # scans started over after an unconfirmed part
PROBES = 2  # "is anyone unconfigured?" asked twice: a late answer must not end the scan early


class LssMaster:
    """LSS requests over ``network`` (a connected canopen.Network); ``timeout`` per answer."""

    def __init__(self, network: Any, timeout: float = 0.1) -> None:
        self.network = network
        self.timeout = timeout
        self.answers: queue.Queue[bytes] = queue.Queue()
        network.subscribe(LSS_RX, self._on_answer)

    def _on_answer(self, can_id: int, data: bytearray, timestamp: float) -> None:
        self.answers.put(bytes(data))

    def close(self) -> None:
        self.network.unsubscribe(LSS_RX, self._on_answer)

    def request(self, data: bytes, answer: int | None) -> bytes | None:
        """Send one request (8 bytes); wait for an answer with command specifier ``answer``."""
        while not self.answers.empty():
            self.answers.get_nowait()
        self.network.send_message(LSS_TX, data.ljust(8, b"\0"))
        if answer is None:
            return None
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                got = self.answers.get(timeout=left)
            except queue.Empty:
                return None
            if got[0] == answer:
                return got

    def switch_global(self, state: int) -> None:
        self.request(bytes([CS_SWITCH_GLOBAL, state]), None)

    def switch_selective(self, address: LssAddress) -> bool:
        parts = (address.vendor, address.product, address.revision, address.serial)
        for i, v in enumerate(parts):
            want = CS_SELECTIVE_ANSWER if i == 3 else None
            got = self.request(struct.pack("<BI", CS_SELECTIVE + i, v), want)
        return got is not None

    def configure_node_id(self, node_id: int) -> None:
        got = self.request(bytes([CS_CONFIGURE_NODE_ID, node_id]), CS_CONFIGURE_NODE_ID)
        if got is None:
            raise DeviceError(f"LSS: no answer to configure node-ID {node_id}")
        if got[1]:
            raise DeviceError(f"LSS: node-ID {node_id} refused (error {got[1]})")

    def store(self) -> None:
        got = self.request(bytes([CS_STORE]), CS_STORE)
        if got is None:
            raise DeviceError("LSS: no answer to store configuration")
        if got[1] == 0xFF and got[2] == 1:
            raise DeviceError(
                "LSS: store refused: the beacon has its own key and no unlock session is open"
            )
        if got[1]:
            raise DeviceError(f"LSS: store failed ({STORE_ERRORS.get(got[1], got[1])})")

    def inquire_node_id(self) -> int | None:
        got = self.request(bytes([CS_INQUIRE_NODE_ID]), CS_INQUIRE_NODE_ID)
        return None if got is None else got[1]

    def _fastscan_step(self, value: int, bit: int, sub: int, nxt: int) -> bool:
        msg = struct.pack("<BIBBB", CS_FASTSCAN, value, bit, sub, nxt)
        return self.request(msg, CS_IDENTIFY_SLAVE) is not None

    def fastscan(self) -> LssAddress | None:
        """The unconfigured beacon with the lowest LSS address, now in configuration state; None
        when no unconfigured beacon is in waiting state. An answer later than ``timeout`` reads as
        a wrong bit, which the confirmation step of that part catches: the scan then starts over
        (the first step resets every beacon's scan), up to FASTSCAN_ATTEMPTS times."""
        for _ in range(FASTSCAN_ATTEMPTS):
            if not any(self._fastscan_step(0, 0x80, 0, 0) for _ in range(PROBES)):
                return None
            found = self._scan_parts()
            if found is not None:
                return found
            time.sleep(self.timeout)  # late answers arrive now, not in the next scan
        raise DeviceError("LSS fastscan: the answers changed during the scan (a beacon was reset?)")

    def _scan_parts(self) -> LssAddress | None:
        """The four parts of the LSS address after the reset step; None if one is not confirmed."""
        parts = []
        for sub in range(4):
            nxt = (sub + 1) & 3
            if sub < 3 and self._fastscan_step(KNOWN[sub], 0, sub, nxt):
                parts.append(KNOWN[sub])
                continue
            value = 0
            for bit in range(31, -1, -1):
                if not self._fastscan_step(value, bit, sub, sub):
                    value |= 1 << bit
            if not self._fastscan_step(value, 0, sub, nxt):
                return None
            parts.append(value)
        return LssAddress(*parts)

    def scan_unconfigured(self) -> list[LssAddress]:
        """Every unconfigured beacon (node-ID 0xFF), ascending; none is changed."""
        found = []
        try:
            while (a := self.fastscan()) is not None:
                found.append(a)
                if len(found) > 127:
                    raise DeviceError("LSS fastscan: more than 127 answers, the bus is confused")
        finally:
            self.switch_global(WAITING)
        return found

    def assign(self, node_ids: list[int]) -> list[tuple[LssAddress, int]]:
        """Give unconfigured beacons the node-IDs ``node_ids`` in turn (lowest LSS address first),
        stored; each boots with its node-ID when it is switched back to waiting. Stops when the
        IDs or the beacons run out."""
        done: list[tuple[LssAddress, int]] = []
        for nid in node_ids:
            a = self.fastscan()
            if a is None:
                break
            try:
                self.configure_node_id(nid)
                self.store()
            finally:
                self.switch_global(WAITING)
            done.append((a, nid))
        return done


def present_nodes(network: Any, listen_s: float) -> set[int]:
    """Node-IDs whose heartbeat or boot-up is heard within ``listen_s`` (heartbeat default 1 s)."""
    seen: set[int] = set()

    def on_heartbeat(can_id: int, data: bytearray, timestamp: float) -> None:
        seen.add(can_id - 0x700)

    ids = range(0x701, 0x780)
    for cob in ids:
        network.subscribe(cob, on_heartbeat)
    try:
        time.sleep(listen_s)
    finally:
        for cob in ids:
            network.unsubscribe(cob, on_heartbeat)
    return seen


def identity_serials(network: Any, node_id: int, timeout: float) -> set[int]:
    """LSS serials (0x1018 sub 4) of every beacon answering at ``node_id``: two or more means the
    node-ID is shared (each beacon answers the one request)."""
    answers: list[bytes] = []

    def on_answer(can_id: int, data: bytearray, timestamp: float) -> None:
        answers.append(bytes(data))

    network.subscribe(0x580 + node_id, on_answer)
    try:
        network.send_message(0x600 + node_id, bytes([0x40, 0x18, 0x10, 4, 0, 0, 0, 0]))
        time.sleep(timeout)
    finally:
        network.unsubscribe(0x580 + node_id, on_answer)
    return {
        struct.unpack_from("<I", a, 4)[0]
        for a in answers
        if a[0] & 0xE3 == 0x43 and a[1:4] == bytes([0x18, 0x10, 4])
    }
