"""Generator for everything derived from ``protocol/registers.yaml``.

Outputs:
- ``firmware/core/gen/registers.h``: C constants, enums, ``rd_config``, inline factory defaults and
  the prototypes of the helpers in ``firmware/core/gen/registers.c`` (validation, word access);
- ``host/src/ringdot/registers.py``: the same map as Python data for host tools;
- the register table inside ``protocol/SPEC.md`` between the ``registers:begin`` /
  ``registers:end`` markers.
"""

from __future__ import annotations

import json
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ringdot.errors import FormatError

SOURCE = "protocol/registers.yaml"
BANNER_TEXT = "generated from protocol/registers.yaml by ringdot.codegen.registers; do not edit"
SPEC_BEGIN = "<!-- registers:begin (generated from protocol/registers.yaml; do not edit) -->"
SPEC_END = "<!-- registers:end -->"

WORDS = {"u16": 1, "enum": 1, "u32": 2, "u48": 3, "u64": 4}
CTYPES = {"u8": ("uint8_t", 0xFF), "u16": ("uint16_t", 0xFFFF), "u64": ("uint64_t", (1 << 64) - 1)}
ACCESS = ("r", "rw", "w")


@dataclass
class RegisterSpec:
    """One register (or multi-register value) as read from the yaml."""

    name: str
    table: str
    address: int
    type: str
    unit: str
    doc: str
    access: str = "r"
    ctype: str | None = None
    min: int | None = None
    max: int | None = None
    also: list[int] = field(default_factory=list)
    enum: str | None = None
    default: int | None = None
    unlock: bool = False
    persisted: bool = False

    @property
    def count(self) -> int:
        return WORDS[self.type]

    @property
    def cname(self) -> str:
        return ("RD_HR_" if self.table == "holding" else "RD_IR_") + self.name.upper()


@dataclass
class RegisterMap:
    """The parsed and checked register map."""

    layout_version: int
    fw_major: int
    fw_minor: int
    unlock_key: int
    unlock_timeout_s: int
    clock_hz: int
    enums: dict[str, dict[str, int]]
    c_prefix: dict[str, str]
    holding: list[RegisterSpec]
    input: list[RegisterSpec]

    @property
    def config(self) -> list[RegisterSpec]:
        return [r for r in self.holding if r.persisted]

    @property
    def config_words(self) -> int:
        return sum(r.count for r in self.config)

    def accepted(self, r: RegisterSpec) -> list[int] | None:
        """Explicit list of accepted values (enum registers), else None (range + also)."""
        return sorted(self.enums[r.enum].values()) if r.type == "enum" and r.enum else None


def _need(d: dict, key: str, kind: type | tuple, where: str) -> Any:
    if key not in d:
        raise FormatError(SOURCE, where, f"missing field '{key}'")
    v = d[key]
    if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
        raise FormatError(SOURCE, f"{where}.{key}", f"expected {getattr(kind, '__name__', kind)}")
    return v


def _ident(s: Any, where: str) -> str:
    if not isinstance(s, str) or not s.isidentifier() or s.lower() != s:
        raise FormatError(SOURCE, where, f"expected a lower_snake_case identifier, got {s!r}")
    return s


def _parse_register(d: Any, table: str, i: int, enums: dict[str, dict[str, int]]) -> RegisterSpec:
    where = f"{table}[{i}]"
    if not isinstance(d, dict):
        raise FormatError(SOURCE, where, "expected a mapping")
    name = _ident(d.get("name"), f"{where}.name")
    where = f"{table}.{name}"
    known = set(RegisterSpec.__dataclass_fields__) - {"table"}
    for k in d:
        if k not in known:
            raise FormatError(SOURCE, f"{where}.{k}", f"unknown field (known: {sorted(known)})")
    r = RegisterSpec(
        name=name,
        table=table,
        address=_need(d, "address", int, where),
        type=_need(d, "type", str, where),
        unit=str(_need(d, "unit", (str, int), where)),
        doc=_need(d, "doc", str, where),
        access=d.get("access", "r"),
        ctype=d.get("ctype"),
        min=d.get("min"),
        max=d.get("max"),
        also=list(d.get("also", [])),
        enum=d.get("enum"),
        default=d.get("default"),
        unlock=bool(d.get("unlock", False)),
        persisted=bool(d.get("persisted", False)),
    )
    if r.type not in WORDS:
        raise FormatError(SOURCE, f"{where}.type", f"expected one of {sorted(WORDS)}")
    if not 0 <= r.address <= 0xFFFF - r.count + 1:
        raise FormatError(SOURCE, f"{where}.address", "expected 0..65535 (whole value inside)")
    if r.access not in ACCESS:
        raise FormatError(SOURCE, f"{where}.access", f"expected one of {ACCESS}")
    if table == "input" and r.access != "r":
        raise FormatError(SOURCE, f"{where}.access", "input registers are read-only ('r')")
    if r.type == "enum":
        if r.enum not in enums:
            raise FormatError(SOURCE, f"{where}.enum", f"expected one of {sorted(enums)}")
        vals = enums[r.enum].values()
        r.min = min(vals) if r.min is None else r.min
        r.max = max(vals) if r.max is None else r.max
    if table == "holding":
        for k in ("min", "max", "default"):
            if not isinstance(getattr(r, k), int):
                raise FormatError(SOURCE, f"{where}.{k}", "expected an integer")
        top = (1 << (16 * r.count)) - 1
        if not 0 <= r.min <= r.max <= top:
            raise FormatError(SOURCE, f"{where}.min", f"expected 0 <= min <= max <= {top}")
        if r.type == "enum" and r.enum != "command" and r.default not in enums[r.enum].values():
            raise FormatError(SOURCE, f"{where}.default", f"expected one of enum {r.enum}")
        if r.type != "enum" and not (r.min <= r.default <= r.max or r.default in r.also):
            if r.access != "w":
                raise FormatError(
                    SOURCE, f"{where}.default", "expected a value inside min..max/also"
                )
    if r.persisted:
        if r.ctype not in CTYPES:
            raise FormatError(SOURCE, f"{where}.ctype", f"expected one of {sorted(CTYPES)}")
        cmax = CTYPES[r.ctype][1]
        if max([r.max, *r.also]) > cmax:
            raise FormatError(SOURCE, f"{where}.max", f"does not fit ctype {r.ctype}")
    return r


def load(path: Path) -> RegisterMap:
    """Parse and check ``registers.yaml``; raise :class:`FormatError` naming the bad field."""
    try:
        d = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise FormatError(SOURCE, None, f"cannot read YAML: {e}") from e
    if not isinstance(d, dict):
        raise FormatError(SOURCE, None, "expected a mapping at the top level")
    enums_raw = _need(d, "enums", dict, "top")
    enums: dict[str, dict[str, int]] = {}
    for en, vals in enums_raw.items():
        _ident(en, f"enums.{en}")
        if not isinstance(vals, dict) or not vals:
            raise FormatError(SOURCE, f"enums.{en}", "expected a non-empty mapping name: value")
        for k, v in vals.items():
            _ident(k, f"enums.{en}.{k}")
            if not isinstance(v, int) or not 0 <= v <= 0xFFFF:
                raise FormatError(SOURCE, f"enums.{en}.{k}", "expected an integer 0..65535")
        enums[en] = dict(vals)
    fw = _need(d, "firmware_version", dict, "top")
    m = RegisterMap(
        layout_version=_need(d, "layout_version", int, "top"),
        fw_major=_need(fw, "major", int, "firmware_version"),
        fw_minor=_need(fw, "minor", int, "firmware_version"),
        unlock_key=_need(d, "unlock_key", int, "top"),
        unlock_timeout_s=_need(d, "unlock_timeout_s", int, "top"),
        clock_hz=_need(d, "clock_hz", int, "top"),
        enums=enums,
        c_prefix=dict(d.get("c_prefix", {})),
        holding=[],
        input=[],
    )
    for table in ("holding", "input"):
        regs = _need(d, table, list, "top")
        out = [_parse_register(x, table, i, enums) for i, x in enumerate(regs)]
        used: dict[int, str] = {}
        for r in out:
            for a in range(r.address, r.address + r.count):
                if a in used:
                    raise FormatError(SOURCE, f"{table}.{r.name}.address", f"overlaps {used[a]}")
                used[a] = r.name
        setattr(m, table, sorted(out, key=lambda r: r.address))
    names = [r.name for r in m.holding + m.input]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise FormatError(SOURCE, sorted(dup)[0], "register names must be unique across tables")
    # The persisted block must be contiguous from address 0: it is the EEPROM image.
    a = 0
    for r in m.config:
        if r.address != a:
            raise FormatError(
                SOURCE, f"holding.{r.name}.address", f"persisted block must continue at {a}"
            )
        a += r.count
    for r in m.holding:
        if r.unlock and not r.persisted:
            raise FormatError(
                SOURCE, f"holding.{r.name}.unlock", "only persisted registers are locked"
            )
    for req in ("unlock", "command", "identify_seconds"):
        if req not in names:
            raise FormatError(SOURCE, "holding", f"register '{req}' is required")
    return m


# ----------------------------------------------------------------------------------------------- C


def _c_comment(text: str, indent: str = "") -> list[str]:
    """A block comment wrapped to the 100-column limit (clang-format leaves it as is)."""
    lines = textwrap.wrap(text, width=96 - len(indent))
    out = [f"{indent}/* {lines[0]}"] + [f"{indent} * {ln}" for ln in lines[1:]]
    out[-1] += " */"
    if len(out[-1]) > 100:
        out[-1] = out[-1][:-3]
        out.append(f"{indent} */")
    return out


def _c_int(v: int) -> str:
    return f"UINT64_C({v})" if v > 0xFFFFFFFF else (f"{v}UL" if v > 0xFFFF else f"{v}u")


def _c_enum_lines(m: RegisterMap) -> list[str]:
    out = []
    for en, vals in m.enums.items():
        pre = m.c_prefix.get(en, en.upper())
        items = [f"RD_{pre}_{k.upper()} = {v}" for k, v in vals.items()]
        out.append(f"/* {en} */")
        one = "enum { " + ", ".join(items) + " };"
        if len(one) <= 100:
            out.append(one)
        else:  # the layout clang-format gives a long enum
            out += ["enum {", *(f"    {it}," for it in items[:-1]), f"    {items[-1]}", "};"]
    return out


def _c_check_expr(m: RegisterMap, r: RegisterSpec, v: str) -> str:
    acc = m.accepted(r)
    if acc is not None and acc != list(range(acc[0], acc[-1] + 1)):
        return " || ".join(f"{v} == {_c_int(x)}" for x in acc)
    if acc is not None:
        r = RegisterSpec(r.name, r.table, r.address, "u16", "", "", min=acc[0], max=acc[-1])
    parts = []
    if r.min > 0:
        parts.append(f"{v} >= {_c_int(r.min)}")
    if r.max < (1 << (16 * r.count)) - 1:
        parts.append(f"{v} <= {_c_int(r.max)}")
    cond = " && ".join(parts) if parts else "1"
    if r.also:
        cond = f"({cond})" + "".join(f" || {v} == {_c_int(x)}" for x in r.also)
    return cond


def _c_parts(m: RegisterMap) -> tuple[list[str], list[str]]:
    L: list[str] = [
        f"/* registers.h - {BANNER_TEXT}.",
        " *",
        " * Register map of the ringdot beacon (SPEC.md §7): addresses, ranges, flags, the",
        " * persisted configuration rd_config and helpers that move it to and from its register",
        " * words.",
        " */",
        "#ifndef RD_GEN_REGISTERS_H",
        "#define RD_GEN_REGISTERS_H",
        "",
        "#include <stdint.h>",
        "",
        f"#define RD_FW_VERSION_MAJOR {m.fw_major}u",
        f"#define RD_FW_VERSION_MINOR {m.fw_minor}u",
        f"#define RD_FW_VERSION {m.fw_major * 256 + m.fw_minor}u /* major * 256 + minor */",
        f"#define RD_CONFIG_LAYOUT_VERSION {m.layout_version}u",
        f"#define RD_UNLOCK_KEY 0x{m.unlock_key:04X}u",
        f"#define RD_UNLOCK_TIMEOUT_S {m.unlock_timeout_s}u",
        f"#define RD_REG_CLOCK_HZ {m.clock_hz}UL /* tick rate of tick-valued registers */",
        "",
        *_c_enum_lines(m),
        "",
        "/* Register flags */",
        "enum { RD_REG_F_READ = 1, RD_REG_F_WRITE = 2, RD_REG_F_UNLOCK = 4, "
        "RD_REG_F_PERSIST = 8 };",
        "",
    ]
    for table, regs in (
        ("Holding registers (FC 03, 06, 16)", m.holding),
        ("Input registers (FC 04)", m.input),
    ):
        L.append(f"/* {table} */")
        for r in regs:
            L += _c_comment(f"{r.name} ({r.type}, {r.count} word(s), unit {r.unit}): {r.doc}")
            L.append(f"#define {r.cname} 0x{r.address:04X}u")
            L.append(f"#define {r.cname}_COUNT {r.count}u")
            if r.table == "holding":
                L.append(f"#define {r.cname}_MIN {_c_int(r.min)}")
                L.append(f"#define {r.cname}_MAX {_c_int(r.max)}")
                L.append(f"#define {r.cname}_DEFAULT {_c_int(r.default)}")
        L.append("")
    last_in = m.input[-1]
    L += [
        "/* Size of the persisted block: holding 0 .. RD_CONFIG_WORDS-1 */",
        f"#define RD_CONFIG_WORDS {m.config_words}u",
        "/* Input registers are below this address */",
        f"#define RD_IR_END {last_in.address + last_in.count}u",
        "",
        "typedef struct rd_config {",
    ]
    for r in m.config:
        ct = CTYPES[r.ctype][0]
        L += _c_comment(f"{r.unit}: {r.doc}", "    ")
        L.append(f"    {ct} {r.name};")
    L += ["} rd_config;", ""]

    L += ["/* Factory defaults. */", "static inline void rd_config_defaults(rd_config *c) {"]
    for r in m.config:
        L.append(f"    c->{r.name} = {_c_int(r.default)};")
    L += ["}", ""]
    head = L
    L = []

    L += [
        "/* Flags (RD_REG_F_*) of holding address `addr`; 0 when the address is not mapped. */",
        "static inline uint8_t rd_hr_flags(uint16_t addr) {",
    ]
    groups: dict[int, list[int]] = {}
    for r in m.holding:
        f = 0
        f |= 1 if r.access in ("r", "rw") else 0
        f |= 2 if r.access in ("w", "rw") else 0
        f |= 4 if r.unlock else 0
        f |= 8 if r.persisted else 0
        groups.setdefault(f, []).extend(range(r.address, r.address + r.count))
    for f, addrs in groups.items():
        L.append(f"    if ({_c_ranges('addr', addrs)})")
        L.append(f"        return {f}u;")
    L += ["    return 0;", "}", ""]

    in_addrs = [a for r in m.input for a in range(r.address, r.address + r.count)]
    L += [
        "/* 1 if input register `addr` is mapped, else 0. */",
        "static inline uint8_t rd_ir_mapped(uint16_t addr) {",
        f"    return (uint8_t)({_c_ranges('addr', in_addrs)});",
        "}",
        "",
    ]
    L += [
        "/* Start address of the holding value containing `addr` (addr if unmapped). */",
        "static inline uint16_t rd_hr_start(uint16_t addr) {",
    ]
    for r in m.holding:
        if r.count > 1:
            L.append(f"    if (addr >= {r.address}u && addr < {r.address + r.count}u)")
            L.append(f"        return {r.address}u;")
    L += ["    return addr;", "}", ""]
    L += [
        "/* Number of registers of the holding value starting at `addr` (1 if unmapped). */",
        "static inline uint8_t rd_hr_count(uint16_t addr) {",
    ]
    for r in m.holding:
        if r.count > 1:
            L.append(f"    if (addr == {r.address}u)")
            L.append(f"        return {r.count}u;")
    L += ["    return 1;", "}", ""]

    L += [
        "/* Register word `addr` (< RD_CONFIG_WORDS) of a config; multi-word: high first. */",
        "static inline uint16_t rd_config_word(const rd_config *c, uint16_t addr) {",
        "    switch (addr) {",
    ]
    for r in m.config:
        for k in range(r.count):
            shift = 16 * (r.count - 1 - k)
            expr = f"c->{r.name}" if shift == 0 else f"(c->{r.name} >> {shift})"
            L.append(f"    case {r.address + k}u:")
            L.append(f"        return (uint16_t){expr};")
    L += ["    default:", "        return 0;", "    }", "}", ""]

    L += [
        "/* Store word `w` at config register `addr`. No range check: narrower fields keep",
        " * the low bits; check with rd_hr_value_ok() on the value's start address. */",
        "static inline void rd_config_set_word(rd_config *c, uint16_t addr, uint16_t w) {",
        "    switch (addr) {",
    ]
    for r in m.config:
        ct = CTYPES[r.ctype][0]
        for k in range(r.count):
            shift = 16 * (r.count - 1 - k)
            L.append(f"    case {r.address + k}u:")
            if r.count == 1:
                L.append(f"        c->{r.name} = ({ct})w;")
            else:
                mask = f"~(UINT64_C(0xFFFF) << {shift})" if shift else "~UINT64_C(0xFFFF)"
                val = f"((uint64_t)w << {shift})" if shift else "(uint64_t)w"
                L.append(f"        c->{r.name} = (c->{r.name} & {mask}) | {val};")
            L.append("        break;")
    L += ["    default:", "        break;", "    }", "}", ""]

    L += [
        "/* 1 if value `v` is accepted by holding register `addr` (range, enum, extra values),",
        " * else 0. Multi-word values: start address and whole value. Unmapped/read-only: 0. */",
        "static inline uint8_t rd_hr_value_ok(uint16_t addr, uint64_t v) {",
        "    switch (addr) {",
    ]
    for r in m.holding:
        if "w" not in r.access:
            continue
        L.append(f"    case {r.cname}:")
        L.append(f"        return (uint8_t)({_c_check_expr(m, r, 'v')});")
    L += ["    default:", "        return 0;", "    }", "}", ""]

    L += [
        "/* Value of config register (start address) `addr` widened to 64 bits. */",
        "static inline uint64_t rd_config_value(const rd_config *c, uint16_t addr) {",
        "    switch (addr) {",
    ]
    for r in m.config:
        L.append(f"    case {r.cname}:")
        L.append(f"        return c->{r.name};")
    L += ["    default:", "        return 0;", "    }", "}", ""]

    L += [
        "/* 1 if every field of a (loaded or staged) config is inside its register range. */",
        "static inline uint8_t rd_config_fields_ok(const rd_config *c) {",
    ]
    for r in m.config:
        L.append(f"    if (!rd_hr_value_ok({r.cname}, c->{r.name}))")
        L.append("        return 0;")
    L += ["    return 1;", "}", ""]
    return head, L


def render_c(m: RegisterMap) -> tuple[str, str]:
    """registers.h (constants, rd_config, inline defaults, prototypes) and registers.c."""
    head, defs = _c_parts(m)
    protos: list[str] = []
    comment: list[str] = []
    for line in defs:
        if line.startswith("/*") or line.startswith(" *"):
            comment.append(line)
        elif line.startswith("static inline "):
            protos += comment + [line[len("static inline ") :].replace(" {", ";"), ""]
            comment = []
    header = "\n".join(head + protos + ["#endif", ""])
    source = [
        f"/* registers.c - {BANNER_TEXT}.",
        " *",
        " * Register map helpers declared in registers.h (SPEC.md §7).",
        " */",
        '#include "registers.h"',
        "",
    ]
    body = [
        ln.replace("static inline ", "", 1) if ln.startswith("static inline ") else ln
        for ln in defs
    ]
    return header, "\n".join(source + body)


def _c_ranges(var: str, addrs: list[int]) -> str:
    addrs = sorted(addrs)
    runs: list[tuple[int, int]] = []
    for a in addrs:
        if runs and runs[-1][1] == a - 1:
            runs[-1] = (runs[-1][0], a)
        else:
            runs.append((a, a))
    parts = []
    for lo, hi in runs:
        if lo == hi:
            parts.append(f"{var} == {lo}u")
        elif lo == 0:
            parts.append(f"{var} <= {hi}u")
        else:
            parts.append(f"({var} >= {lo}u && {var} <= {hi}u)")
    return " || ".join(parts)


# ------------------------------------------------------------------------------------------ Python


def _q(s: str) -> str:
    """A Python string literal in the form ruff format writes (double quotes)."""
    return json.dumps(s, ensure_ascii=False)


def _py_dict(d: dict[str, int], indent: int) -> str:
    """A dict literal, one item per line with a trailing comma (stable under ruff format)."""
    pad = " " * (indent + 4)
    items = "".join(f"{pad}{_q(k)}: {v},\n" for k, v in d.items())
    return "{\n" + items + " " * indent + "}"


def render_python(m: RegisterMap) -> str:
    L = [
        "# ruff: noqa: E501",
        f"# {BANNER_TEXT}",
        '"""Beacon register map as data.',
        "",
        "``HOLDING`` and ``INPUT`` map a register name to its :class:`Register`;",
        "``REGISTERS`` holds both.",
        "Multi-register values (``count`` > 1) are sent high word first.",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "from dataclasses import dataclass",
        "",
        f"LAYOUT_VERSION = {m.layout_version}",
        f"FW_VERSION_MAJOR = {m.fw_major}",
        f"FW_VERSION_MINOR = {m.fw_minor}",
        f"FW_VERSION = {m.fw_major * 256 + m.fw_minor}",
        f"UNLOCK_KEY = 0x{m.unlock_key:04X}",
        f"UNLOCK_TIMEOUT_S = {m.unlock_timeout_s}",
        f"CLOCK_HZ = {m.clock_hz}",
        f"CONFIG_WORDS = {m.config_words}",
        "",
        "ENUMS: dict[str, dict[str, int]] = {",
    ]
    for en, vals in m.enums.items():
        L.append(f"    {_q(en)}: {_py_dict(vals, 4)},")
    L += [
        "}",
        'COMMANDS: dict[str, int] = ENUMS["command"]',
        "",
        "",
        "@dataclass(frozen=True)",
        "class Register:",
        '    """One register or multi-register value of the beacon."""',
        "",
        "    name: str",
        "    table: str  # 'holding' (FC 03/06/16) or 'input' (FC 04)",
        "    address: int",
        "    count: int  # number of 16-bit registers",
        "    type: str  # u16, u32, u48 or enum",
        "    unit: str",
        "    min: int | None",
        "    max: int | None",
        "    also: tuple[int, ...]  # accepted values outside min..max",
        "    default: int | None",
        "    access: str  # r, rw or w",
        "    unlock: bool  # writes need the unlock key",
        "    persisted: bool  # part of the saved config",
        "    enum: dict[str, int] | None",
        "    doc: str",
        "",
        "    def accepts(self, value: int) -> bool:",
        '        """True if a write of ``value`` passes the beacon\'s range check."""',
        "        if self.enum is not None:",
        "            return value in self.enum.values()",
        "        assert self.min is not None and self.max is not None",
        "        return self.min <= value <= self.max or value in self.also",
        "",
        "    def to_words(self, value: int) -> list[int]:",
        '        """Register words of ``value``, high word first."""',
        "        if not 0 <= value < 1 << (16 * self.count):",
        '            raise ValueError(f"{self.name}: {value} does not fit {self.count} words")',
        "        n = self.count",
        "        return [(value >> (16 * (n - 1 - k))) & 0xFFFF for k in range(n)]",
        "",
        "    def from_words(self, words: list[int]) -> int:",
        '        """Value from its register words, high word first."""',
        "        if len(words) != self.count:",
        '            raise ValueError(f"{self.name}: expected {self.count} words")',
        "        v = 0",
        "        for w in words:",
        "            v = (v << 16) | (w & 0xFFFF)",
        "        return v",
        "",
        "",
    ]
    for table, regs in (("HOLDING", m.holding), ("INPUT", m.input)):
        L.append(f"{table}: dict[str, Register] = {{")
        for r in regs:
            enum = _py_dict(m.enums[r.enum], 8) if r.enum else "None"
            L += [
                f"    {_q(r.name)}: Register(",
                f"        name={_q(r.name)},",
                f"        table={_q(r.table)},",
                f"        address={r.address},",
                f"        count={r.count},",
                f"        type={_q(r.type)},",
                f"        unit={_q(r.unit)},",
                f"        min={r.min!r},",
                f"        max={r.max!r},",
                f"        also={tuple(r.also)!r},",
                f"        default={r.default!r},",
                f"        access={_q(r.access)},",
                f"        unlock={r.unlock!r},",
                f"        persisted={r.persisted!r},",
                f"        enum={enum},",
                f"        doc={_q(r.doc)},",
                "    ),",
            ]
        L += ["}", ""]
    L += [
        "REGISTERS: dict[str, Register] = {**HOLDING, **INPUT}",
        "",
        "",
        "def defaults() -> dict[str, int]:",
        '    """Factory values of the persisted configuration, by register name."""',
        "    return {r.name: r.default for r in HOLDING.values() if r.persisted}  # type: ignore",
        "",
    ]
    return "\n".join(L)


# -------------------------------------------------------------------------------------------- SPEC


def _fmt_range(m: RegisterMap, r: RegisterSpec) -> str:
    if r.table == "input":
        return ""
    if r.enum:
        return ", ".join(f"{v} {k}" for k, v in m.enums[r.enum].items())
    s = f"{r.min}..{r.max}"
    if r.also:
        s += ", " + ", ".join(str(a) for a in r.also)
    return s


def render_spec_table(m: RegisterMap) -> str:
    L = [SPEC_BEGIN, "", "Holding registers (FC 03 read; FC 06 / 16 write):", ""]
    L.append(
        "| address | name | words | type | unit | range / values | default | access | lock | saved "
        "| meaning |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in m.holding:
        L.append(
            f"| {r.address} (0x{r.address:04X}) | `{r.name}` | {r.count} | {r.type} | {r.unit} | "
            f"{_fmt_range(m, r)} | {r.default} | {r.access} | {'yes' if r.unlock else ''} | "
            f"{'yes' if r.persisted else ''} | {r.doc} |"
        )
    L += ["", "Input registers (FC 04 read only):", ""]
    L.append("| address | name | words | unit | meaning |")
    L.append("|---|---|---|---|---|")
    for r in m.input:
        L.append(
            f"| {r.address} (0x{r.address:04X}) | `{r.name}` | {r.count} | {r.unit} | {r.doc} |"
        )
    L += ["", "Enumerations:", ""]
    for en, vals in m.enums.items():
        L.append(f"- `{en}`: " + ", ".join(f"{v} = `{k}`" for k, v in vals.items()))
    L += [
        "",
        f"Constants: unlock key 0x{m.unlock_key:04X}, unlock timeout {m.unlock_timeout_s} s, "
        f"config layout version {m.layout_version}, firmware version {m.fw_major}.{m.fw_minor} "
        f"(`fw_version` = {m.fw_major * 256 + m.fw_minor}), tick = 1/{m.clock_hz} s.",
        "",
        SPEC_END,
    ]
    return "\n".join(L)


def spec_with_table(spec_text: str, table: str) -> str | None:
    """SPEC.md text with the generated block replaced, or None if the markers are absent."""
    i = spec_text.find(SPEC_BEGIN)
    j = spec_text.find(SPEC_END)
    if i < 0 or j < i:
        return None
    return spec_text[:i] + table + spec_text[j + len(SPEC_END) :]


def outputs(root: Path) -> list[tuple[Path, str]]:
    """Files generated from protocol/registers.yaml and their exact content."""
    m = load(root / SOURCE)
    header, source = render_c(m)
    out = [
        (root / "firmware/core/gen/registers.h", header),
        (root / "firmware/core/gen/registers.c", source),
        (root / "host/src/ringdot/registers.py", render_python(m)),
    ]
    spec = root / "protocol/SPEC.md"
    if spec.exists():
        new = spec_with_table(spec.read_text(), render_spec_table(m))
        if new is not None:
            out.append((spec, new))
    return out
