"""The CAN variant of the beacon through the ``canopen`` library: SDO access to its registers.

Every register of ``protocol/registers.yaml`` that a CAN beacon has is one object
(:mod:`ringdot.canopen_objects`, generated with the EDS), so this client offers the same
register-level interface as the Modbus one (:class:`ringdot.device.transport.BeaconTransport`):
raw values by name, writes range-checked and verified, the unlock session (factory key, else the
challenge-response under the beacon key: nonce 0x2300, response 0x2301), the beacon key (0x2302).
SDO aborts become :class:`DeviceError` naming the CiA 301 abort code and the beacon's
``last_error``. Node-IDs are LSS business (:mod:`ringdot.device.lss`).

The channel is ``INTERFACE:CHANNEL`` of python-can, e.g. ``slcan:/dev/ttyACM0`` (a USB-CAN adapter
or ``beacon-sim --can``), ``socketcan:can0``.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterable
from typing import Any

from ringdot import canopen_objects as co
from ringdot import registers as regmap
from ringdot.device import credentials
from ringdot.device.modbus_client import DeviceInfo
from ringdot.device.register_values import format_value, parse_value, register
from ringdot.device.transport import BeaconTransport
from ringdot.errors import DeviceError, DeviceTimeout, RingdotError

DEFAULT_BITRATE = 250000
BITRATES = (125000, 250000, 500000)
DEFAULT_TIMEOUT_S = 0.5
UNLOCK = 2  # tag operation codes, as FC 65 (credentials.py, SPEC §8.9)
SET_KEY = 4

#: CiA 301 abort codes the beacon sends, with what they mean for it
ABORTS = {
    0x05030000: "toggle bit not alternated",
    0x05040000: "SDO protocol timed out",
    0x05040001: "command specifier not valid",
    0x06010001: "object is write-only",
    0x06010002: "object is read-only",
    0x06020000: "object does not exist",
    0x06070010: "length does not match",
    0x06090011: "sub-index does not exist",
    0x06090030: "value out of range",
    0x08000000: "general error",
    0x08000020: "cannot be stored (EEPROM)",
    0x08000022: "refused in the present state (locked, locked out or rate-limited)",
}


def parse_channel(text: str) -> tuple[str, str]:
    """``INTERFACE:CHANNEL`` -> (interface, channel)."""
    interface, sep, channel = text.partition(":")
    if not sep or not interface or not channel:
        raise RingdotError(
            f"--can: expected INTERFACE:CHANNEL (e.g. slcan:/dev/ttyACM0), got {text!r}"
        )
    return interface, channel


def _last_error_text(value: int | None) -> str:
    if value is None:
        return ""
    errors = {v: k for k, v in regmap.ENUMS["error"].items()}
    if value >= regmap.ENUMS["error"]["program"]:
        perr = {v: k for k, v in regmap.ENUMS["program_error"].items()}
        e = value - regmap.ENUMS["error"]["program"]
        return f"; last_error: program check refused the config ({perr.get(e, e)})"
    return f"; last_error: {errors.get(value, value)}"


class CanopenBeaconClient(BeaconTransport):
    """A connection to the CAN beacons on one adapter; ``address`` is the node-ID (1..127)."""

    def __init__(
        self,
        channel: str,
        bitrate: int = DEFAULT_BITRATE,
        address: int = 1,
        timeout: float = DEFAULT_TIMEOUT_S,
        site_key: bytes | None = None,
    ) -> None:
        self.interface, self.channel = parse_channel(channel)
        if bitrate not in BITRATES:
            raise RingdotError(f"--bitrate: expected one of {BITRATES}, got {bitrate}")
        if not 1 <= address <= 127:
            raise RingdotError(f"node-ID: expected 1..127, got {address}")
        self.port = self.channel
        self.bitrate = bitrate
        self.address = address
        self.timeout = float(timeout)
        self.site_key = site_key
        self.network: Any = None
        self._nodes: dict[int, Any] = {}
        self._unlocked_at: dict[int, float] = {}

    # ------------------------------------------------------------------------------------------
    # connection

    def open(self) -> CanopenBeaconClient:
        if self.network is not None:
            return self
        if self.channel.startswith("/") and not os.path.exists(self.channel):
            raise DeviceError(f"{self.channel}: no such device (is the CAN adapter plugged in?)")
        import can
        import canopen

        for name in ("canopen", "can"):  # failures are reported here, as one line each
            logging.getLogger(name).setLevel(logging.CRITICAL)
        net = canopen.Network()
        kw: dict[str, Any] = {}
        if self.interface == "slcan":
            kw["sleep_after_open"] = 0
        try:
            net.connect(interface=self.interface, channel=self.channel, bitrate=self.bitrate, **kw)
        except (can.CanError, OSError, ValueError) as exc:
            raise DeviceError(
                f"{self.channel}: cannot open the {self.interface} adapter ({exc})"
            ) from None
        self.network = net
        return self

    def close(self) -> None:
        if self.network is not None:
            try:
                self.network.disconnect()
            except Exception:  # noqa: BLE001 - the adapter may be gone already
                pass
            finally:
                self.network = None
                self._nodes.clear()

    def node(self, node_id: int | None = None) -> Any:
        """canopen's RemoteNode for ``node_id`` (default: ``address``), without an EDS: values
        are converted here from the generated object list."""
        import canopen

        self.open()
        nid = self.address if node_id is None else node_id
        if nid not in self._nodes:
            n = canopen.RemoteNode(nid, canopen.ObjectDictionary())
            n.sdo.RESPONSE_TIMEOUT = self.timeout
            n.sdo.MAX_RETRIES = 2
            self.network.add_node(n)
            self._nodes[nid] = n
        return self._nodes[nid]

    # ------------------------------------------------------------------------------------------
    # SDO

    def _object(self, name: str) -> co.CoObject:
        o = co.OBJECTS.get(name)
        if o is None:
            raise RingdotError(f"{name}: the CAN variant has no such object (RS-485 only)")
        return o

    def _sdo(self, what: str, fn: str, o: co.CoObject, *data: bytes) -> bytes:
        import canopen

        sdo = self.node().sdo
        try:
            return getattr(sdo, fn)(o.index, o.subindex, *data)
        except canopen.SdoAbortedError as exc:
            text = ABORTS.get(exc.code, "abort")
            last = ""
            if exc.code in (0x06090030, 0x08000020, 0x08000022) and o.ident != "last_error":
                last = _last_error_text(self._last_error())
            raise DeviceError(
                f"node {self.address}: {what}: SDO abort 0x{exc.code:08X} ({text}){last}"
            ) from None
        except canopen.SdoCommunicationError as exc:
            raise DeviceTimeout(
                f"{self.channel}: node {self.address} does not answer ({what}: {exc})"
            ) from None

    def _last_error(self) -> int | None:
        try:
            return self.read_raw("last_error")
        except RingdotError:
            return None

    def read_object(self, name: str) -> bytes:
        return self._sdo(f"reading {name}", "upload", self._object(name))

    def read_raw(self, name: str) -> int:
        o = self._object(name)
        data = self._sdo(f"reading {name}", "upload", o)
        if len(data) != o.size:
            raise DeviceError(f"node {self.address}: {name} has {len(data)} bytes, not {o.size}")
        return int.from_bytes(data, "little")

    def read_many_raw(self, names: Iterable[str]) -> dict[str, int]:
        return {n: self.read_raw(n) for n in names}

    def write_object(self, name: str, data: bytes) -> None:
        self._sdo(f"writing {name}", "download", self._object(name), data)

    def write_raw(self, name: str, raw: int, verify: bool = True) -> None:
        reg = register(name)
        parse_value(reg, raw)  # range check with a readable message before anything is sent
        o = self._object(name)
        if reg.unlock:
            self._ensure_unlocked()
        what = f"writing {name}={format_value(reg, raw)}"
        self._sdo(what, "download", o, int(raw).to_bytes(o.size, "little"))
        if reg.unlock:
            self._unlocked_at[self.address] = time.monotonic()
        if verify and reg.access == "rw":
            back = self.read_raw(name)
            if back != raw:
                raise DeviceError(
                    f"node {self.address}: {name} reads back {format_value(reg, back)} after "
                    f"writing {format_value(reg, raw)}"
                )

    # ------------------------------------------------------------------------------------------
    # sessions, commands, credentials

    def serial(self) -> bytes:
        return self.read_raw("serial").to_bytes(8, "big")

    def _current_key(self, serial: bytes, key_set: bool) -> bytes:
        if not key_set:
            return credentials.factory_key(serial)
        if self.site_key is None:
            raise DeviceError(
                f"beacon {serial.hex()} has a key: give the site key (--site-key-file or "
                f"${credentials.SITE_KEY_ENV})"
            )
        return credentials.beacon_key(self.site_key, serial)

    def unlock(self) -> None:
        bits = regmap.ENUMS["status"]
        status = self.read_raw("status")
        if status & bits["locked_out"]:
            raise DeviceError(
                f"node {self.address}: unlocking is locked out for "
                f"{self.read_raw('lockout_remaining')} s more after wrong answers"
            )
        if status & bits["key_set"]:
            serial = self.serial()
            key = self._current_key(serial, True)
            nonce = self.read_object("nonce")
            self.write_object("unlock_response", credentials.tag(key, UNLOCK, serial, nonce))
        else:
            o = self._object("unlock")
            self._sdo("unlocking", "download", o, regmap.UNLOCK_KEY.to_bytes(2, "little"))
        self._unlocked_at[self.address] = time.monotonic()

    def _ensure_unlocked(self) -> None:
        t = self._unlocked_at.get(self.address)
        if t is None or time.monotonic() - t > 0.8 * regmap.UNLOCK_TIMEOUT_S:
            self.unlock()

    def lock(self) -> None:
        self._sdo("locking", "download", self._object("unlock"), b"\0\0")
        self._unlocked_at.pop(self.address, None)

    def command(self, name: str) -> None:
        reg = register("command")
        assert reg.enum is not None
        if name not in reg.enum:
            raise RingdotError(f"command: expected one of {', '.join(reg.enum)}, got {name!r}")
        if name != "identify":
            self._ensure_unlocked()
        value = reg.enum[name].to_bytes(2, "little")
        self._sdo(f"command {name}", "download", self._object("command"), value)
        if name in ("save", "reboot", "factory_reset", "factory_reset_all"):
            self._unlocked_at.pop(self.address, None)  # the beacon ends the session

    def reboot(self) -> None:
        """NMT reset node: the beacon restarts into its saved configuration."""
        self.node().nmt.send_command(0x81)

    def identify(self, seconds: int = 10) -> None:
        self.write_raw("identify_seconds", int(seconds))
        try:
            self.command("identify")
        except DeviceError:
            if self._last_error() != regmap.ENUMS["error"]["rate_limited"]:
                raise
            self._ensure_unlocked()
            self.command("identify")

    def set_beacon_key(self, site_key: bytes) -> None:
        serial = self.serial()
        key_set = bool(self.read_raw("status") & regmap.ENUMS["status"]["key_set"])
        # a beacon with a key already has this site's (else nothing here could unlock it)
        current = (
            credentials.beacon_key(site_key, serial) if key_set else credentials.factory_key(serial)
        )
        nonce = self.read_object("nonce")
        new = credentials.beacon_key(site_key, serial)
        enc = credentials.encrypt_key(current, serial, nonce, new)
        self.write_object("set_key", enc + credentials.tag(current, SET_KEY, serial, nonce, enc))
        self._unlocked_at.pop(self.address, None)

    def device_info(self) -> DeviceInfo:
        name = self._sdo("reading the device name", "upload", co.OBJECTS["device_name"])
        sw = self._sdo("reading the software version", "upload", co.OBJECTS["sw_version"])
        versions = self.read_many_raw(["fw_version", "config_layout_version"])
        vendor = self.read_raw("vendor_id")
        return DeviceInfo(
            address=self.address,
            vendor=f"vendor 0x{vendor:08X}",
            product=name.decode("ascii", "replace"),
            revision=sw.decode("ascii", "replace"),
            objects={},
            fw_version=versions["fw_version"],
            config_layout_version=versions["config_layout_version"],
        )

    def check_compatible(self) -> None:
        layout = self.read_raw("config_layout_version")
        if layout != regmap.LAYOUT_VERSION:
            raise DeviceError(
                f"node {self.address}: config layout {layout}, but this ringdot knows layout "
                f"{regmap.LAYOUT_VERSION}; update the firmware or ringdot before writing"
            )

    def probe(self) -> bool:
        try:
            self.read_raw("device_type")
        except DeviceTimeout:
            return False
        return True
