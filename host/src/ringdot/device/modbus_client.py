"""Modbus RTU client for ringdot beacons (pymodbus ≥ 3.10 serial client, ``device_id=`` API).

Every register access goes by name through the generated map :mod:`ringdot.registers`. The client

* fails fast: a short timeout and few retries, so an address without a beacon costs under
  0.5 s;
* unlocks by itself: before a write to a commissioning register it starts an unlock session (the
  factory unlock value, or a challenge-response under the beacon's key from the site key, SPEC §8.7)
  and tracks what it staged in it; the beacon drops staged values when a session ends, so a lapsed
  session is an error when it had staged values, and else it unlocks again and retries once;
* verifies every write by reading the register back;
* turns every failure into a one-line :class:`~ringdot.errors.DeviceError`: port missing/busy, no
  answer, and Modbus exceptions 01–04 with the register name and, where the beacon says more, its
  ``last_error``.
"""

from __future__ import annotations

import logging
import os
import termios
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import serial

from ringdot import registers as regmap
from ringdot.device import serial_ops
from ringdot.device.modbus_rtu import EXCEPTION_NAMES, frame
from ringdot.device.register_values import (
    Register,
    contiguous_blocks,
    format_value,
    parse_value,
    register,
)
from ringdot.device.transport import BeaconTransport
from ringdot.errors import DeviceError, DeviceTimeout, RingdotError

#: what a beacon exception usually means for the user, by code
EXCEPTION_HINTS = {
    1: "the beacon does not support this request",
    2: "the register does not exist on this firmware (version mismatch?)",
    3: "value out of range or wrong register count",
    4: "the beacon refused the request",
    6: "the beacon is busy: locked out or rate-limited",
}
PARITY = {"N": "N", "E": "E", "O": "O", "none": "N", "even": "E", "odd": "O"}
DEFAULT_TIMEOUT_S = 0.2  # x (retries + 1) = 0.4 s for an address without a beacon
DEFAULT_RETRIES = 1


@dataclass
class _Session:
    """This client's unlock session at one address: when it last wrote, what it staged."""

    last_write: float
    staged: set[str] = field(default_factory=set)


@dataclass(frozen=True)
class DeviceInfo:
    """What ``ringdot beacon info`` shows: identification objects and version registers."""

    address: int
    vendor: str | None
    product: str | None
    revision: str | None
    objects: dict[int, str]
    fw_version: int | None
    config_layout_version: int | None

    @property
    def fw_version_text(self) -> str | None:
        if self.fw_version is None:
            return None
        return f"{self.fw_version >> 8}.{self.fw_version & 0xFF}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "address": self.address,
            "vendor": self.vendor,
            "product": self.product,
            "revision": self.revision,
            "objects": {str(k): v for k, v in self.objects.items()},
            "fw_version": self.fw_version_text,
            "fw_version_raw": self.fw_version,
            "config_layout_version": self.config_layout_version,
            "host_layout_version": regmap.LAYOUT_VERSION,
        }


class BeaconClient(BeaconTransport):
    """A connection to the beacon(s) on one serial port; ``address`` selects the beacon."""

    def __init__(
        self,
        port: str,
        baud: int = 19200,
        parity: str = "E",
        address: int = 1,
        timeout: float = DEFAULT_TIMEOUT_S,
        retries: int = DEFAULT_RETRIES,
        site_key: bytes | None = None,
    ) -> None:
        if parity not in PARITY:
            raise RingdotError(f"parity: expected N, E or O, got {parity!r}")
        if not 1 <= address <= 247:
            raise RingdotError(f"address: expected 1..247, got {address}")
        self.port = port
        self.baud = int(baud)
        self.parity = PARITY[parity]
        self.address = address
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.site_key = site_key
        self._client: Any = None
        self._session: dict[int, _Session] = {}
        self._compatible: set[int] = set()

    # ------------------------------------------------------------------------------------------
    # connection

    def open(self) -> BeaconClient:
        """Open the serial port; a missing, busy or unusable port is a DeviceError."""
        if self._client is not None:
            return self
        if not self.port.startswith(("socket://", "rfc2217://", "loop://")) and not os.path.exists(
            self.port
        ):
            raise DeviceError(
                f"{self.port}: no such serial port (is the RS-485 adapter plugged in?)"
            )
        _quiet_pymodbus()
        from pymodbus.client import ModbusSerialClient

        parity = self.parity
        if parity != "N" and _is_pty(self.port):
            # a pseudo-terminal (simulator) carries bytes, not characters: Linux refuses PARENB on
            # it, and
            # parity has no meaning there, so talk 8N1 framing to it
            parity = "N"
        client = ModbusSerialClient(
            self.port,
            baudrate=self.baud,
            parity=parity,
            stopbits=2 if self.parity == "N" else 1,
            bytesize=8,
            timeout=self.timeout,
            retries=self.retries,
            reconnect_delay=0,
        )
        if not client.connect():
            raise DeviceError(
                f"{self.port}: cannot open serial port ({_open_error(self.port, parity)})"
            )
        self._client = client
        return self

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            finally:
                self._client = None

    def __enter__(self) -> BeaconClient:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------------------------
    # raw access

    def _call(self, what: str, fn: str, *args: Any, reg: Register | None = None, **kw: Any) -> Any:
        """Run one pymodbus request; any failure becomes a DeviceError saying what was tried."""
        from pymodbus.exceptions import ConnectionException, ModbusException

        if self._client is None:
            self.open()
        sock = getattr(self._client, "socket", None)
        try:
            if sock is not None:
                # a late answer to an earlier request must not be taken for this one
                sock.reset_input_buffer()
            resp = getattr(self._client, fn)(*args, device_id=self.address, **kw)
        except ConnectionException as exc:
            raise DeviceError(f"{self.port}: connection lost while {what} ({exc})") from None
        except ModbusException as exc:
            text = str(exc)
            if "No response" in text or "no response" in text.lower():
                raise BeaconTimeout(
                    f"{self.port}: no answer from beacon {self.address} while {what} "
                    f"({self.retries + 1} tries x {self.timeout:g} s; check address, "
                    f"{self.baud} Bd 8{self.parity}{2 if self.parity == 'N' else 1}, wiring, power)"
                ) from None
            raise DeviceError(f"{self.port}: beacon {self.address}: {what}: {text}") from None
        except (OSError, termios.error, serial.SerialException) as exc:
            # the adapter was unplugged or the simulator died: the pty's other side is gone
            text = getattr(exc, "strerror", None) or (exc.args[-1] if exc.args else exc)
            raise DeviceError(f"{self.port}: I/O error while {what}: {text} (port gone?)") from None
        if resp is None:
            raise BeaconTimeout(f"{self.port}: no answer from beacon {self.address} while {what}")
        if resp.isError():
            code = getattr(resp, "exception_code", None)
            raise ModbusExceptionError(self, what, code, reg)
        return resp

    def _read_words(self, table: str, address: int, count: int, what: str) -> list[int]:
        fn = "read_holding_registers" if table == "holding" else "read_input_registers"
        resp = self._call(what, fn, address, count=count)
        words = list(resp.registers)
        if len(words) != count:
            raise DeviceError(
                f"beacon {self.address}: {what}: expected {count} registers, got {len(words)}"
            )
        return words

    def read_raw(self, name: str) -> int:
        """Raw value of one register (multi-register values combined, high word first)."""
        reg = register(name)
        if reg.access == "w":
            raise RingdotError(f"{name} is write-only")
        words = self._read_words(reg.table, reg.address, reg.count, f"reading {name}")
        return reg.from_words(words)

    def read(self, name: str) -> str | int:
        """Typed value of one register: the enum name for enums, else the number."""
        reg = register(name)
        return format_value(reg, self.read_raw(name))

    def read_many_raw(self, names: Iterable[str]) -> dict[str, int]:
        """Raw values of several registers, with one request per run of consecutive addresses."""
        regs = [register(n) for n in names]
        out: dict[str, int] = {}
        for table in ("holding", "input"):
            for block in contiguous_blocks(
                [r for r in regs if r.table == table and r.access != "w"]
            ):
                start = block[0].address
                count = block[-1].address + block[-1].count - start
                words = self._read_words(table, start, count, f"reading {block[0].name}..")
                for r in block:
                    off = r.address - start
                    out[r.name] = r.from_words(words[off : off + r.count])
        return out

    def read_all(self) -> dict[str, str | int]:
        """Every readable register, typed (enum names), holding then input registers."""
        names = [n for n, r in regmap.REGISTERS.items() if r.access != "w"]
        raw = self.read_many_raw(names)
        return {n: format_value(register(n), raw[n]) for n in names if n in raw}

    def probe(self) -> bool:
        """True if a beacon answers at the current address (one short read of fw_version)."""
        try:
            self.read_raw("fw_version")
        except BeaconTimeout:
            return False
        except ModbusExceptionError:
            return True  # something answered
        return True

    # ------------------------------------------------------------------------------------------
    # unlock sessions and writes

    def unlock(self) -> None:
        """Start an unlock session: the factory unlock value while the beacon has no key, else a
        challenge-response under its key (FC 65, from the site key). The beacon drops whatever was
        staged before, so every write after this belongs to this session."""
        status = self.read_raw("status")
        bits = regmap.ENUMS["status"]
        if status & bits["locked_out"]:
            raise DeviceError(
                f"beacon {self.address}: unlocking is locked out for "
                f"{self.read_raw('lockout_remaining')} s more after wrong answers (auth_failures "
                f"{self.read_raw('auth_failures')})"
            )
        if status & bits["key_set"]:
            serial_ops.unlock(self, self.address, self.serial(), self.site_key)
        else:
            reg = register("unlock")
            self._write_words(reg, [regmap.UNLOCK_KEY], "unlocking with the factory unlock value")
        self._session[self.address] = _Session(time.monotonic())

    def lock(self) -> None:
        """End the session; the beacon drops staged values not applied."""
        reg = register("unlock")
        self._write_words(reg, [0], "locking")
        self._session.pop(self.address, None)

    def serial(self) -> bytes:
        """The beacon's unique serial number (8 bytes)."""
        return self.read_raw("serial").to_bytes(8, "big")

    def set_beacon_key(self, site_key: bytes) -> None:
        """Give the beacon its key derived from ``site_key`` (FC 65 SET_KEY, SPEC §8.9)."""
        serial_ops.set_key(self, self.address, self.serial(), site_key)

    def staged_names(self) -> list[str]:
        """Registers this client staged in the current session at this address."""
        s = self._session.get(self.address)
        return sorted(s.staged) if s else []

    def check_compatible(self) -> None:
        """Refuse to write to a beacon whose persisted-config layout differs from the host's map.

        Addresses and meanings could differ between layouts. Checked once per address."""
        if self.address in self._compatible:
            return
        layout = self.read_raw("config_layout_version")
        if layout != regmap.LAYOUT_VERSION:
            raise DeviceError(
                f"beacon {self.address}: config layout {layout}, but this ringdot knows layout "
                f"{regmap.LAYOUT_VERSION}; update the firmware or ringdot before writing"
            )
        self._compatible.add(self.address)

    def _session_alive(self) -> bool:
        s = self._session.get(self.address)
        # the beacon ends the session UNLOCK_TIMEOUT_S after the last accepted write; keep a margin
        return s is not None and time.monotonic() - s.last_write < 0.8 * regmap.UNLOCK_TIMEOUT_S

    def _ensure_unlocked(self) -> None:
        if self._session_alive():
            return
        self._session_lost()
        self.unlock()

    def _session_lost(self) -> None:
        """The session ended (lapsed, or ended by someone else): values staged in it are gone."""
        s = self._session.pop(self.address, None)
        if s is not None and s.staged:
            raise DeviceError(
                f"beacon {self.address}: the unlock session ended, so the beacon discarded the "
                f"values staged in it ({', '.join(sorted(s.staged))}); nothing was saved, start "
                "again"
            )

    def _write_words(self, reg: Register, words: list[int], what: str) -> None:
        if reg.count == 1:
            self._call(what, "write_register", reg.address, words[0], reg=reg)
        else:
            self._call(what, "write_registers", reg.address, words, reg=reg)

    def _write_unlocked(self, reg: Register, words: list[int], what: str) -> None:
        """A write that needs the unlock: unlock first if needed; if the beacon says it is locked
        (its session lapsed behind our back) unlock and retry once, unless that lost values."""
        self._ensure_unlocked()
        try:
            self._write_words(reg, words, what)
        except ModbusExceptionError as exc:
            if exc.last_error != regmap.ENUMS["error"]["locked"]:
                raise
            self._session_lost()
            self.unlock()
            self._write_words(reg, words, what)
        self._session[self.address].last_write = time.monotonic()

    def write_raw(self, name: str, raw: int, verify: bool = True) -> None:
        """Write a raw count (range-checked first), unlocking as needed; verify by read-back."""
        reg = register(name)
        parse_value(reg, raw)  # range check with a readable message before anything is sent
        what = f"writing {name}={format_value(reg, raw)}"
        self.check_compatible()
        if reg.unlock:
            self._write_unlocked(reg, reg.to_words(raw), what)
            self._session[self.address].staged.add(name)
        else:
            self._write_words(reg, reg.to_words(raw), what)
        if verify and reg.access == "rw":
            back = self.read_raw(name)
            if back != raw:
                raise DeviceError(
                    f"beacon {self.address}: {name} reads back {format_value(reg, back)} after "
                    "writing "
                    f"{format_value(reg, raw)}"
                )

    def write(self, name: str, value: str | int, verify: bool = True) -> int:
        """Write a user value (number, enum name or quantity with unit); returns the raw count."""
        reg = register(name)
        raw = parse_value(reg, value)
        self.write_raw(name, raw, verify=verify)
        return raw

    def command(self, name: str) -> None:
        """Write ``command`` = apply | save | reboot | factory_reset | factory_reset_all | revert |
        identify (identify needs no unlock: unlocked, it is not rate-limited)."""
        reg = register("command")
        assert reg.enum is not None
        if name not in reg.enum:
            raise RingdotError(f"command: expected one of {', '.join(reg.enum)}, got {name!r}")
        self.check_compatible()
        what = f"command {name}"
        if name == "identify":
            self._write_words(reg, [reg.enum[name]], what)
            return
        if name == "save":
            self._check_nothing_foreign_staged()
        self._write_unlocked(reg, [reg.enum[name]], what)
        if name in ("apply", "revert"):
            self._session[self.address].staged.clear()  # applied or dropped: nothing staged now
        if name in ("save", "reboot", "factory_reset", "factory_reset_all"):
            self._session.pop(self.address, None)  # the beacon ends the session after these

    def _check_nothing_foreign_staged(self) -> None:
        """Before a save: if the beacon has staged values that differ from live, they must be ours
        (the beacon drops other sessions' values, this guards older firmware too)."""
        status = self.read_raw("status")
        if status & regmap.ENUMS["status"]["staged_dirty"] and not self.staged_names():
            raise DeviceError(
                f"beacon {self.address}: staged values differ from live but this client staged "
                "none; refusing to save someone else's values (run `revert` or reboot)"
            )

    def reboot(self) -> None:
        """Restart the beacon; it boots into its saved configuration."""
        try:
            self.command("reboot")
        except BeaconTimeout:
            pass  # a beacon may restart before its answer is out

    def identify(self, seconds: int = 10) -> None:
        """Blink the identify pattern for ``seconds`` (≤ 60). A locked beacon starts one identify
        per 10 minutes; when that refuses, unlock (factory state or with the site key) and retry."""
        self.write("identify_seconds", int(seconds))
        try:
            self.command("identify")
        except ModbusExceptionError as exc:
            if exc.last_error != regmap.ENUMS["error"]["rate_limited"]:
                raise
            self._ensure_unlocked()
            self.command("identify")

    def restart_communications(self) -> None:
        """FC 08 / 0x01: leave listen-only mode (a beacon there answers nothing, so no answer is
        expected), then check that it answers again."""
        if self._client is None:
            self.open()
        port = self._client.socket
        port.reset_input_buffer()
        port.write(frame(self.address, bytes([0x08, 0x00, 0x01, 0x00, 0x00])))
        port.flush()
        time.sleep(max(0.05, self.timeout / 2))
        port.reset_input_buffer()  # the echo of a beacon that was not listen-only
        if not self.probe():
            raise BeaconTimeout(f"{self.port}: beacon {self.address} still does not answer")

    # ------------------------------------------------------------------------------------------
    # info

    def device_info(self) -> DeviceInfo:
        """FC 43/14 identification objects (basic + regular) and the version input registers."""
        objects: dict[int, str] = {}
        for read_code in (1, 2):
            try:
                resp = self._call(
                    "reading device identification", "read_device_information", read_code=read_code
                )
            except ModbusExceptionError:
                if read_code == 1:
                    raise
                break
            for oid, data in resp.information.items():
                parts = data if isinstance(data, list) else [data]
                objects[int(oid)] = b"".join(parts).decode("ascii", "replace")
        versions = self.read_many_raw(["fw_version", "config_layout_version"])
        return DeviceInfo(
            address=self.address,
            vendor=objects.get(0),
            product=objects.get(1),
            revision=objects.get(2),
            objects=objects,
            fw_version=versions.get("fw_version"),
            config_layout_version=versions.get("config_layout_version"),
        )

    def last_error(self) -> int | None:
        """The beacon's ``last_error`` input register, or None if it cannot be read."""
        try:
            return self.read_raw("last_error")
        except RingdotError:
            return None


class BeaconTimeout(DeviceTimeout):
    """No answer from the addressed beacon."""


class ModbusExceptionError(DeviceError):
    """The beacon answered with a Modbus exception; the message names register and reason."""

    def __init__(
        self, client: BeaconClient, what: str, code: int | None, reg: Register | None
    ) -> None:
        self.code = code
        self.register = reg
        self.last_error: int | None = None
        name = EXCEPTION_NAMES.get(code or 0, "unknown exception")
        hint = EXCEPTION_HINTS.get(code or 0, "")
        detail = ""
        if reg is not None or code in (3, 4):
            self.last_error = client.last_error() if what != "reading last_error" else None
            detail = _last_error_text(self.last_error)
        if code == 3 and reg is not None and reg.min is not None:
            from ringdot.device.register_values import describe_range

            hint = f"accepted: {describe_range(reg)}"
        msg = (
            f"beacon {client.address}: {what}: exception {code:02d} {name}"
            if code is not None
            else (f"beacon {client.address}: {what}: error response")
        )
        if detail:
            msg += f" ({detail})"
        elif hint:
            msg += f" ({hint})"
        super().__init__(msg)


# Why the beacon's rd_program_check refused a configuration (enum program_error of registers.yaml).
_PROGRAM_ERROR_TEXT = {
    "coding": "unknown coding",
    "bits": "id_bits outside 1..16",
    "id": "beacon_id does not fit in id_bits",
    "header": "unknown RUPSOOK header",
    "short_header": "the short header needs an ID whose least significant bit is 1",
    "lookup_id": "the Lookup header 1110 appears elsewhere in this ID's cyclic packet",
    "keys": "led_keys not allowed for this coding",
    "period_small": "symbol_period gives symbols or chips shorter than this beacon can make",
    "period_large": "symbol_period makes the packet too long",
    "carrier": "carrier_n is 0",
    "hf": "hf_half_period is below this beacon's limit or too long for the symbol period",
}


def _program_error_text(code: int) -> str:
    name = {v: k for k, v in regmap.ENUMS["program_error"].items()}.get(code)
    return _PROGRAM_ERROR_TEXT.get(name or "", f"program check {code}")


def _last_error_text(value: int | None) -> str:
    if not value:
        return ""
    names = {v: k for k, v in regmap.ENUMS["error"].items()}
    program = regmap.ENUMS["error"]["program"]
    if value >= program:
        return f"last_error {value}: not a legal program: {_program_error_text(value - program)}"
    text = {
        "range": "value out of range",
        "locked": "commissioning registers are locked; unlock first",
        "bad_key": "wrong unlock key or challenge response",
        "partial_write": "a multi-register value must be written whole",
        "bad_command": "unknown command",
        "eeprom": "EEPROM verify failed",
        "locked_out": "unlocking is locked out after wrong answers; wait (lockout_remaining)",
        "rate_limited": "rate limited (saves: one per 30 s after a burst of 8; identify: one per "
        "10 min while locked)",
    }.get(names.get(value, ""), "")
    return f"last_error {value} {names.get(value, '?')}" + (f": {text}" if text else "")


def _is_pty(port: str) -> bool:
    """True for a Unix98 pseudo-terminal slave (/dev/pts/N, major numbers 136-143)."""
    try:
        st = os.stat(port)
    except OSError:
        return False
    return port.startswith("/dev/pts/") or 136 <= os.major(st.st_rdev) <= 143


def _open_error(port: str, parity: str = "N") -> str:
    """Why a port cannot be opened, in a few words (busy, permission, not a tty)."""
    import serial

    try:
        s = serial.Serial(port, parity=parity, exclusive=True)
        s.close()
    except serial.SerialException as exc:
        text = str(exc)
        if "busy" in text.lower() or "lock" in text.lower():
            return "port busy: another program has it open"
        if "Permission" in text:
            return "permission denied: add yourself to the dialout group"
        return text
    except OSError as exc:
        return exc.strerror or str(exc)
    return "unknown reason"


def _quiet_pymodbus() -> None:
    """pymodbus logs every timeout at ERROR level; our DeviceError already says it once."""
    logging.getLogger("pymodbus").setLevel(logging.CRITICAL + 1)
    for name in ("pymodbus.logging", "pymodbus.client", "pymodbus.transaction"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
