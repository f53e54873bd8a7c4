"""``site.yaml`` (docs/formats.md; the model and an example are in :mod:`ringdot.site`).

Reader rules: the YAML rules of :mod:`ringdot.formats._yaml` (at most 512 KiB, no aliases, no
duplicate keys, at most 32 levels, integers of at most 64 digits, UTF-8), then every field is
checked: unknown keys are refused, numbers must be finite, ids unique and below ``2^bits``, bus
addresses unique and 1..247, geometry diameters ordered. Every refusal reads
``file:line: field: expected ...`` with the line of the offending field.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

import numpy as np
import yaml

from ringdot.errors import FormatError
from ringdot.fileio import write_text
from ringdot.formats._text import show as _show
from ringdot.formats._yaml import line_of, load_yaml
from ringdot.site import (
    CODINGS,
    HEADERS,
    LED_KEYS,
    Beacon,
    Geometry,
    PassiveLight,
    ProtocolDefaults,
    Site,
)


class _Checker:
    """Field validation with messages naming the file and the field path."""

    def __init__(self, source: str, doc: Any) -> None:
        self.source = source
        self.doc = doc

    def fail(self, where: str, expected: str) -> FormatError:
        what = f"{where}: expected {expected}" if where else f"expected {expected}"
        return FormatError(self.source, line_of(self.doc, where), what)

    def mapping(
        self, val: Any, where: str, allowed: set[str], required: Iterable[str] = ()
    ) -> dict:
        if not isinstance(val, dict):
            raise self.fail(where, f"a mapping, got {_show(val)}")
        for key in val:
            if key not in allowed:
                raise self.fail(
                    f"{where}.{key}" if where else str(key),
                    f"one of the keys {', '.join(sorted(allowed))}",
                )
        for key in required:
            if key not in val:
                raise self.fail(f"{where}.{key}" if where else key, "this field (required)")
        return val

    def number(self, val: Any, where: str, positive: bool = False) -> float:
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise self.fail(where, f"a finite number, got {_show(val)}")
        if positive and val <= 0:
            raise self.fail(where, f"a positive number, got {_show(val)}")
        return float(val)

    def integer(self, val: Any, where: str, lo: int, hi: int) -> int:
        if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
            raise self.fail(where, f"an integer {lo}..{hi}, got {_show(val)}")
        return int(val)

    def vector3(self, val: Any, where: str, unit: bool = False) -> np.ndarray:
        if not isinstance(val, (list, tuple)) or len(val) != 3:
            raise self.fail(where, f"a list of 3 numbers [x, y, z], got {_show(val)}")
        vec = np.array([self.number(v, f"{where}[{i}]") for i, v in enumerate(val)])
        if unit:
            n = float(np.linalg.norm(vec))
            if n == 0:
                raise self.fail(where, "a non-zero direction vector")
            vec = vec / n
        return vec

    def choice(self, val: Any, where: str, options: tuple[str, ...]) -> str:
        if val not in options:
            raise self.fail(where, f"one of {', '.join(options)}, got {_show(val)}")
        return str(val)


def _geometry(ck: _Checker, val: Any, where: str, base: Geometry) -> Geometry:
    ck.mapping(val, where, {"dot_diameter", "ring_inner", "ring_outer", "normal"})
    g = replace(
        base,
        dot_diameter=ck.number(val["dot_diameter"], f"{where}.dot_diameter", positive=True)
        if "dot_diameter" in val
        else base.dot_diameter,
        ring_inner=ck.number(val["ring_inner"], f"{where}.ring_inner", positive=True)
        if "ring_inner" in val
        else base.ring_inner,
        ring_outer=ck.number(val["ring_outer"], f"{where}.ring_outer", positive=True)
        if "ring_outer" in val
        else base.ring_outer,
        normal=ck.vector3(val["normal"], f"{where}.normal", unit=True)
        if "normal" in val
        else base.normal.copy(),
    )
    if not g.dot_diameter <= g.ring_inner:
        raise ck.fail(
            f"{where}.ring_inner",
            f"at least dot_diameter ({g.dot_diameter:g}), got {g.ring_inner:g}",
        )
    if not g.ring_inner < g.ring_outer:
        raise ck.fail(
            f"{where}.ring_outer",
            f"greater than ring_inner ({g.ring_inner:g}), got {g.ring_outer:g}",
        )
    return g


def _protocol(ck: _Checker, val: Any) -> ProtocolDefaults:
    allowed = {"coding", "bits", "header", "fps_nominal", "symbol_period_s", "led_keys"}
    ck.mapping(val, "protocol", allowed)
    d = ProtocolDefaults()
    period = val.get("symbol_period_s")
    return ProtocolDefaults(
        coding=ck.choice(val["coding"], "protocol.coding", CODINGS)
        if "coding" in val
        else d.coding,
        bits=ck.integer(val["bits"], "protocol.bits", 1, 16) if "bits" in val else d.bits,
        header=ck.choice(val["header"], "protocol.header", HEADERS)
        if "header" in val
        else d.header,
        fps_nominal=ck.number(val["fps_nominal"], "protocol.fps_nominal", positive=True)
        if "fps_nominal" in val
        else d.fps_nominal,
        symbol_period_s=None
        if period is None
        else ck.number(period, "protocol.symbol_period_s", positive=True),
        led_keys=ck.choice(val["led_keys"], "protocol.led_keys", LED_KEYS)
        if val.get("led_keys") is not None
        else None,
    )


def site_from_dict(doc: Any, source: str = "site.yaml") -> Site:
    """Validate a parsed site mapping (see the module docstring) and build the :class:`Site`."""
    ck = _Checker(source, doc)
    ck.mapping(doc, "", {"beacons", "passive", "protocol", "geometry"}, required=("beacons",))
    proto = (
        _protocol(ck, doc["protocol"]) if doc.get("protocol") is not None else ProtocolDefaults()
    )
    geometry = (
        _geometry(ck, doc["geometry"], "geometry", Geometry())
        if doc.get("geometry") is not None
        else Geometry()
    )
    raw = doc["beacons"]
    if not isinstance(raw, list):
        raise ck.fail("beacons", f"a list of beacons, got {_show(raw)}")
    beacons: list[Beacon] = []
    seen: dict[int, int] = {}
    addresses: dict[int, int] = {}
    for i, item in enumerate(raw):
        where = f"beacons[{i}]"
        ck.mapping(
            item,
            where,
            {"id", "position", "coding", "geometry", "address", "led_keys"},
            ("id", "position"),
        )
        bid = ck.integer(item["id"], f"{where}.id", 0, 2**16 - 1)
        if bid in seen:
            raise ck.fail(f"{where}.id", f"a unique id ({bid} is also beacons[{seen[bid]}])")
        seen[bid] = i
        coding = (
            ck.choice(item["coding"], f"{where}.coding", CODINGS)
            if item.get("coding") is not None
            else None
        )
        if bid >= 2**proto.bits:
            raise ck.fail(
                f"{where}.id",
                f"an id below 2^bits = {2**proto.bits} (protocol.bits = {proto.bits})",
            )
        address = None
        if item.get("address") is not None:
            address = ck.integer(item["address"], f"{where}.address", 1, 247)
            if address in addresses:
                raise ck.fail(
                    f"{where}.address",
                    f"a unique bus address ({address} is also beacons[{addresses[address]}])",
                )
            addresses[address] = i
        beacons.append(
            Beacon(
                id=bid,
                position=ck.vector3(item["position"], f"{where}.position"),
                coding=coding,
                geometry=_geometry(ck, item["geometry"], f"{where}.geometry", geometry)
                if item.get("geometry") is not None
                else geometry,
                address=address,
                led_keys=ck.choice(item["led_keys"], f"{where}.led_keys", LED_KEYS)
                if item.get("led_keys") is not None
                else None,
            )
        )
    passive: list[PassiveLight] = []
    raw_passive = doc.get("passive") or []
    if not isinstance(raw_passive, list):
        raise ck.fail("passive", f"a list of lights, got {_show(raw_passive)}")
    names: set[str] = set()
    for i, item in enumerate(raw_passive):
        where = f"passive[{i}]"
        ck.mapping(item, where, {"name", "position"}, ("name", "position"))
        name = item["name"]
        if not isinstance(name, (str, int)) or isinstance(name, bool) or str(name) == "":
            raise ck.fail(f"{where}.name", f"a non-empty name, got {_show(name)}")
        if str(name) in names:
            raise ck.fail(f"{where}.name", f"a unique name ({name!r} repeats)")
        names.add(str(name))
        passive.append(PassiveLight(str(name), ck.vector3(item["position"], f"{where}.position")))
    return Site(beacons=beacons, passive=passive, protocol=proto, geometry=geometry, source=source)


def read_site(path: str | os.PathLike) -> Site:
    """Read and validate ``site.yaml`` (rules in the module doc)."""
    path = str(path)
    doc = load_yaml(path)
    if doc is None:
        raise FormatError(
            path, None, "expected a mapping with a 'beacons' list (the file is empty)"
        )
    return site_from_dict(doc, path)


def write_site(site: Site, path: str | os.PathLike) -> None:
    """Write ``site`` as YAML atomically."""
    write_text(path, yaml.safe_dump(site.to_dict(), sort_keys=False, default_flow_style=None))
