"""One small interface to the beacons of a bus, whatever the bus.

The pattern of python-can's ``BusABC``: an abstract class that names what every transport offers,
and a registry from a short name to the class implementing it, imported only when asked for.
``modbus`` is the RS-485 variant (:class:`ringdot.device.modbus_client.BeaconClient`), ``canopen``
the CAN variant (:class:`ringdot.device.canopen_client.CanopenBeaconClient`). Commissioning
(:mod:`ringdot.device.commission`) and ``ringdot beacon`` work through this interface only.

Values are raw register counts by register name (``ringdot.registers``); ``address`` selects the
beacon (Modbus address or CANopen node-ID); ``port`` is the device the bus hangs on.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any

#: transport name -> "module:class"
TRANSPORTS = {
    "modbus": "ringdot.device.modbus_client:BeaconClient",
    "canopen": "ringdot.device.canopen_client:CanopenBeaconClient",
}


class BeaconTransport(ABC):
    """A connection to the beacon(s) on one bus; ``address`` selects the beacon."""

    port: str
    address: int
    site_key: bytes | None

    @abstractmethod
    def open(self) -> BeaconTransport:
        """Open the bus (a missing or busy device is a DeviceError); returns self."""

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> BeaconTransport:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @abstractmethod
    def read_raw(self, name: str) -> int:
        """One register value (raw count)."""

    @abstractmethod
    def read_many_raw(self, names: Iterable[str]) -> dict[str, int]: ...

    @abstractmethod
    def write_raw(self, name: str, raw: int, verify: bool = True) -> None:
        """Range-checked write, unlocking as needed; ``verify``: read back."""

    @abstractmethod
    def command(self, name: str) -> None:
        """``command`` = apply | save | revert | reboot | factory_reset(_all) | identify."""

    @abstractmethod
    def unlock(self) -> None:
        """Start an unlock session (factory key, or challenge-response under the beacon key)."""

    @abstractmethod
    def lock(self) -> None: ...

    @abstractmethod
    def serial(self) -> bytes:
        """The beacon's unique 8-byte serial number."""

    @abstractmethod
    def set_beacon_key(self, site_key: bytes) -> None:
        """Give the beacon its key derived from ``site_key`` (sent encrypted, SPEC §8.9)."""

    @abstractmethod
    def device_info(self) -> Any:
        """Identification and versions (a DeviceInfo)."""

    def apply(self) -> None:
        """Make the staged configuration live (takes effect at the next packet boundary)."""
        self.command("apply")

    def save(self) -> None:
        """Persist the staged configuration to EEPROM (the beacon re-locks)."""
        self.command("save")

    def revert(self) -> None:
        """Live and staged configuration back to the saved one."""
        self.command("revert")


def transport_class(name: str) -> type[BeaconTransport]:
    """The class registered as ``name`` (imported on first use)."""
    from ringdot.errors import RingdotError

    if name not in TRANSPORTS:
        raise RingdotError(f"transport: expected one of {', '.join(TRANSPORTS)}, got {name!r}")
    module, cls = TRANSPORTS[name].split(":")
    return getattr(importlib.import_module(module), cls)
