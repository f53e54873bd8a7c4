"""Commissioning: give every beacon on a bus its ID, coding and timing from the site file, safely.

Inputs: the site (``site.yaml`` via :func:`ringdot.formats.site.read_site`) and an address map CSV
with the columns ``address,id[,coding]`` (one beacon per line, an optional header line, ``#``
comments). The target configuration of each address follows from the site's protocol defaults and
the beacon's own entry (coding, led_keys), with the timing of
:func:`ringdot.protocol.timing.default_timing` unless the site fixes ``symbol_period_s``.

Safety rule (the whole point of this module): per beacon, **nothing is saved until every write was
verified by read-back and the staged configuration was applied without complaint**. So an
interruption at any moment (port closed, beacon or simulator killed, a refused value, Ctrl-C,
SIGTERM, SIGKILL) leaves that beacon's EEPROM config as it was or as the target, never a mix. The
beacon itself makes this hold without the host's help: staged values belong to the unlock session
that wrote them and are dropped when it ends (lapse, lock, a new unlock), so a later ``save`` by
anyone cannot persist a dead run's half-written values. The host also undoes what it can on an
interruption (lock, or ``revert`` after apply), and a later run resumes or rolls back a beacon left
applied-but-unsaved, from the beacon's ``unsaved`` status bit (SPEC §8.5).
"""

from __future__ import annotations

import contextlib
import csv
import os
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from ringdot import registers as regmap
from ringdot.device.modbus_client import BeaconClient
from ringdot.device.register_values import format_value, register
from ringdot.errors import DeviceError, FormatError, RingdotError
from ringdot.formats._text import iter_lines
from ringdot.protocol.program import default_timing, encode
from ringdot.protocol.registry import get_coding
from ringdot.protocol.timing import Timing


@dataclass(frozen=True)
class MapEntry:
    """One line of the address map CSV."""

    address: int
    id: int
    coding: str | None
    line: int


@dataclass
class Target:
    """What one bus address should be configured to: raw register values by name."""

    address: int
    beacon_id: int
    values: dict[str, int]

    def readable(self) -> dict[str, Any]:
        return {k: format_value(register(k), v) for k, v in self.values.items()}


@dataclass
class BeaconReport:
    """Outcome of commissioning one address."""

    address: int
    beacon_id: int
    ok: bool = False
    stage: str = "pending"  # pending, read, write, apply, verify, save, done
    changed: dict[str, list[Any]] = field(default_factory=dict)
    error: str | None = None
    saved: bool = False
    key_set: bool = False  # this run gave the beacon its key (from the site key)
    resumed: str | None = None  # what was done about an interrupted earlier run

    def as_dict(self) -> dict[str, Any]:
        return {
            "address": self.address,
            "id": self.beacon_id,
            "ok": self.ok,
            "stage": self.stage,
            "saved": self.saved,
            "changed": self.changed,
            "error": self.error,
            "key_set": self.key_set,
            "resumed": self.resumed,
        }


def load_address_map(path: str) -> list[MapEntry]:
    """Parse ``address,id[,coding]`` lines; errors name the file, the line and what was expected."""
    codings = regmap.ENUMS["coding"]
    entries: list[MapEntry] = []
    seen_addr: dict[int, int] = {}
    seen_id: dict[int, int] = {}
    # bounded, strict UTF-8 lines (a NUL byte, /dev/zero or a binary file fails at its line)
    lines = [text for _, text in iter_lines(path, max_line=4096)]
    for lineno, row in enumerate(csv.reader(lines), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        if lineno == 1 and cells[0].lower() == "address":
            continue
        if len(cells) not in (2, 3):
            raise FormatError(path, lineno, f"2 or 3 columns address,id[,coding], got {len(cells)}")
        try:
            address = int(cells[0])
        except ValueError:
            raise FormatError(
                path, lineno, f"an integer address 1..247, got {cells[0]!r}"
            ) from None
        if not 1 <= address <= 247:
            raise FormatError(path, lineno, f"an address 1..247, got {address}")
        try:
            bid = int(cells[1])
        except ValueError:
            raise FormatError(path, lineno, f"an integer beacon id, got {cells[1]!r}") from None
        coding = cells[2].lower() if len(cells) == 3 and cells[2] else None
        if coding is not None and coding not in codings:
            raise FormatError(path, lineno, f"a coding ({', '.join(codings)}), got {cells[2]!r}")
        if address in seen_addr:
            raise FormatError(
                path, lineno, f"a unique address ({address} is also on line {seen_addr[address]})"
            )
        if bid in seen_id:
            raise FormatError(path, lineno, f"a unique id ({bid} is also on line {seen_id[bid]})")
        seen_addr[address] = lineno
        seen_id[bid] = lineno
        entries.append(MapEntry(address=address, id=bid, coding=coding, line=lineno))
    if not entries:
        raise FormatError(path, None, "at least one address,id line")
    return entries


def build_targets(
    site: Any, entries: list[MapEntry], map_path: str = "addresses.csv"
) -> list[Target]:
    """Per-address target configuration (raw values), checked before any beacon is touched."""
    proto = site.protocol
    by_id = site.by_id
    targets: list[Target] = []
    for e in entries:
        beacon = by_id.get(e.id)
        if beacon is None:
            raise FormatError(map_path, e.line, f"an id listed in the site file ({e.id} is not)")
        coding = e.coding or beacon.coding or proto.coding
        keys = getattr(beacon, "led_keys", None) or getattr(proto, "led_keys", None)
        timing = default_timing(
            coding, proto.fps_nominal, proto.bits, proto.header, clock_hz=regmap.CLOCK_HZ
        )
        if proto.symbol_period_s is not None:  # the site fixes P; carrier and HF stay the coding's
            timing = Timing.from_seconds(
                proto.symbol_period_s,
                clock_hz=timing.clock_hz,
                carrier_n=timing.carrier_n,
                hf_half_period=timing.hf_half_period,
            )
        _check_program(coding, e.id, proto.bits, proto.header, map_path, e.line)
        values: dict[str, int] = {
            "beacon_id": e.id,
            "id_bits": int(proto.bits),
            "coding": regmap.ENUMS["coding"][coding],
            "header": regmap.ENUMS["header"][proto.header],
            "symbol_period": int(timing.symbol_period_q16),
            "carrier_n": int(timing.carrier_n),
            "hf_half_period": int(timing.hf_half_period),
            "fps_nominal": int(round(proto.fps_nominal * 100)),
        }
        if keys is not None:
            values["led_keys"] = regmap.ENUMS["led_keys"][keys]
        for name, raw in values.items():
            reg = register(name)
            if not reg.accepts(raw):
                from ringdot.device.register_values import describe_range

                raise FormatError(
                    map_path,
                    e.line,
                    f"{name}={raw} for address {e.address} within {describe_range(reg)}",
                )
        targets.append(Target(address=e.address, beacon_id=e.id, values=values))
    return targets


def _check_program(
    coding: str, beacon_id: int, bits: int, header: str, source: str, line: int
) -> None:
    """Refuse an ID the coding cannot carry (≥ 2^B, short header with LSB 0, Lookup clash)."""
    if not 0 <= beacon_id < 1 << bits:
        raise FormatError(source, line, f"an id below 2^{bits} = {1 << bits}, got {beacon_id}")
    if not get_coding(coding).carries_id:
        return
    try:
        encode(coding, beacon_id, bits, header=header)
    except RingdotError as exc:
        raise FormatError(source, line, f"an id that {coding} can carry ({exc})") from None


def commission_one(
    client: BeaconClient,
    target: Target,
    on_stage: Callable[[BeaconReport], None] | None = None,
    site_key: bytes | None = None,
) -> BeaconReport:
    """Write, verify, apply, verify, save one beacon; beacon problems go into the report.

    Starts from the beacon's own state: a beacon whose live config differs from its saved one (an
    earlier run was cut between apply and save) is resumed when live is the target (just saved),
    else rolled back to its saved config first. An interruption (a beacon error, Ctrl-C, SIGTERM)
    after apply reverts the beacon to its saved config, before apply it locks (the beacon drops the
    staged values); a SIGKILL leaves that to the beacon, whose session lapses."""
    report = BeaconReport(address=target.address, beacon_id=target.beacon_id)
    client.address = target.address
    before: dict[str, int] = {}
    names = list(target.values)
    applied = False

    def stage(name: str) -> None:
        report.stage = name
        if on_stage is not None:
            on_stage(report)

    try:
        stage("read")
        status = client.read_raw("status")
        before = client.read_many_raw(names)  # out of a session, staged reads live
        if status & regmap.ENUMS["status"]["unsaved"]:
            client.unlock()
            if all(before[n] == v for n, v in target.values.items()):
                report.resumed = "saved the applied config of an interrupted run"
                stage("save")
                client.save()
                report.saved = True
                _finish(client, target, report, site_key, stage)
                return report
            report.resumed = "rolled back the applied config of an interrupted run"
            client.revert()
            before = client.read_many_raw(names)
        stage("write")
        client.unlock()  # a fresh session: nothing staged but what this run writes
        if client.read_raw("status") & regmap.ENUMS["status"]["staged_dirty"]:
            raise DeviceError(f"beacon {target.address}: staged values differ right after unlock")
        for name, raw in target.values.items():
            if before.get(name) != raw:
                client.write_raw(name, raw, verify=True)  # verified by read-back
                report.changed[name] = [
                    format_value(register(name), before.get(name, -1)),
                    format_value(register(name), raw),
                ]
        stage("verify")
        staged = client.read_many_raw(names)
        bad = {n: (staged[n], v) for n, v in target.values.items() if staged.get(n) != v}
        if bad:
            raise DeviceError(f"beacon {target.address}: staged values differ after writing: {bad}")
        stage("apply")
        client.apply()
        applied = True
        status = client.read_raw("status")
        if status & regmap.ENUMS["status"]["staged_dirty"]:
            raise DeviceError(
                f"beacon {target.address}: apply left the staged config different from the live one"
            )
        stage("save")
        client.save()
        report.saved = True
        _finish(client, target, report, site_key, stage)
    except RingdotError as exc:
        report.error = str(exc)
        if not report.saved:
            _undo(client, applied)
    except BaseException:  # Ctrl-C, SIGTERM (see commission): undo, then let it end the run
        if not report.saved:
            _undo(client, applied)
        raise
    return report


def _finish(
    client: BeaconClient,
    target: Target,
    report: BeaconReport,
    site_key: bytes | None,
    stage: Callable[[str], None],
) -> None:
    """After the save: give a beacon still on the factory key its key, check the saved config."""
    if site_key is not None and not client.read_raw("status") & regmap.ENUMS["status"]["key_set"]:
        stage("key")
        client.set_beacon_key(site_key)
        report.key_set = True
    stage("check")
    after = client.read_many_raw(list(target.values))
    if any(after.get(n) != v for n, v in target.values.items()):
        raise DeviceError(f"beacon {target.address}: read-back after save differs from the target")
    report.ok = True
    stage("done")


def _undo(client: BeaconClient, applied: bool) -> None:
    """Best effort (the port may be gone): back to the saved config, or just end the session."""
    try:
        if applied:
            client.revert()
        client.lock()
    except RingdotError:
        pass


def commission(
    client: BeaconClient,
    targets: list[Target],
    on_stage: Callable[[BeaconReport], None] | None = None,
    site_key: bytes | None = None,
) -> list[BeaconReport]:
    """Commission every target in order; a lost port stops the run (later ones untouched).

    SIGTERM is turned into KeyboardInterrupt for the run, so it is undone like Ctrl-C."""
    reports: list[BeaconReport] = []
    with _sigterm_interrupts():
        for t in targets:
            r = commission_one(client, t, on_stage, site_key)
            reports.append(r)
            if r.error and _port_gone(client):
                for rest in targets[len(reports) :]:
                    reports.append(
                        BeaconReport(
                            address=rest.address,
                            beacon_id=rest.beacon_id,
                            error="not attempted: port lost",
                        )
                    )
                break
    return reports


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _port_gone(client: BeaconClient) -> bool:
    return not os.path.exists(client.port)
