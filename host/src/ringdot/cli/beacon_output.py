"""What ``ringdot beacon`` reads and prints on either bus (RS-485 Modbus: cmd_beacon.py; CANopen:
cmd_beacon_can.py): ``NAME=VALUE`` arguments, register values as text, ``--json`` or text lines,
and ``set``: write, verify, apply, save and its report."""

from __future__ import annotations

import argparse
from typing import Any

from ringdot.device.register_values import format_value, parse_value, physical
from ringdot.device.register_values import register as _reg
from ringdot.device.transport import BeaconTransport
from ringdot.errors import DeviceError, RingdotError


def emit(args: argparse.Namespace, obj: Any, lines: list[str]) -> None:
    """``obj`` as JSON with ``--json``, else the text ``lines``."""
    if args.json:
        from ringdot.cli.main import print_json

        print_json(obj)
    else:
        for line in lines:
            print(line)


def value_text(name: str, raw: int) -> str:
    """A register value as the user reads it: the value, its unit and the physical quantity."""
    reg = _reg(name)
    v = format_value(reg, raw)
    phys = physical(reg, raw)
    text = str(v)
    if reg.unit not in ("-", "") and reg.enum is None:
        text += f" [{reg.unit}]"
    if phys is not None and reg.unit not in ("s",):
        text += f" = {phys:.9g} {'s' if reg.unit.endswith('tick') else 'fps'}"
    return text


def parse_assignments(items: list[str]) -> list[tuple[str, int]]:
    """``NAME=VALUE`` arguments as raw register values; every one is checked before any write."""
    out = []
    for item in items:
        if "=" not in item:
            raise RingdotError(f"{item!r}: expected NAME=VALUE")
        name, value = (s.strip() for s in item.split("=", 1))
        out.append((name, parse_value(_reg(name), value)))
    return out


def write_settings(
    client: BeaconTransport, pairs: list[tuple[str, int]], *, apply: bool, save: bool
) -> None:
    """Write and verify every value, then apply (also implied by ``save``) and save."""
    for name, raw in pairs:
        client.write_raw(name, raw, verify=True)
    if apply or save:
        client.apply()
    if save:
        client.save()


def report_settings(args: argparse.Namespace, pairs: list[tuple[str, int]]) -> None:
    """What ``set`` wrote (and whether it applied and saved), as JSON or text."""
    applied = bool(args.apply or args.save)
    doc = {
        "address": args.address,
        "written": {n: format_value(_reg(n), v) for n, v in pairs},
        "applied": applied,
        "saved": bool(args.save),
    }
    lines = [f"{n} = {value_text(n, v)} (verified)" for n, v in pairs]
    if applied:
        lines.append("applied")
    if args.save:
        lines.append("saved")
    emit(args, doc, lines)


def commission_line(report: Any, label: str) -> str:
    """One text line of a commissioning report; ``label`` names the beacon ("  3" or "node  3")."""
    head = f"  {label}  id {report.beacon_id}"
    if not report.ok:
        return f"{head}: FAILED at {report.stage}: {report.error}"
    changed = (
        ", ".join(f"{k} {a}->{b}" for k, (a, b) in report.changed.items()) or "already configured"
    )
    notes = (report.resumed, "key set" if report.key_set else None)
    extra = "".join(f"; {t}" for t in notes if t is not None)
    return f"{head}: ok, saved ({changed}{extra})"


def read_scan_details(client: BeaconTransport, entry: dict[str, Any]) -> None:
    """Adds what ``scan`` shows of one beacon (ID, coding, firmware version) to its entry, or the
    error that reading it gave."""
    try:
        raw = client.read_many_raw(["beacon_id", "coding", "fw_version"])
    except DeviceError as exc:
        entry["error"] = str(exc)
        return
    entry.update(
        beacon_id=raw["beacon_id"],
        coding=format_value(_reg("coding"), raw["coding"]),
        fw_version=f"{raw['fw_version'] >> 8}.{raw['fw_version'] & 0xFF}",
    )


def scan_line(where: str, entry: dict[str, Any], unknown_serial: str) -> str:
    """One text line of ``scan`` for the beacon(s) found at ``where``."""
    if entry["duplicate"]:
        serials = entry["serials"]
        return f"{where}  DUPLICATE: {len(serials)} beacons ({', '.join(serials)})"
    if "error" in entry:
        return f"{where}  {entry['error']}"
    serial = entry["serials"][0] if entry["serials"] else unknown_serial
    return (
        f"{where}  serial {serial}  id {entry['beacon_id']}  {entry['coding']}  "
        f"fw {entry['fw_version']}"
    )
