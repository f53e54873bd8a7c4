"""``ringdot beacon --can INTERFACE:CHANNEL [--bitrate B] ...``: the beacon commands over CANopen.

:func:`register` (run after cmd_beacon's: the CLI registers its modules in name order) adds
``--can`` and ``--bitrate`` to ``ringdot beacon`` and routes its subcommands here when ``--can`` is
given; without it they stay on RS-485 Modbus (cmd_beacon.py). ``--address``
is the node-ID. Output, ``--json`` and errors (one line, exit 2) are those of the RS-485 path.

scan       node-IDs heard (heartbeats), shared node-IDs, and every beacon without one (LSS fastscan)
commission beacons without a node-ID get the map's free node-IDs by LSS (stored), then every map
           entry is configured by SDO like on RS-485 (write, verify, apply, save, key, check)
recover    beacons sharing a node-ID: all but one move to free node-IDs (LSS, stored)
info, get, set, apply, save, revert, reboot, identify, factory-reset   by SDO
"""

from __future__ import annotations

import argparse
from typing import Any

from ringdot import canopen_objects as co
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
from ringdot.device.canopen_client import DEFAULT_BITRATE, CanopenBeaconClient
from ringdot.device.credentials import load_site_key
from ringdot.device.register_values import format_value
from ringdot.device.register_values import register as _reg
from ringdot.errors import DeviceError, RingdotError

#: a heartbeat is due every second (0x1017 default): listen a little longer
LISTEN_S = 1.3
LSS_TIMEOUT_S = 0.1
IDENTITY_TIMEOUT_S = 0.15


def register(reg: Any) -> None:
    """Add --can/--bitrate to every ``beacon`` parser; route subcommands when --can is given."""
    group_parser = reg._sub.choices["beacon"]
    subs = reg._groups["beacon"]
    for p, suppress in [(group_parser, False), *((sp, True) for sp in subs.choices.values())]:
        d = (lambda v: argparse.SUPPRESS) if suppress else (lambda v: v)
        p.add_argument(
            "--can",
            metavar="INTERFACE:CHANNEL",
            default=d(None),
            help="CAN variant: python-can interface and channel (e.g. slcan:/dev/ttyACM0)",
        )
        p.add_argument(
            "--bitrate",
            type=int,
            default=d(DEFAULT_BITRATE),
            help="CAN bit rate (125000, 250000, 500000; default 250000)",
        )
    for name, sp in subs.choices.items():
        sp.set_defaults(func=_route(name, sp.get_default("func")))


def _route(name: str, modbus: Any) -> Any:
    def run(args: argparse.Namespace) -> int:
        if not getattr(args, "can", None):
            return modbus(args)
        handler = HANDLERS.get(name)
        if handler is None:
            raise RingdotError(f"--can: `beacon {name}` is for RS-485 beacons only")
        return handler(args)

    return run


def _client(args: argparse.Namespace) -> CanopenBeaconClient:
    kw: dict[str, Any] = {}
    if args.timeout is not None:
        kw["timeout"] = args.timeout
    if not 1 <= args.address <= 127:
        raise RingdotError(f"--address: expected a node-ID 1..127, got {args.address}")
    return CanopenBeaconClient(
        args.can,
        bitrate=args.bitrate,
        address=args.address,
        site_key=load_site_key(args.site_key_file),
        **kw,
    ).open()


def _readable_names() -> list[str]:
    return [n for n, o in co.REGISTER_OBJECTS.items() if o.access != "wo"]


# ---------------------------------------------------------------------------------------- scan


def _survey(c: CanopenBeaconClient) -> tuple[list[dict[str, Any]], list[Any]]:
    """Configured node-IDs (with the serials answering at each) and the unconfigured beacons."""
    from ringdot.device.lss import LssMaster, identity_serials, present_nodes

    heard = present_nodes(c.network, LISTEN_S)
    nodes = []
    for nid in sorted(heard):
        serials = sorted(identity_serials(c.network, nid, IDENTITY_TIMEOUT_S))
        nodes.append({"node_id": nid, "serials": [f"{s:08x}" for s in serials]})
    lss = LssMaster(c.network, LSS_TIMEOUT_S)
    try:
        unconfigured = lss.scan_unconfigured()
    finally:
        lss.close()
    return nodes, unconfigured


def _cmd_scan(args: argparse.Namespace) -> int:
    with _client(args) as c:
        nodes, unconfigured = _survey(c)
        for n in nodes:
            n["duplicate"] = len(n["serials"]) > 1
            if n["duplicate"]:
                continue
            c.address = n["node_id"]
            read_scan_details(c, n)
    total = sum(max(1, len(n["serials"])) for n in nodes) + len(unconfigured)
    lines = [f"{total} beacon(s) on {args.can}"]
    for n in nodes:
        where = f"  node {n['node_id']:3d}"
        lines.append(scan_line(where, n, "?"))
    for a in unconfigured:
        lines.append(f"  no node-ID  serial {a.serial:08x} (LSS)")
    dups = [n["node_id"] for n in nodes if n["duplicate"]]
    if dups:
        lines.append(
            f"{len(dups)} node-ID(s) shared by several beacons: run `ringdot beacon recover`"
        )
    if unconfigured:
        lines.append(
            f"{len(unconfigured)} beacon(s) without a node-ID: `ringdot beacon commission`"
        )
    emit(
        args,
        {
            "port": args.can,
            "found": [n["node_id"] for n in nodes],
            "beacons": nodes,
            "duplicates": dups,
            "unconfigured": [a.as_dict() for a in unconfigured],
        },
        lines,
    )
    return 0


# ---------------------------------------------------------------------------------- commission


def _cmd_commission(args: argparse.Namespace) -> int:
    from ringdot.device.commission import build_targets, commission, load_address_map
    from ringdot.device.lss import LssMaster, present_nodes
    from ringdot.formats.site import read_site

    site = read_site(args.site)
    entries = load_address_map(args.address_map)
    for e in entries:
        if not 1 <= e.address <= 127:
            raise RingdotError(
                f"{args.address_map}:{e.line}: expected a node-ID 1..127 in the address column, "
                f"got {e.address}"
            )
    targets = build_targets(site, entries, args.address_map)
    lines: list[str] = []
    with _client(args) as c:
        heard = present_nodes(c.network, LISTEN_S)
        free = [t.address for t in targets if t.address not in heard]
        lss = LssMaster(c.network, LSS_TIMEOUT_S)
        try:
            assigned = lss.assign(free)
        finally:
            lss.close()
        for a, nid in assigned:
            lines.append(f"  node {nid:3d}  <- beacon serial {a.serial:08x} (LSS, stored)")
        missing = [t for t in targets if t.address not in heard | {n for _, n in assigned}]
        if assigned:
            present_nodes(c.network, 0.2)  # the boot-ups: they answer SDO from now on
        reports = commission(c, [t for t in targets if t not in missing], site_key=c.site_key)
    failed = [r for r in reports if not r.ok]
    lines.extend(commission_line(r, f"node {r.address:3d}") for r in reports)
    for t in missing:
        lines.append(f"  node {t.address:3d}  id {t.beacon_id}: no beacon (none heard, none left)")
    done = len(reports) - len(failed)
    lines.insert(0, f"commissioned {done} of {len(targets)} beacon(s)")
    doc = {
        "assigned": [{"node_id": n, **a.as_dict()} for a, n in assigned],
        "beacons": [r.as_dict() for r in reports],
        "missing": [t.address for t in missing],
        "ok": not failed and not missing,
    }
    emit(args, doc, lines)
    if failed:
        raise DeviceError(
            f"{len(failed)} of {len(targets)} beacon(s) not commissioned (first: node "
            f"{failed[0].address}, {failed[0].error}); their saved configuration is unchanged"
        )
    if missing:
        raise DeviceError(
            f"{len(missing)} of {len(targets)} map entries have no beacon (first: node "
            f"{missing[0].address}); the others are commissioned"
        )
    return 0


# ------------------------------------------------------------------------------------- recover


def _move_back(c: CanopenBeaconClient, lss: Any, address: Any, old: int, new: int) -> None:
    """Undo a move that cannot be stored: the beacon goes back to its old (stored) node-ID."""
    from ringdot.device.lss import WAITING

    if lss.switch_selective(address):
        lss.configure_node_id(old)
        lss.switch_global(WAITING)
        c.network.send_message(0x000, bytes([0x82, new]))


def _cmd_recover(args: argparse.Namespace) -> int:
    from ringdot.device.lss import KNOWN, WAITING, LssAddress, LssMaster, present_nodes

    if not 1 <= args.free_from <= 127:
        raise RingdotError(f"--free-from: expected 1..127, got {args.free_from}")
    moves = []
    with _client(args) as c:
        nodes, _ = _survey(c)
        taken = {n["node_id"] for n in nodes}
        free = (n for n in range(args.free_from, 128) if n not in taken)
        lss = LssMaster(c.network, LSS_TIMEOUT_S)
        try:
            for n in nodes:
                for s in n["serials"][1:]:  # the lowest serial keeps the node-ID
                    new = next(free, None)
                    if new is None:
                        raise DeviceError("recover: no free node-ID left")
                    address = LssAddress(*KNOWN, int(s, 16))
                    if not lss.switch_selective(address):
                        raise DeviceError(f"recover: beacon {s} does not answer LSS")
                    lss.configure_node_id(new)
                    lss.switch_global(WAITING)
                    # NMT reset communication of the shared ID: the moved one comes up at `new`
                    c.network.send_message(0x000, bytes([0x82, n["node_id"]]))
                    present_nodes(c.network, 0.2)
                    c.address = new
                    try:  # a beacon with its own key stores a new node-ID in a session only
                        c.unlock()
                    except RingdotError:
                        _move_back(c, lss, address, n["node_id"], new)
                        raise
                    if not lss.switch_selective(address):
                        raise DeviceError(f"recover: beacon {s} does not answer LSS at node {new}")
                    try:
                        lss.store()
                    finally:
                        lss.switch_global(WAITING)
                    c.lock()
                    moves.append({"serial": s, "old": n["node_id"], "new": new})
        finally:
            lss.close()
    lines = [f"beacon {m['serial']}: node-ID {m['old']} -> {m['new']} (stored)" for m in moves]
    lines.append(
        f"{len(moves)} beacon(s) moved; every beacon now answers alone at its node-ID"
        if moves
        else "no node-ID is shared by several beacons"
    )
    emit(args, {"moves": moves}, lines)
    return 0


# ------------------------------------------------------------------------------ register access


def _cmd_info(args: argparse.Namespace) -> int:
    with _client(args) as c:
        info = c.device_info()
        raw = c.read_many_raw(_readable_names())
        identity = {
            "vendor_id": c.read_raw("vendor_id"),
            "product_code": c.read_raw("product_code"),
            "revision": c.read_raw("revision"),
            "lss_serial": c.read_raw("lss_serial"),
            "heartbeat_ms": c.read_raw("heartbeat_time"),
            "error_register": c.read_raw("error_register"),
        }
    config = {n: format_value(_reg(n), raw[n]) for n in regmap.HOLDING if n in raw}
    inputs = {n: raw[n] for n in regmap.INPUT if n in raw}
    status_bits = [k for k, bit in regmap.ENUMS["status"].items() if inputs.get("status", 0) & bit]
    doc = {
        **info.as_dict(),
        "node_id": args.address,
        "identity": identity,
        "config": config,
        "inputs": inputs,
        "status_flags": status_bits,
    }
    lines = [
        f"node {args.address} on {args.can}: {info.product} (vendor 0x{identity['vendor_id']:08X},"
        f" product 0x{identity['product_code']:08X}, LSS serial {identity['lss_serial']:08x})",
        f"  firmware {info.fw_version_text}, config layout {info.config_layout_version}"
        f" (host expects {regmap.LAYOUT_VERSION}); heartbeat {identity['heartbeat_ms']} ms",
        f"  status: {', '.join(status_bits) or '-'}",
        "  config:",
        *[f"    {n:18s} {value_text(n, raw[n])}" for n in regmap.HOLDING if n in raw],
        "  counters and state:",
        *[f"    {n:26s} {inputs[n]}" for n in inputs],
    ]
    emit(args, doc, lines)
    return 0


def _cmd_get(args: argparse.Namespace) -> int:
    names = args.names or _readable_names()
    for n in names:
        _reg(n)
        if n not in co.REGISTER_OBJECTS:
            raise RingdotError(f"{n}: the CAN variant has no such register (RS-485 only)")
    with _client(args) as c:
        raw = c.read_many_raw(names)
    doc = {n: format_value(_reg(n), raw[n]) for n in names}
    emit(args, doc, [f"{n} = {value_text(n, raw[n])}" for n in names])
    return 0


def _cmd_set(args: argparse.Namespace) -> int:
    pairs = parse_assignments(args.assignments)
    for name, _ in pairs:
        if name not in co.REGISTER_OBJECTS:
            raise RingdotError(
                f"{name}: the CAN variant has no such register (node-IDs are set by LSS: "
                "`ringdot beacon commission`)"
            )
    with _client(args) as c:
        write_settings(c, pairs, apply=args.apply, save=args.save)
    report_settings(args, pairs)
    return 0


def _simple(action: str) -> Any:
    def run(args: argparse.Namespace) -> int:
        with _client(args) as c:
            if action == "identify":
                if not 1 <= args.seconds <= 60:
                    raise RingdotError(f"--seconds: expected 1..60, got {args.seconds}")
                c.identify(args.seconds)
            elif action == "reboot":
                c.reboot()
            elif action == "factory-reset":
                c.command("factory_reset_all" if args.all else "factory_reset")
            else:
                c.command(action)
        emit(
            args,
            {"address": args.address, "done": action},
            [f"node {args.address}: {action} done"],
        )
        return 0

    return run


HANDLERS = {
    "scan": _cmd_scan,
    "commission": _cmd_commission,
    "recover": _cmd_recover,
    "info": _cmd_info,
    "get": _cmd_get,
    "set": _cmd_set,
    "apply": _simple("apply"),
    "save": _simple("save"),
    "revert": _simple("revert"),
    "reboot": _simple("reboot"),
    "identify": _simple("identify"),
    "factory-reset": _simple("factory-reset"),
}
