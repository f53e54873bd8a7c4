"""Generator of the CANopen object dictionary from ``protocol/registers.yaml`` (``canopen``).

One list of objects (:func:`objects`) gives three files, so the firmware, the EDS and the host
agree by construction:

* ``firmware/core/gen/canopen_od.h`` / ``.c``: ``rd_od_find()``, a switch that the CANopen node
  (firmware/core/canopen_sdo.c) asks for the kind, access, size and data type of index:sub-index;
* ``protocol/gen/beacon.eds``: the electronic data sheet (CiA 306) that CANopen tools import;
* ``host/src/ringdot/canopen_objects.py``: the same objects as data for ``ringdot beacon --can``.

Standard objects (CiA 301): 0x1000 device type, 0x1001 error register, 0x1008 device name, 0x100A
software version, 0x1014 EMCY COB-ID, 0x1017 producer heartbeat time, 0x1018 identity (sub 4 =
low 32 bits of the beacon serial), 0x1200 SDO server parameter. Manufacturer objects: every
register of the yaml not in ``canopen.exclude`` (holding at ``holding_base`` + address, input at
``input_base`` + address, one object per value, little-endian), and the credentials objects at
``credentials_base`` (nonce, unlock response, set key; the same tags as FC 65, SPEC §8.9).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from ringdot.codegen import registers as regs
from ringdot.errors import FormatError

SOURCE = regs.SOURCE
BANNER = "generated from protocol/registers.yaml by ringdot.codegen.canopen; do not edit"

# CiA 301 data type codes
BOOLEAN, UNSIGNED8, UNSIGNED16, UNSIGNED32 = 0x01, 0x05, 0x06, 0x07
VISIBLE_STRING, OCTET_STRING, UNSIGNED48, UNSIGNED64 = 0x09, 0x0A, 0x19, 0x1B
TYPE_BY_WORDS = {1: UNSIGNED16, 2: UNSIGNED32, 3: UNSIGNED48, 4: UNSIGNED64}
# short C names (RD_OD_T_*)
TYPE_NAMES = {
    UNSIGNED8: "U8",
    UNSIGNED16: "U16",
    UNSIGNED32: "U32",
    VISIBLE_STRING: "STRING",
    OCTET_STRING: "OCTETS",
    UNSIGNED48: "U48",
    UNSIGNED64: "U64",
}
KINDS = ("const", "holding", "input", "special")
# Objects whose value the node computes (C enum RD_OD_SP_*).
SPECIALS = (
    "error_register",
    "device_name",
    "sw_version",
    "emcy_cobid",
    "heartbeat_time",
    "lss_serial",
    "sdo_rx_cobid",
    "sdo_tx_cobid",
    "nonce",
    "unlock_response",
    "set_key",
)
ACCESS_BITS = {"ro": 1, "const": 1, "wo": 2, "rw": 3}


@dataclass(frozen=True)
class CoObject:
    """One CANopen object (a VAR, or one sub-index of a RECORD)."""

    index: int
    sub: int
    ident: str  # lower_snake_case: the register name for register objects
    name: str  # EDS ParameterName
    datatype: int
    size: int  # bytes (the maximum for strings)
    access: str  # ro | wo | rw | const
    kind: str  # const | holding | input | special
    arg: int = 0  # constant value, register address or index into SPECIALS
    default: int | str | None = None
    low: int | None = None
    high: int | None = None
    record: str | None = None  # name of the record this sub-index belongs to


@dataclass(frozen=True)
class CanopenConfig:
    vendor_id: int
    product_code: int
    revision: int
    device_name: str
    sw_version: str
    holding_base: int
    input_base: int
    credentials_base: int
    heartbeat_ms: int
    sdo_timeout_ms: int
    exclude: tuple[str, ...]


def load_config(root: Path, m: regs.RegisterMap) -> CanopenConfig:
    d = yaml.safe_load((root / SOURCE).read_text()).get("canopen")
    if not isinstance(d, dict):
        raise FormatError(SOURCE, "canopen", "missing the canopen block")

    def need(key: str, kind: type = int) -> object:
        v = d.get(key)
        if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
            raise FormatError(SOURCE, f"canopen.{key}", f"expected {kind.__name__}")
        return v

    names = {r.name for r in m.holding + m.input}
    exclude = tuple(need("exclude", list))
    for n in exclude:
        if n not in names:
            raise FormatError(SOURCE, "canopen.exclude", f"unknown register {n!r}")
    cfg = CanopenConfig(
        vendor_id=need("vendor_id"),
        product_code=need("product_code"),
        revision=(m.fw_major << 16) | m.fw_minor,
        device_name=need("device_name", str),
        sw_version=f"{m.fw_major}.{m.fw_minor}",
        holding_base=need("holding_base"),
        input_base=need("input_base"),
        credentials_base=need("credentials_base"),
        heartbeat_ms=need("heartbeat_ms"),
        sdo_timeout_ms=need("sdo_timeout_ms"),
        exclude=exclude,
    )
    for key in ("vendor_id", "product_code"):
        if not 0 <= getattr(cfg, key) <= 0xFFFFFFFF:
            raise FormatError(SOURCE, f"canopen.{key}", "expected a 32-bit value")
    if not 0 <= cfg.heartbeat_ms <= 0xFFFF:
        raise FormatError(SOURCE, "canopen.heartbeat_ms", "expected 0..65535")
    return cfg


def _register_object(cfg: CanopenConfig, r: regs.RegisterSpec, m: regs.RegisterMap) -> CoObject:
    base = cfg.holding_base if r.table == "holding" else cfg.input_base
    access = "ro" if r.table == "input" else {"rw": "rw", "w": "wo", "r": "ro"}[r.access]
    low = high = None
    if r.table == "holding" and not r.also:
        low, high = r.min, r.max
    return CoObject(
        index=base + r.address,
        sub=0,
        ident=r.name,
        name=r.name,
        datatype=TYPE_BY_WORDS[r.count],
        size=2 * r.count,
        access=access,
        kind=r.table,
        arg=r.address,
        default=r.default if r.table == "holding" and r.access != "w" else None,
        low=low,
        high=high,
    )


def objects(root: Path) -> tuple[CanopenConfig, list[CoObject]]:
    """The configuration and every object, sorted by (index, sub)."""
    m = regs.load(root / SOURCE)
    cfg = load_config(root, m)
    sp = {n: i for i, n in enumerate(SPECIALS)}

    def special(index: int, sub: int, ident: str, name: str, dt: int, size: int, access: str, **kw):
        return CoObject(index, sub, ident, name, dt, size, access, "special", sp[ident], **kw)

    def const(index: int, sub: int, ident: str, name: str, dt: int, value: int, **kw):
        size = {UNSIGNED8: 1, UNSIGNED16: 2, UNSIGNED32: 4}[dt]
        return CoObject(index, sub, ident, name, dt, size, "ro", "const", value, value, **kw)

    ident_rec = "Identity object"
    sdo_rec = "Server SDO parameter"
    out = [
        const(0x1000, 0, "device_type", "Device type", UNSIGNED32, 0),
        special(0x1001, 0, "error_register", "Error register", UNSIGNED8, 1, "ro", default=0),
        special(
            0x1008,
            0,
            "device_name",
            "Manufacturer device name",
            VISIBLE_STRING,
            len(cfg.device_name),
            "const",
            default=cfg.device_name,
        ),
        special(
            0x100A,
            0,
            "sw_version",
            "Manufacturer software version",
            VISIBLE_STRING,
            len(cfg.sw_version),
            "const",
            default=cfg.sw_version,
        ),
        special(
            0x1014, 0, "emcy_cobid", "COB-ID EMCY", UNSIGNED32, 4, "ro", default="$NODEID+0x80"
        ),
        special(
            0x1017,
            0,
            "heartbeat_time",
            "Producer heartbeat time",
            UNSIGNED16,
            2,
            "rw",
            default=cfg.heartbeat_ms,
        ),
        const(
            0x1018,
            0,
            "identity_count",
            "Highest sub-index supported",
            UNSIGNED8,
            4,
            record=ident_rec,
        ),
        const(0x1018, 1, "vendor_id", "Vendor-ID", UNSIGNED32, cfg.vendor_id, record=ident_rec),
        const(
            0x1018,
            2,
            "product_code",
            "Product code",
            UNSIGNED32,
            cfg.product_code,
            record=ident_rec,
        ),
        const(0x1018, 3, "revision", "Revision number", UNSIGNED32, cfg.revision, record=ident_rec),
        special(
            0x1018,
            4,
            "lss_serial",
            "Serial number",
            UNSIGNED32,
            4,
            "ro",
            default=0,
            record=ident_rec,
        ),
        const(
            0x1200,
            0,
            "sdo_server_count",
            "Highest sub-index supported",
            UNSIGNED8,
            2,
            record=sdo_rec,
        ),
        special(
            0x1200,
            1,
            "sdo_rx_cobid",
            "COB-ID client to server",
            UNSIGNED32,
            4,
            "ro",
            default="$NODEID+0x600",
            record=sdo_rec,
        ),
        special(
            0x1200,
            2,
            "sdo_tx_cobid",
            "COB-ID server to client",
            UNSIGNED32,
            4,
            "ro",
            default="$NODEID+0x580",
            record=sdo_rec,
        ),
    ]
    for r in m.holding + m.input:
        if r.name not in cfg.exclude:
            out.append(_register_object(cfg, r, m))
    cb = cfg.credentials_base
    out += [
        special(cb + 0, 0, "nonce", "nonce", OCTET_STRING, 8, "ro"),
        special(cb + 1, 0, "unlock_response", "unlock_response", OCTET_STRING, 8, "wo"),
        special(cb + 2, 0, "set_key", "set_key", OCTET_STRING, 24, "wo"),
    ]
    out.sort(key=lambda o: (o.index, o.sub))
    seen: dict[tuple[int, int], str] = {}
    for o in out:
        if (o.index, o.sub) in seen:
            raise FormatError(
                SOURCE, "canopen", f"{o.ident} and {seen[o.index, o.sub]} share 0x{o.index:04X}"
            )
        if o.kind != "const" and not 0x1000 <= o.index <= 0x5FFF:
            raise FormatError(
                SOURCE, "canopen", f"{o.ident}: index 0x{o.index:04X} outside 0x1000..0x5FFF"
            )
        seen[o.index, o.sub] = o.ident
    return cfg, out


def _groups(objs: list[CoObject]) -> list[list[CoObject]]:
    """Objects grouped by index (a record's sub-indexes together)."""
    groups: dict[int, list[CoObject]] = {}
    for o in objs:
        groups.setdefault(o.index, []).append(o)
    return [groups[i] for i in sorted(groups)]


# ----------------------------------------------------------------------------------------------- C


def render_c(cfg: CanopenConfig, objs: list[CoObject]) -> tuple[str, str]:
    biggest = max(o.size for o in objs)
    h = [
        f"/* canopen_od.h - {BANNER}.",
        " *",
        " * The object dictionary of the CAN beacon: identity constants and rd_od_find(), which",
        " * tells the SDO server (canopen_sdo.c) what an index:sub-index is and where its value",
        " * lives.",
        " */",
        "#ifndef RD_GEN_CANOPEN_OD_H",
        "#define RD_GEN_CANOPEN_OD_H",
        "",
        "#include <stdint.h>",
        "",
        f"#define RD_CO_VENDOR_ID 0x{cfg.vendor_id:08X}UL",
        f"#define RD_CO_PRODUCT_CODE 0x{cfg.product_code:08X}UL",
        f"#define RD_CO_REVISION 0x{cfg.revision:08X}UL /* firmware major << 16 | minor */",
        f'#define RD_CO_DEVICE_NAME "{cfg.device_name}"',
        f'#define RD_CO_SW_VERSION "{cfg.sw_version}"',
        f"#define RD_CO_HEARTBEAT_MS {cfg.heartbeat_ms}u /* default of 0x1017 */",
        f"#define RD_CO_SDO_TIMEOUT_MS {cfg.sdo_timeout_ms}u",
        f"#define RD_CO_OD_MAX_SIZE {biggest}u /* bytes of the largest object */",
        f"#define RD_CO_HOLDING_BASE 0x{cfg.holding_base:04X}u",
        f"#define RD_CO_INPUT_BASE 0x{cfg.input_base:04X}u",
        "",
        "/* where an object's value lives */",
        "enum { RD_OD_CONST = 0, RD_OD_HOLDING = 1, RD_OD_INPUT = 2, RD_OD_SPECIAL = 3 };",
        "/* access bits: RD_OD_RO, RD_OD_WO, RD_OD_RW = read | write */",
        "enum { RD_OD_RO = 1, RD_OD_WO = 2, RD_OD_RW = 3 };",
        "/* objects the node computes (kind RD_OD_SPECIAL, arg) */",
        "enum {",
    ]
    h += [f"    RD_OD_SP_{n.upper()} = {i}," for i, n in enumerate(SPECIALS)]
    h[-1] = h[-1].rstrip(",")
    h += [
        "};",
        "/* CiA 301 data types used */",
        "enum {",
    ]
    types = sorted({o.datatype for o in objs})
    h += [f"    RD_OD_T_{TYPE_NAMES[t]} = 0x{t:02X}," for t in types]
    h[-1] = h[-1].rstrip(",")
    h += [
        "};",
        "",
        "typedef struct rd_od_entry {",
        "    uint32_t arg;   /* constant value, register address or RD_OD_SP_* */",
        "    uint8_t kind;   /* RD_OD_CONST .. RD_OD_SPECIAL */",
        "    uint8_t access; /* RD_OD_RO, RD_OD_WO or RD_OD_RW */",
        "    uint8_t size;   /* bytes (strings: the maximum) */",
        "    uint8_t type;   /* RD_OD_T_* */",
        "} rd_od_entry;",
        "",
        "enum { RD_OD_NO_OBJECT = 0, RD_OD_FOUND = 1, RD_OD_NO_SUB = 2 };",
        "",
        "/* Look up index:sub. RD_OD_FOUND fills *e; RD_OD_NO_SUB: the index exists, the sub-index",
        " * does not; RD_OD_NO_OBJECT: no such index. */",
        "uint8_t rd_od_find(uint16_t index, uint8_t sub, rd_od_entry *e);",
        "",
        "#endif",
        "",
    ]
    kind_c = {k: f"RD_OD_{k.upper()}" for k in KINDS}

    def row(o: CoObject) -> str:
        acc = {1: "RD_OD_RO", 2: "RD_OD_WO", 3: "RD_OD_RW"}[ACCESS_BITS[o.access]]
        arg = f"RD_OD_SP_{SPECIALS[o.arg].upper()}" if o.kind == "special" else f"0x{o.arg:X}u"
        t = TYPE_NAMES[o.datatype]
        return (
            f"    /* {o.ident} */\n"
            f"    {{0x{o.index:04X}u, {o.sub}u, {kind_c[o.kind]}, {acc}, {o.size}u, RD_OD_T_{t}, "
            f"{arg}}},"
        )

    c = [
        f"/* canopen_od.c - {BANNER}.",
        " *",
        " * One table row per object, sorted by index and sub-index: smaller than a switch on the",
        " * ATmega328P, whose flash is the scarce resource of the CAN variant.",
        " */",
        '#include "canopen_od.h"',
        "",
        "typedef struct rd_od_row {",
        "    uint16_t index;",
        "    uint8_t sub, kind, access, size, type;",
        "    uint32_t arg;",
        "} rd_od_row;",
        "",
        "static const rd_od_row rd_od_rows[] = {",
        *[row(o) for o in objs],
        "};",
        "",
        "uint8_t rd_od_find(uint16_t index, uint8_t sub, rd_od_entry *e) {",
        "    uint8_t seen = RD_OD_NO_OBJECT;",
        "    for (uint8_t i = 0; i < sizeof rd_od_rows / sizeof rd_od_rows[0]; i++) {",
        "        const rd_od_row *r = &rd_od_rows[i];",
        "        if (r->index != index)",
        "            continue;",
        "        seen = RD_OD_NO_SUB;",
        "        if (r->sub == sub) {",
        "            e->arg = r->arg;",
        "            e->kind = r->kind;",
        "            e->access = r->access;",
        "            e->size = r->size;",
        "            e->type = r->type;",
        "            return RD_OD_FOUND;",
        "        }",
        "    }",
        "    return seen;",
        "}",
        "",
    ]
    return "\n".join(h), "\n".join(c)


# --------------------------------------------------------------------------------------------- EDS


def _eds_value(v: int | str | None, dt: int) -> str:
    if v is None:
        return "0" if dt not in (VISIBLE_STRING, OCTET_STRING) else ""
    if isinstance(v, str):
        return v
    return f"0x{v:X}" if v > 9 else str(v)


def _eds_var(section: str, o: CoObject, name: str) -> list[str]:
    lines = [
        f"[{section}]",
        f"ParameterName={name}",
        "ObjectType=0x7",
        f"DataType=0x{o.datatype:04X}",
        f"AccessType={o.access}",
    ]
    if o.access != "wo":
        lines.append(f"DefaultValue={_eds_value(o.default, o.datatype)}")
    if o.low is not None:
        lines += [
            f"LowLimit={_eds_value(o.low, o.datatype)}",
            f"HighLimit={_eds_value(o.high, o.datatype)}",
        ]
    lines += ["PDOMapping=0", ""]
    return lines


def render_eds(cfg: CanopenConfig, objs: list[CoObject]) -> str:
    """CiA 306 electronic data sheet; dates are fixed so the file only changes with its source."""
    groups = _groups(objs)
    mandatory = [g for g in groups if g[0].index in (0x1000, 0x1001, 0x1018)]
    optional = [g for g in groups if g[0].index < 0x2000 and g not in mandatory]
    manufacturer = [g for g in groups if g[0].index >= 0x2000]
    L = [
        f"; {BANNER}",
        "[FileInfo]",
        "FileName=beacon.eds",
        "FileVersion=1",
        "FileRevision=0",
        "EDSVersion=4.0",
        f"Description={cfg.device_name}: staged configuration, commands and status as SDO objects",
        "CreationTime=12:00AM",
        "CreationDate=01-01-2026",
        "CreatedBy=ringdot.codegen.canopen",
        "ModificationTime=12:00AM",
        "ModificationDate=01-01-2026",
        "ModifiedBy=ringdot.codegen.canopen",
        "",
        "[DeviceInfo]",
        "VendorName=ringdot",
        f"VendorNumber=0x{cfg.vendor_id:X}",
        f"ProductName={cfg.device_name}",
        f"ProductNumber=0x{cfg.product_code:X}",
        f"RevisionNumber=0x{cfg.revision:X}",
        "OrderCode=",
    ]
    for kbit in (10, 20, 50, 125, 250, 500, 800, 1000):
        L.append(f"BaudRate_{kbit}={1 if kbit in (125, 250, 500) else 0}")
    L += [
        "SimpleBootUpMaster=0",
        "SimpleBootUpSlave=1",
        "Granularity=0",
        "DynamicChannelsSupported=0",
        "CompactPDO=0",
        "GroupMessaging=0",
        "NrOfRXPDO=0",
        "NrOfTXPDO=0",
        "LSS_Supported=1",
        "",
        "[DummyUsage]",
    ]
    L += [f"Dummy{i:04X}=0" for i in range(1, 8)]
    L += ["", "[Comments]", "Lines=0", ""]
    for title, part in (
        ("MandatoryObjects", mandatory),
        ("OptionalObjects", optional),
        ("ManufacturerObjects", manufacturer),
    ):
        L += [f"[{title}]", f"SupportedObjects={len(part)}"]
        L += [f"{i}=0x{g[0].index:04X}" for i, g in enumerate(part, 1)]
        L.append("")
        for g in part:
            o = g[0]
            if o.record is None:
                L += _eds_var(f"{o.index:04X}", o, o.name)
                continue
            L += [
                f"[{o.index:04X}]",
                f"ParameterName={o.record}",
                "ObjectType=0x9",
                f"SubNumber={len(g)}",
                "",
            ]
            for s in g:
                L += _eds_var(f"{s.index:04X}sub{s.sub}", s, s.name)
    return "\n".join(L)


# ------------------------------------------------------------------------------------------ Python


def render_python(cfg: CanopenConfig, objs: list[CoObject]) -> str:
    q = json.dumps  # double-quoted, as ruff format writes Python strings
    L = [
        "# ruff: noqa: E501",
        f"# {BANNER}",
        '"""The CANopen object dictionary of the CAN beacon as data (the same objects as',
        "protocol/gen/beacon.eds and the firmware's rd_od_find()).",
        "",
        "``OBJECTS`` maps an object's identifier (for register objects: the register name) to its",
        ":class:`CoObject`; ``REGISTER_OBJECTS`` holds only the register objects.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "from dataclasses import dataclass",
        "",
        f"VENDOR_ID = 0x{cfg.vendor_id:08X}",
        f"PRODUCT_CODE = 0x{cfg.product_code:08X}",
        f"REVISION = 0x{cfg.revision:08X}",
        f"DEVICE_NAME = {json.dumps(cfg.device_name)}",
        f"HEARTBEAT_MS = {cfg.heartbeat_ms}",
        f"HOLDING_BASE = 0x{cfg.holding_base:04X}",
        f"INPUT_BASE = 0x{cfg.input_base:04X}",
        f"CREDENTIALS_BASE = 0x{cfg.credentials_base:04X}",
        "",
        "",
        "@dataclass(frozen=True)",
        "class CoObject:",
        '    """One object: index, sub-index, CiA 301 data type, size in bytes, access, and the',
        '    register it shows (kind ``holding``/``input``) or ``const``/``special``."""',
        "",
        "    ident: str",
        "    index: int",
        "    subindex: int",
        "    datatype: int",
        "    size: int",
        "    access: str",
        "    kind: str",
        "",
        "",
        "OBJECTS: dict[str, CoObject] = {",
    ]
    for o in objs:
        L.append(
            f"    {q(o.ident)}: CoObject({q(o.ident)}, 0x{o.index:04X}, {o.sub}, "
            f"0x{o.datatype:02X}, {o.size}, {q(o.access)}, {q(o.kind)}),"
        )
    L += [
        "}",
        "REGISTER_OBJECTS: dict[str, CoObject] = {",
        '    k: o for k, o in OBJECTS.items() if o.kind in ("holding", "input")',
        "}",
        "",
    ]
    return "\n".join(L)


def outputs(root: Path) -> list[tuple[Path, str]]:
    cfg, objs = objects(root)
    header, source = render_c(cfg, objs)
    return [
        (root / "firmware/core/gen/canopen_od.h", header),
        (root / "firmware/core/gen/canopen_od.c", source),
        (root / "protocol/gen/beacon.eds", render_eds(cfg, objs)),
        (root / "host/src/ringdot/canopen_objects.py", render_python(cfg, objs)),
    ]
