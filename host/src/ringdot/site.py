"""The site file (``site.yaml``, DESIGN.md): where the beacons are, how they look and code.

::

    protocol: {coding: rupsook, bits: 9, header: long, fps_nominal: 30, symbol_period_s: null}
    geometry: {dot_diameter: 0.02, ring_inner: 0.06, ring_outer: 0.08, normal: [0, 0, -1]}
    beacons:
      - {id: 5, position: [1.0, 2.0, 3.04]}          # coding/geometry from the defaults
      - {id: 6, position: [4.0, 2.0, 3.04], coding: tupsook, geometry: {ring_outer: 0.1}}
    passive:
      - {name: hall-lamp, position: [2.5, 5.0, 3.1]}

Metres and radians. ``dot_diameter``, ``ring_inner`` and ``ring_outer`` are *diameters* (the dot
disc, and the ring annulus between the inner and outer diameter); ``normal`` is the direction the
LEDs face (default straight down). Optional per-beacon ``address`` (Modbus, 1..247) and
``led_keys`` (both | ring | ring_dot) are kept for the commissioning tools.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import yaml

from ringdot.errors import FormatError, RingdotError
from ringdot.fileio import write_text

CODINGS = ("rupsook", "tupsook", "upsook", "ufsook", "lookup")
HEADERS = ("long", "short")
LED_KEYS = ("both", "ring", "ring_dot")

# Same values as hardware/board.yaml `led:` (a test checks they agree).
DEFAULT_DOT_DIAMETER = 0.020
DEFAULT_RING_INNER = 0.060
DEFAULT_RING_OUTER = 0.080
DEFAULT_NORMAL = (0.0, 0.0, -1.0)


@dataclass(frozen=True)
class Geometry:
    """A fixture's LEDs: dot disc and ring annulus (diameters, metres), facing unit ``normal``."""

    dot_diameter: float = DEFAULT_DOT_DIAMETER
    ring_inner: float = DEFAULT_RING_INNER
    ring_outer: float = DEFAULT_RING_OUTER
    normal: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_NORMAL))

    def to_dict(self) -> dict:
        return {
            "dot_diameter": float(self.dot_diameter),
            "ring_inner": float(self.ring_inner),
            "ring_outer": float(self.ring_outer),
            "normal": [float(v) for v in self.normal],
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Geometry):
            return NotImplemented
        return (
            self.dot_diameter == other.dot_diameter
            and self.ring_inner == other.ring_inner
            and self.ring_outer == other.ring_outer
            and bool(np.array_equal(self.normal, other.normal))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Beacon:
    """One active (VLC) beacon."""

    id: int
    position: np.ndarray
    coding: str | None = None
    geometry: Geometry = field(default_factory=Geometry)
    address: int | None = None
    led_keys: str | None = None


@dataclass(frozen=True, eq=False)
class PassiveLight:
    """A light fixture without VLC (identified only by back-projection)."""

    name: str
    position: np.ndarray


@dataclass(frozen=True)
class ProtocolDefaults:
    """Site-wide coding defaults; ``symbol_period_s`` None means derived from ``fps_nominal``."""

    coding: str = "rupsook"
    bits: int = 9
    header: str = "long"
    fps_nominal: float = 30.0
    symbol_period_s: float | None = None
    led_keys: str | None = None

    def to_dict(self) -> dict:
        d: dict[str, Any] = {
            "coding": self.coding,
            "bits": int(self.bits),
            "header": self.header,
            "fps_nominal": float(self.fps_nominal),
            "symbol_period_s": None
            if self.symbol_period_s is None
            else float(self.symbol_period_s),
        }
        if self.led_keys is not None:
            d["led_keys"] = self.led_keys
        return d


@dataclass(frozen=True, eq=False)
class Site:
    """The parsed site: beacons (in file order), passive lights, protocol defaults."""

    beacons: list[Beacon]
    passive: list[PassiveLight] = field(default_factory=list)
    protocol: ProtocolDefaults = field(default_factory=ProtocolDefaults)
    geometry: Geometry = field(default_factory=Geometry)
    source: str = ""

    @cached_property
    def by_id(self) -> dict[int, Beacon]:
        """Beacons keyed by ID (built once; the site is not meant to be changed in place)."""
        return {b.id: b for b in self.beacons}

    @property
    def ids(self) -> list[int]:
        return [b.id for b in self.beacons]

    def positions(self, ids: Iterable[int] | None = None) -> np.ndarray:
        """(N, 3) positions of the given beacon IDs (all beacons, in file order, when None)."""
        if ids is None:
            return np.array([b.position for b in self.beacons], dtype=float).reshape(-1, 3)
        table = self.by_id
        out = []
        for i in ids:
            key = int(i)
            if key not in table:
                raise RingdotError(f"{self.source or 'site'}: no beacon with id {key}")
            out.append(table[key].position)
        return np.array(out, dtype=float).reshape(-1, 3)

    def coding_of(self, beacon_id: int) -> str:
        """The beacon's own coding or the site default."""
        b = self.by_id[int(beacon_id)]
        return b.coding or self.protocol.coding

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"protocol": self.protocol.to_dict()}
        if self.geometry != Geometry():
            out["geometry"] = self.geometry.to_dict()
        beacons = []
        for b in self.beacons:
            d: dict[str, Any] = {"id": int(b.id), "position": [float(v) for v in b.position]}
            if b.coding is not None:
                d["coding"] = b.coding
            if b.geometry != self.geometry:
                d["geometry"] = b.geometry.to_dict()
            if b.address is not None:
                d["address"] = int(b.address)
            if b.led_keys is not None:
                d["led_keys"] = b.led_keys
            beacons.append(d)
        out["beacons"] = beacons
        if self.passive:
            out["passive"] = [
                {"name": p.name, "position": [float(v) for v in p.position]} for p in self.passive
            ]
        return out


# ---------------------------------------------------------------------- parsing
class _Checker:
    """Field validation with messages naming the file and the field path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, expected: str) -> FormatError:
        return FormatError(self.source, where, expected)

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


def _show(val: Any) -> str:
    text = repr(val)
    return text if len(text) <= 40 else text[:37] + "..."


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
    ck = _Checker(source)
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


def load_site(path: str | os.PathLike) -> Site:
    """Read and validate ``site.yaml``; any problem raises :class:`FormatError` naming the field."""
    path = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = mark.line + 1 if mark is not None else None
        raise FormatError(
            path, where, f"valid YAML ({getattr(exc, 'problem', None) or exc})"
        ) from None
    except UnicodeDecodeError:
        raise FormatError(path, None, "a UTF-8 text file") from None
    if doc is None:
        raise FormatError(path, None, "a mapping with a 'beacons' list (the file is empty)")
    return site_from_dict(doc, path)


def save_site(site: Site, path: str | os.PathLike) -> None:
    """Write ``site`` as YAML atomically (temp file in the same directory, then rename)."""
    write_text(path, yaml.safe_dump(site.to_dict(), sort_keys=False, default_flow_style=None))
