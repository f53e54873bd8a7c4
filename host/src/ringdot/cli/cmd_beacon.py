"""``ringdot beacon``: talk to beacons over RS-485 Modbus RTU.

Subcommands scan, info, get, set, apply, save, revert, reboot, identify, factory-reset,
restart-comms, recover, commission. Register names, ranges and enums come from the generated map
(``protocol/registers.yaml``). A beacon with a key of its own is unlocked with the site key
(``--site-key-file`` or ``$RINGDOT_SITE_KEY``, SPEC §8.7); reads need no key.
"""

from __future__ import annotations

import argparse
from typing import Any

from ringdot import registers as regmap
from ringdot.cli.beacon_output import (
    commission_line,
    emit,
    parse_assignments,
    read_scan_details,
    report_settings,
    scan_line,
    value_text,
    write_settings,
)
from ringdot.device.credentials import SITE_KEY_ENV, load_site_key
from ringdot.device.modbus_client import BeaconClient
from ringdot.device.register_values import format_value
from ringdot.device.register_values import register as _reg
from ringdot.errors import DeviceError, RingdotError
from ringdot.progress import status

#: a probe during a scan waits this long per address (a pty or a short bus answers in a few ms)
SCAN_TIMEOUT_S = 0.05


def _common(p: argparse.ArgumentParser, suppress: bool) -> None:
    d = (lambda v: argparse.SUPPRESS) if suppress else (lambda v: v)
    p.add_argument(
        "--port", default=d(None), help="serial port of the RS-485 adapter (e.g. /dev/ttyUSB0)"
    )
    p.add_argument("--baud", type=int, default=d(None), help="bit rate (default 19200)")
    p.add_argument(
        "--parity", choices=["E", "O", "N"], default=d(None), help="parity (default E: 8E1)"
    )
    p.add_argument(
        "--address", type=int, default=d(1), help="Modbus address of the beacon (default 1)"
    )
    p.add_argument("--timeout", type=float, default=d(None), help="answer timeout per try, seconds")
    p.add_argument(
        "--site-key-file",
        default=d(None),
        help=f"file with the site key (32 hex digits); default ${SITE_KEY_ENV}",
    )
    p.add_argument("--json", action="store_true", default=d(False), help="machine-readable output")


def register(reg: Any) -> None:
    reg.group("beacon", "configure beacons over Modbus RTU")
    group_parser = reg._sub.choices["beacon"]
    _common(group_parser, suppress=False)

    p = reg.subcommand(
        "beacon",
        "scan",
        "find the beacons on the bus (addresses 1-247, every baud and parity unless --baud/--parity"
        " is given) and report addresses shared by several beacons",
        _cmd_scan,
    )
    _common(p, True)
    p.add_argument("--first", type=int, default=1, help="first address (default 1)")
    p.add_argument("--last", type=int, default=247, help="last address (default 247)")

    p = reg.subcommand(
        "beacon",
        "recover",
        "give every beacon that shares an address with others an address of its own (by serial)",
        _cmd_recover,
    )
    _common(p, True)
    p.add_argument("--first", type=int, default=1, help="first address to search (default 1)")
    p.add_argument("--last", type=int, default=247, help="last address to search (default 247)")
    p.add_argument(
        "--free-from", type=int, default=1, help="lowest address to move duplicates to (default 1)"
    )

    p = reg.subcommand(
        "beacon", "info", "identification, versions, configuration and counters", _cmd_info
    )
    _common(p, True)

    p = reg.subcommand("beacon", "get", "read registers (all when no NAME is given)", _cmd_get)
    _common(p, True)
    p.add_argument("names", nargs="*", metavar="NAME")

    p = reg.subcommand(
        "beacon", "set", "write registers: NAME=VALUE (enum names and units accepted)", _cmd_set
    )
    _common(p, True)
    p.add_argument("assignments", nargs="+", metavar="NAME=VALUE")
    p.add_argument("--apply", action="store_true", help="make the staged values live")
    p.add_argument("--save", action="store_true", help="apply and persist to EEPROM")

    p = reg.subcommand("beacon", "save", "persist the staged configuration to EEPROM", _cmd_save)
    _common(p, True)
    p = reg.subcommand("beacon", "apply", "make the staged configuration live", _cmd_apply)
    _common(p, True)
    p = reg.subcommand(
        "beacon", "revert", "live and staged configuration back to the saved one", _cmd_revert
    )
    _common(p, True)
    p = reg.subcommand(
        "beacon",
        "factory-reset",
        "factory configuration, saved; keeps address, baud, parity and key unless --all",
        _cmd_factory_reset,
    )
    _common(p, True)
    p.add_argument(
        "--all", action="store_true", help="also reset address, baud, parity and remove the key"
    )
    p = reg.subcommand(
        "beacon",
        "rekey",
        "give the beacon the key of a new site key (the current one from --site-key-file)",
        _cmd_rekey,
    )
    _common(p, True)
    p.add_argument("--new-site-key-file", required=True, help="file with the new site key")
    p = reg.subcommand(
        "beacon",
        "restart-comms",
        "take a beacon out of listen-only mode (FC 08 restart communications)",
        _cmd_restart_comms,
    )
    _common(p, True)
    p = reg.subcommand(
        "beacon", "reboot", "restart the beacon (boots its saved configuration)", _cmd_reboot
    )
    _common(p, True)
    p = reg.subcommand("beacon", "identify", "blink the identify pattern", _cmd_identify)
    _common(p, True)
    p.add_argument("--seconds", type=int, default=10, help="duration, 1-60 s (default 10 s)")

    p = reg.subcommand(
        "beacon",
        "commission",
        "assign IDs/codings from a site file and an address map, apply, save, verify",
        _cmd_commission,
    )
    _common(p, True)
    p.add_argument("--site", required=True, help="site.yaml")
    p.add_argument("--map", required=True, dest="address_map", help="CSV address,id[,coding]")


def _need_port(args: argparse.Namespace) -> str:
    if not args.port:
        raise RingdotError(
            "--port: expected the serial port of the RS-485 adapter (e.g. --port /dev/ttyUSB0)"
        )
    return str(args.port)


def _client(args: argparse.Namespace, timeout: float | None = None) -> BeaconClient:
    port = _need_port(args)
    kw: dict[str, Any] = {}
    t = args.timeout if args.timeout is not None else timeout
    if t is not None:
        kw["timeout"] = t
    return BeaconClient(
        port,
        baud=args.baud or 19200,
        parity=args.parity or "E",
        address=args.address,
        site_key=load_site_key(args.site_key_file),
        **kw,
    ).open()


def _address_range(args: argparse.Namespace) -> range:
    if not 1 <= args.first <= args.last <= 247:
        raise RingdotError(
            f"--first/--last: expected 1 <= first <= last <= 247, got {args.first}..{args.last}"
        )
    return range(args.first, args.last + 1)


def _settings(args: argparse.Namespace) -> list[tuple[int, str]]:
    """The serial settings to try: the given baud/parity, else every supported combination."""
    from ringdot.device.recovery import BAUDS, PARITIES

    bauds = [args.baud] if args.baud else list(BAUDS)
    parities = [args.parity] if args.parity else list(PARITIES)
    return [(b, p) for b in bauds for p in parities]


def _cmd_scan(args: argparse.Namespace) -> int:
    from ringdot.device.recovery import survey

    addresses = _address_range(args)
    port = _need_port(args)
    timeout = args.timeout if args.timeout is not None else SCAN_TIMEOUT_S
    # the same beacons answering at several settings (a simulator's pty has no baud rate) are
    # listed once, with every setting they answered at
    findings = []
    seen: dict[tuple[int, tuple[bytes, ...]], dict[str, Any]] = {}
    settings = _settings(args)
    with status(f"beacon scan: {len(addresses)} addresses at {len(settings)} setting(s)"):
        answers = survey(port, settings, addresses, timeout)
    for f in answers:
        key = (f.address, tuple(f.serials))
        if key in seen:
            seen[key]["answered_at"].append(f"{f.baud} 8{f.parity}")
            continue
        findings.append(f)
        seen[key] = {**f.as_dict(), "answered_at": [f"{f.baud} 8{f.parity}"]}
    beacons = []
    for f in findings:
        entry = seen[(f.address, tuple(f.serials))]
        if not f.duplicate:
            with BeaconClient(port, baud=f.baud, parity=f.parity, address=f.address) as c:
                read_scan_details(c, entry)
        beacons.append(entry)
    dups = [f for f in findings if f.duplicate]
    n = sum(max(1, len(f.serials)) for f in findings)
    lines = [f"{n} beacon(s) on {port}"]
    for b in beacons:
        where = (
            f"  {b['address']:3d}  {b['baud']} Bd 8{b['parity']}{2 if b['parity'] == 'N' else 1}"
        )
        lines.append(scan_line(where, b, "serial unknown (old firmware)"))
    if dups:
        lines.append(
            f"{len(dups)} address(es) shared by several beacons: run `ringdot beacon recover`"
        )
    emit(
        args,
        {
            "port": port,
            "settings": [f"{b} 8{p}" for b, p in settings],
            "found": sorted({f.address for f in findings}),
            "beacons": beacons,
            "duplicates": [f.address for f in dups],
        },
        lines,
    )
    return 0


def _cmd_recover(args: argparse.Namespace) -> int:
    from ringdot.device.recovery import recover, survey

    addresses = _address_range(args)
    if not 1 <= args.free_from <= 247:
        raise RingdotError(f"--free-from: expected 1..247, got {args.free_from}")
    timeout = args.timeout if args.timeout is not None else SCAN_TIMEOUT_S
    baud, parity = args.baud or 19200, args.parity or "E"
    with status(f"beacon recover: scanning {len(addresses)} addresses"):
        findings = survey(_need_port(args), [(baud, parity)], addresses, timeout)
    with _client(args, timeout=max(timeout, 0.2)) as c:
        moves = recover(c, findings, c.site_key, args.free_from)
    lines = [f"beacon {m.serial.hex()}: address {m.old} -> {m.new} (saved)" for m in moves]
    lines.append(
        f"{len(moves)} beacon(s) moved; every beacon now answers alone at its address"
        if moves
        else "no address is shared by several beacons"
    )
    emit(args, {"moves": [m.as_dict() for m in moves]}, lines)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    with _client(args) as c:
        info = c.device_info()
        raw = c.read_many_raw([n for n, r in regmap.REGISTERS.items() if r.access != "w"])
    config = {n: format_value(_reg(n), raw[n]) for n, r in regmap.HOLDING.items() if n in raw}
    inputs = {n: raw[n] for n in regmap.INPUT if n in raw}
    status_bits = [k for k, bit in regmap.ENUMS["status"].items() if inputs.get("status", 0) & bit]
    doc = {**info.as_dict(), "config": config, "inputs": inputs, "status_flags": status_bits}
    lines = [
        f"beacon {args.address} on {args.port}: {info.vendor} {info.product} revision "
        f"{info.revision}",
        f"  firmware {info.fw_version_text}, config layout {info.config_layout_version}"
        f" (host expects {regmap.LAYOUT_VERSION})",
        f"  status: {', '.join(status_bits) or '-'}",
        "  config:",
        *[f"    {n:18s} {value_text(n, raw[n])}" for n in regmap.HOLDING if n in raw],
        "  counters and state:",
        *[
            f"    {n:26s} {inputs[n]:016x}" if n == "serial" else f"    {n:26s} {inputs[n]}"
            for n in inputs
        ],
    ]
    emit(args, doc, lines)
    return 0


def _cmd_get(args: argparse.Namespace) -> int:
    names = args.names or [n for n, r in regmap.REGISTERS.items() if r.access != "w"]
    for n in names:
        _reg(n)  # unknown names fail before the port is opened
    with _client(args) as c:
        raw = c.read_many_raw(names)
    doc = {n: format_value(_reg(n), raw[n]) for n in names}
    emit(args, doc, [f"{n} = {value_text(n, raw[n])}" for n in names])
    return 0


def _check_address_free(c: BeaconClient, new: int) -> None:
    """Refuse to move a beacon onto an address another beacon answers at."""
    from ringdot.device import serial_ops

    if new == c.address:
        return
    saved = (c.address, c.timeout)
    c.address, c.timeout = new, min(c.timeout, SCAN_TIMEOUT_S * 2)
    try:
        taken = serial_ops.scan(c, new).kind != "none" or c.probe()
    finally:
        c.address, c.timeout = saved
    if taken:
        raise RingdotError(f"modbus_address={new}: another beacon already answers at {new}")


def _cmd_set(args: argparse.Namespace) -> int:
    pairs = parse_assignments(args.assignments)  # everything is checked before the first write
    with _client(args) as c:
        for name, raw in pairs:
            if name == "modbus_address":
                _check_address_free(c, raw)
        write_settings(c, pairs, apply=args.apply, save=args.save)
    report_settings(args, pairs)
    return 0


def _simple(args: argparse.Namespace, action: str) -> int:
    with _client(args) as c:
        if action == "apply":
            c.apply()
        elif action == "save":
            c.save()
        elif action == "reboot":
            c.reboot()
        elif action == "revert":
            c.revert()
        elif action == "factory-reset":
            c.command("factory_reset_all" if args.all else "factory_reset")
        elif action == "restart-comms":
            c.restart_communications()
        elif action == "identify":
            if not 1 <= args.seconds <= 60:
                raise RingdotError(f"--seconds: expected 1..60, got {args.seconds}")
            c.identify(args.seconds)
    emit(args, {"address": args.address, "done": action}, [f"beacon {args.address}: {action} done"])
    return 0


def _cmd_save(args: argparse.Namespace) -> int:
    return _simple(args, "save")


def _cmd_apply(args: argparse.Namespace) -> int:
    return _simple(args, "apply")


def _cmd_revert(args: argparse.Namespace) -> int:
    return _simple(args, "revert")


def _cmd_factory_reset(args: argparse.Namespace) -> int:
    return _simple(args, "factory-reset")


def _cmd_restart_comms(args: argparse.Namespace) -> int:
    return _simple(args, "restart-comms")


def _cmd_rekey(args: argparse.Namespace) -> int:
    from ringdot.device import serial_ops

    new = load_site_key(args.new_site_key_file)
    assert new is not None  # a file was given
    with _client(args) as c:
        serial = c.serial()
        serial_ops.set_key(c, c.address, serial, c.site_key, new)
    emit(
        args,
        {"address": args.address, "serial": serial.hex(), "rekeyed": True},
        [f"beacon {args.address} ({serial.hex()}): key of the new site key set (saved)"],
    )
    return 0


def _cmd_reboot(args: argparse.Namespace) -> int:
    return _simple(args, "reboot")


def _cmd_identify(args: argparse.Namespace) -> int:
    return _simple(args, "identify")


def _cmd_commission(args: argparse.Namespace) -> int:
    from ringdot.device.commission import build_targets, commission, load_address_map
    from ringdot.formats.site import read_site

    site = read_site(args.site)
    entries = load_address_map(args.address_map)
    targets = build_targets(site, entries, args.address_map)
    with _client(args) as c:
        reports = commission(c, targets, site_key=c.site_key)
    failed = [r for r in reports if not r.ok]
    lines = []
    lines.extend(commission_line(r, f"{r.address:3d}") for r in reports)
    lines.insert(0, f"commissioned {len(reports) - len(failed)} of {len(reports)} beacon(s)")
    emit(args, {"beacons": [r.as_dict() for r in reports], "ok": not failed}, lines)
    if failed:
        raise DeviceError(
            f"{len(failed)} of {len(reports)} beacon(s) not commissioned (first: address "
            f"{failed[0].address}, "
            f"{failed[0].error}); their saved configuration is unchanged"
        )
    return 0
