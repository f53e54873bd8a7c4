"""A small in-process Modbus RTU beacon on a pty, for client unit tests that need no firmware build.

It follows the register map of ``ringdot.registers``: holding registers staged/live/saved, the
unlock key and its re-lock after ``save``, FC 03/04/06/16/43-14, exceptions 02 (address) / 03
(range) / 04 (locked, with ``last_error``). It is a test double, not a reference: the system tests
run the real simulators.
"""

from __future__ import annotations

import os
import select
import struct
import threading
import tty

from ringdot import registers as regmap
from support.modbus_frames import crc16


class FakeBeacon:
    """One or more beacons (consecutive addresses) answering on the slave side of a pty."""

    def __init__(self, addresses: tuple[int, ...] = (1,)) -> None:
        self.master, slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave
        self.saved: dict[int, dict[str, int]] = {}
        self.staged: dict[int, dict[str, int]] = {}
        self.live: dict[int, dict[str, int]] = {}
        self.unlocked: dict[int, bool] = {}
        self.last_error: dict[int, int] = {}
        self.fail_after_writes: int | None = None  # stop answering after this many accepted writes
        self.writes = 0
        self.layout = regmap.LAYOUT_VERSION
        for a in addresses:
            d = {n: r.default for n, r in regmap.HOLDING.items() if r.persisted}
            d["modbus_address"] = a
            self.saved[a] = dict(d)
            self.staged[a] = dict(d)
            self.live[a] = dict(d)
            self.unlocked[a] = False
            self.last_error[a] = 0
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=1)
        os.close(self.master)
        os.close(self._slave)

    # -------------------------------------------------------------------------------- frame
    # handling

    def _run(self) -> None:
        buf = b""
        while not self._stop:
            r, _, _ = select.select([self.master], [], [], 0.005)
            if r:
                try:
                    buf += os.read(self.master, 512)
                except OSError:
                    return
                continue
            if buf:  # silence: end of frame
                frame, buf = buf, b""
                if len(frame) >= 4 and crc16(frame[:-2]) == struct.unpack("<H", frame[-2:])[0]:
                    reply = self._handle(frame[:-2])
                    if reply is not None:
                        os.write(self.master, reply + struct.pack("<H", crc16(reply)))

    def _exc(self, addr: int, fc: int, code: int) -> bytes:
        return bytes([addr, fc | 0x80, code])

    def _find(self, table: str, address: int) -> regmap.Register | None:
        for r in regmap.REGISTERS.values():
            if r.table == table and r.address <= address < r.address + r.count:
                return r
        return None

    def _read_word(self, a: int, table: str, address: int) -> int | None:
        r = self._find(table, address)
        if r is None:
            return None
        if table == "holding":
            if r.persisted:
                v = self.staged[a][r.name]
            elif r.name == "unlock":
                v = int(self.unlocked[a])
            elif r.name == "identify_seconds":
                v = 10
            else:
                v = 0
        else:
            v = {
                "fw_version": regmap.FW_VERSION,
                "config_layout_version": self.layout,
                "status": int(self.unlocked[a]) | (2 if self.staged[a] != self.live[a] else 0),
                "last_error": self.last_error[a],
            }.get(r.name, 0)
        return r.to_words(v)[address - r.address]

    def _handle(self, pdu: bytes) -> bytes | None:
        a, fc = pdu[0], pdu[1]
        if a not in self.saved:
            return None
        if self.fail_after_writes is not None and self.writes >= self.fail_after_writes:
            return None
        if fc in (3, 4):
            start, count = struct.unpack(">HH", pdu[2:6])
            words = [
                self._read_word(a, "holding" if fc == 3 else "input", start + i)
                for i in range(count)
            ]
            if any(w is None for w in words):
                return self._exc(a, fc, 2)
            return bytes([a, fc, 2 * count]) + b"".join(struct.pack(">H", w) for w in words)
        if fc in (6, 16):
            if fc == 6:
                start, value = struct.unpack(">HH", pdu[2:6])
                values = [value]
            else:
                start, count = struct.unpack(">HH", pdu[2:6])
                values = list(struct.unpack(f">{count}H", pdu[7 : 7 + 2 * count]))
            r = self._find("holding", start)
            if r is None or r.address != start or len(values) != r.count:
                return self._exc(a, fc, 2)
            raw = r.from_words(values)
            code = self._write(a, r, raw)
            if code:
                return self._exc(a, fc, code)
            self.writes += 1
            return pdu[:6]
        if fc == 0x2B:
            objs = [
                b"ringdot",
                b"beacon",
                f"{regmap.FW_VERSION_MAJOR}.{regmap.FW_VERSION_MINOR}".encode(),
            ]
            body = bytes([a, 0x2B, 0x0E, pdu[3], 0x01, 0x00, 0x00, len(objs)])
            for i, o in enumerate(objs):
                body += bytes([i, len(o)]) + o
            return body
        return self._exc(a, fc, 1)

    def _write(self, a: int, r: regmap.Register, raw: int) -> int:
        if r.name == "unlock":
            if raw == regmap.UNLOCK_KEY:
                self.unlocked[a] = True
            elif raw == 0:
                self.unlocked[a] = False
            else:
                self.last_error[a] = regmap.ENUMS["error"]["bad_key"]
                return 3
            return 0
        if r.name == "command":
            cmd = {v: k for k, v in regmap.COMMANDS.items()}.get(raw)
            if cmd is None:
                return 3
            if cmd != "identify" and not self.unlocked[a]:
                self.last_error[a] = regmap.ENUMS["error"]["locked"]
                return 4
            if cmd == "apply":
                self.live[a] = dict(self.staged[a])
            elif cmd == "save":
                self.saved[a] = dict(self.staged[a])
                self.unlocked[a] = False
            elif cmd == "reboot":
                self.staged[a] = dict(self.saved[a])
                self.live[a] = dict(self.saved[a])
                self.unlocked[a] = False
            return 0
        if not r.accepts(raw):
            self.last_error[a] = regmap.ENUMS["error"]["range"]
            return 3
        if r.unlock and not self.unlocked[a]:
            self.last_error[a] = regmap.ENUMS["error"]["locked"]
            return 4
        if r.persisted:
            self.staged[a][r.name] = raw
        return 0
