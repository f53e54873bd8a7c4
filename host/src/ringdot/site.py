"""The site file (``site.yaml``, docs/formats.md): where the beacons are, how they look and code.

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

The file is read and written by :mod:`ringdot.formats.site`; this module is the model.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ringdot import board
from ringdot.errors import RingdotError
from ringdot.protocol.packet import HEADERS as HEADERS  # re-exported for the site reader
from ringdot.protocol.packet import LED_KEYS as LED_KEYS
from ringdot.protocol.program import Program, default_timing
from ringdot.protocol.registry import ID_CODINGS, get_coding
from ringdot.protocol.timing import Timing

#: the codings a site beacon may run (those that carry an ID), headers and LED keys (SPEC §2–§3)
CODINGS = ID_CODINGS

# hardware/board.yaml `led:` (generated into ringdot.board)
DEFAULT_DOT_DIAMETER = board.LED_DOT_DIAMETER
DEFAULT_RING_INNER = board.LED_RING_INNER_DIAMETER
DEFAULT_RING_OUTER = board.LED_RING_OUTER_DIAMETER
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

    def beacon(self, beacon_id: int) -> Beacon:
        """The beacon with ID ``beacon_id`` (a :class:`RingdotError` naming the site otherwise)."""
        b = self.by_id.get(int(beacon_id))
        if b is None:
            raise RingdotError(f"{self.source or 'site'}: no beacon with id {int(beacon_id)}")
        return b

    def coding_of(self, beacon_id: int) -> str:
        """The beacon's own coding or the site default."""
        return self.beacon(beacon_id).coding or self.protocol.coding

    def program_of(self, beacon_id: int, fps: float | None = None) -> Program:
        """The program the beacon runs: its coding (own or the site's), the site's B and header,
        LED keys (the beacon's, else the site's, else the coding's default; fixed where the coding
        is defined on fixed keys), and the coding's default timing for a camera at ``fps``
        (default ``fps_nominal``) unless the site fixes ``symbol_period_s``."""
        b = self.beacon(beacon_id)
        proto = self.protocol
        coding = b.coding or proto.coding
        c = get_coding(coding)
        header = c.effective_header(proto.header)
        fps = proto.fps_nominal if fps is None else fps
        timing = default_timing(coding, fps, proto.bits, header)
        if proto.symbol_period_s is not None:
            timing = Timing.from_seconds(
                proto.symbol_period_s,
                clock_hz=timing.clock_hz,
                carrier_n=timing.carrier_n,
                hf_half_period=timing.hf_half_period,
            )
        keys = c.effective_led_keys(b.led_keys or proto.led_keys)
        return Program(coding, int(proto.bits), header, keys, timing)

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
