# ruff: noqa: E501
# generated from protocol/registers.yaml by ringdot.codegen.canopen; do not edit
"""The CANopen object dictionary of the CAN beacon as data (the same objects as
protocol/gen/beacon.eds and the firmware's rd_od_find()).

``OBJECTS`` maps an object's identifier (for register objects: the register name) to its
:class:`CoObject`; ``REGISTER_OBJECTS`` holds only the register objects.
"""

from __future__ import annotations

from dataclasses import dataclass

VENDOR_ID = 0x00000052
PRODUCT_CODE = 0x00000001
REVISION = 0x00000001
DEVICE_NAME = "ringdot beacon"
HEARTBEAT_MS = 1000
HOLDING_BASE = 0x2000
INPUT_BASE = 0x2200
CREDENTIALS_BASE = 0x2300


@dataclass(frozen=True)
class CoObject:
    """One object: index, sub-index, CiA 301 data type, size in bytes, access, and the
    register it shows (kind ``holding``/``input``) or ``const``/``special``."""

    ident: str
    index: int
    subindex: int
    datatype: int
    size: int
    access: str
    kind: str


OBJECTS: dict[str, CoObject] = {
    "device_type": CoObject("device_type", 0x1000, 0, 0x07, 4, "ro", "const"),
    "error_register": CoObject("error_register", 0x1001, 0, 0x05, 1, "ro", "special"),
    "device_name": CoObject("device_name", 0x1008, 0, 0x09, 14, "const", "special"),
    "sw_version": CoObject("sw_version", 0x100A, 0, 0x09, 3, "const", "special"),
    "emcy_cobid": CoObject("emcy_cobid", 0x1014, 0, 0x07, 4, "ro", "special"),
    "heartbeat_time": CoObject("heartbeat_time", 0x1017, 0, 0x06, 2, "rw", "special"),
    "identity_count": CoObject("identity_count", 0x1018, 0, 0x05, 1, "ro", "const"),
    "vendor_id": CoObject("vendor_id", 0x1018, 1, 0x07, 4, "ro", "const"),
    "product_code": CoObject("product_code", 0x1018, 2, 0x07, 4, "ro", "const"),
    "revision": CoObject("revision", 0x1018, 3, 0x07, 4, "ro", "const"),
    "lss_serial": CoObject("lss_serial", 0x1018, 4, 0x07, 4, "ro", "special"),
    "sdo_server_count": CoObject("sdo_server_count", 0x1200, 0, 0x05, 1, "ro", "const"),
    "sdo_rx_cobid": CoObject("sdo_rx_cobid", 0x1200, 1, 0x07, 4, "ro", "special"),
    "sdo_tx_cobid": CoObject("sdo_tx_cobid", 0x1200, 2, 0x07, 4, "ro", "special"),
    "beacon_id": CoObject("beacon_id", 0x2000, 0, 0x06, 2, "rw", "holding"),
    "id_bits": CoObject("id_bits", 0x2001, 0, 0x06, 2, "rw", "holding"),
    "coding": CoObject("coding", 0x2002, 0, 0x06, 2, "rw", "holding"),
    "header": CoObject("header", 0x2003, 0, 0x06, 2, "rw", "holding"),
    "led_keys": CoObject("led_keys", 0x2004, 0, 0x06, 2, "rw", "holding"),
    "symbol_period": CoObject("symbol_period", 0x2005, 0, 0x19, 6, "rw", "holding"),
    "carrier_n": CoObject("carrier_n", 0x2008, 0, 0x06, 2, "rw", "holding"),
    "hf_half_period": CoObject("hf_half_period", 0x2009, 0, 0x06, 2, "rw", "holding"),
    "fps_nominal": CoObject("fps_nominal", 0x200A, 0, 0x06, 2, "rw", "holding"),
    "osccal": CoObject("osccal", 0x200B, 0, 0x06, 2, "rw", "holding"),
    "unlock": CoObject("unlock", 0x2100, 0, 0x06, 2, "rw", "holding"),
    "command": CoObject("command", 0x2101, 0, 0x06, 2, "wo", "holding"),
    "identify_seconds": CoObject("identify_seconds", 0x2102, 0, 0x06, 2, "rw", "holding"),
    "fw_version": CoObject("fw_version", 0x2200, 0, 0x06, 2, "ro", "input"),
    "config_layout_version": CoObject("config_layout_version", 0x2201, 0, 0x06, 2, "ro", "input"),
    "status": CoObject("status", 0x2202, 0, 0x06, 2, "ro", "input"),
    "app_status": CoObject("app_status", 0x2203, 0, 0x06, 2, "ro", "input"),
    "last_error": CoObject("last_error", 0x2204, 0, 0x06, 2, "ro", "input"),
    "config_seq": CoObject("config_seq", 0x2205, 0, 0x06, 2, "ro", "input"),
    "config_slot": CoObject("config_slot", 0x2206, 0, 0x06, 2, "ro", "input"),
    "unlock_remaining": CoObject("unlock_remaining", 0x2207, 0, 0x06, 2, "ro", "input"),
    "identify_remaining": CoObject("identify_remaining", 0x2208, 0, 0x06, 2, "ro", "input"),
    "uptime": CoObject("uptime", 0x2209, 0, 0x07, 4, "ro", "input"),
    "apply_count": CoObject("apply_count", 0x2219, 0, 0x06, 2, "ro", "input"),
    "save_count": CoObject("save_count", 0x221A, 0, 0x06, 2, "ro", "input"),
    "reject_count": CoObject("reject_count", 0x221B, 0, 0x06, 2, "ro", "input"),
    "serial": CoObject("serial", 0x2220, 0, 0x1B, 8, "ro", "input"),
    "auth_attempts": CoObject("auth_attempts", 0x2224, 0, 0x06, 2, "ro", "input"),
    "auth_failures": CoObject("auth_failures", 0x2225, 0, 0x06, 2, "ro", "input"),
    "lockout_remaining": CoObject("lockout_remaining", 0x2226, 0, 0x06, 2, "ro", "input"),
    "eeprom_wear": CoObject("eeprom_wear", 0x2227, 0, 0x07, 4, "ro", "input"),
    "save_tokens": CoObject("save_tokens", 0x2229, 0, 0x06, 2, "ro", "input"),
    "nonce": CoObject("nonce", 0x2300, 0, 0x0A, 8, "ro", "special"),
    "unlock_response": CoObject("unlock_response", 0x2301, 0, 0x0A, 8, "wo", "special"),
    "set_key": CoObject("set_key", 0x2302, 0, 0x0A, 24, "wo", "special"),
}
REGISTER_OBJECTS: dict[str, CoObject] = {
    k: o for k, o in OBJECTS.items() if o.kind in ("holding", "input")
}
