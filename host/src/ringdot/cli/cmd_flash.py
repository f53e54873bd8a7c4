"""``ringdot flash``: write beacon firmware through the serial bootloader with avrdude: over a cable
(``--port``, the board's DTR reset starts the bootloader) or over the installed RS-485 bus
(``--bus``: the addressed beacon, unlocked, hands the bus to its bootloader; ``--all`` updates every
beacon of a site in turn, resumable)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from ringdot import board
from ringdot.device.credentials import SITE_KEY_ENV
from ringdot.errors import ConfigError, DeviceError


def _default_firmware() -> str:
    """The hex of this checkout's build (the package is installed in editable mode from host/src),
    else ``firmware/build/avr/beacon.hex`` relative to the working directory."""
    built = Path(__file__).resolve().parents[4] / "firmware" / "build" / "avr" / "beacon.hex"
    return str(built) if built.exists() else "firmware/build/avr/beacon.hex"


def register(reg: Any) -> None:
    p = reg.command(
        "flash",
        "write beacon firmware (Intel HEX) over the serial bootloader with avrdude, then verify",
        run,
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial port of one board on a cable (e.g. /dev/ttyUSB0)")
    where.add_argument(
        "--bus",
        help="the RS-485 bus (USB adapter) the beacons hang on: update --address, or --all",
    )
    p.add_argument(
        "--firmware", default=None, help="Intel HEX file (default firmware/build/avr/beacon.hex)"
    )
    p.add_argument(
        "--baud",
        type=int,
        default=board.BOOT_BAUD,
        help=f"bootloader bit rate (default {board.BOOT_BAUD}; with --bus always this)",
    )
    p.add_argument(
        "--part",
        default=board.AVRDUDE_PART,
        help=f"avrdude part name (default {board.AVRDUDE_PART}, hardware/board.yaml)",
    )
    p.add_argument("--avrdude", default=None, help="avrdude program (default: from PATH)")
    p.add_argument(
        "--sync-timeout",
        type=float,
        default=2.0,  # = ringdot.device.flash.SYNC_TIMEOUT_S (not imported: CLI start-up)
        metavar="S",
        help="seconds to wait for the bootloader's answer after the reset (default 2)",
    )
    p.add_argument("--check-only", action="store_true", help="validate the hex file, write nothing")
    p.add_argument(
        "--verify-info",
        action="store_true",
        help="after flashing, read the beacon's identification over Modbus to confirm the version",
    )
    p.add_argument("--modbus-baud", type=int, default=19200, help="Modbus bit rate (default 19200)")
    p.add_argument(
        "--parity", default="E", choices=("N", "E", "O"), help="Modbus parity (default E)"
    )
    p.add_argument("--address", type=int, default=1, help="Modbus address (default 1)")
    p.add_argument(
        "--boot-wait", type=float, default=8.0, help="seconds to wait for the beacon to answer"
    )
    p.add_argument(
        "--all",
        action="store_true",
        help="with --bus: every beacon of --site that has an address, one after the other",
    )
    p.add_argument("--site", help="site.yaml whose beacons --all updates")
    p.add_argument(
        "--state",
        help="--all progress file (default SITE.flash-state.json): a rerun skips beacons done",
    )
    p.add_argument(
        "--site-key-file",
        default=None,
        help=f"site key for beacons with a key of their own (default ${SITE_KEY_ENV})",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")


def run(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.device.flash import flash_firmware, load_firmware

    if not (args.sync_timeout > 0 and math.isfinite(args.sync_timeout)):
        raise ConfigError("--sync-timeout: expected a positive number of seconds")
    firmware = args.firmware or _default_firmware()
    if not Path(firmware).exists():
        raise DeviceError(f"{firmware}: no such firmware file (build it with: make firmware)")
    image = load_firmware(firmware)
    if args.bus and not args.check_only:
        return _run_bus(args, firmware)
    if args.all or args.site:
        raise ConfigError("--all and --site need --bus")
    if args.check_only:
        result: dict[str, Any] = {"firmware": firmware, "bytes": image.size, "valid": True}
        if args.json:
            print_json(result)
        else:
            print(f"{firmware}: valid image, {image.size} bytes, fits below the bootloader")
        return 0

    bars: dict[str, Any] = {}
    on_progress = _progress(bars)
    try:
        res = flash_firmware(
            args.port,
            firmware,
            args.baud,
            part=args.part,
            avrdude=args.avrdude,
            on_progress=on_progress,
            sync_timeout_s=args.sync_timeout,
        )
    finally:
        for bar in bars.values():
            bar.close()
    out: dict[str, Any] = res.as_dict()
    if args.verify_info:
        out["info"] = _read_info(args)
    if args.json:
        print_json(out)
    else:
        print(
            f"flashed {res.bytes_written} bytes to {res.port} "
            f"({'verified' if res.verified else 'not verified'}, {res.seconds:.1f} s)"
        )
        if args.verify_info:
            info = out["info"]
            print(
                f"beacon {args.address}: {info.get('vendor')} {info.get('product')} "
                f"firmware {info.get('fw_version')}"
            )
    return 0


def _read_info(args: argparse.Namespace) -> dict[str, Any]:
    """Device identification of the freshly flashed beacon (it may need a moment to boot)."""
    from ringdot import registers
    from ringdot.device.modbus_client import BeaconClient

    # One connection for the whole wait: on an Arduino-style board opening the port resets the MCU
    # into the bootloader (about 1 s) before the application answers.
    deadline = time.monotonic() + args.boot_wait
    last: Exception | None = None
    with BeaconClient(
        args.port,
        baud=args.modbus_baud,
        parity=args.parity,
        address=args.address,
        timeout=0.5,
        retries=0,
    ) as client:
        while time.monotonic() < deadline:
            try:
                info = client.device_info().as_dict()
                break
            except DeviceError as exc:
                last = exc
                time.sleep(0.2)
        else:
            raise DeviceError(
                f"{args.port}: flashed, but the beacon did not answer over Modbus "
                f"within {args.boot_wait:.0f} s ({last})"
            )
    expected = f"{registers.FW_VERSION >> 8}.{registers.FW_VERSION & 0xFF}"
    info["expected_fw_version"] = expected
    if info.get("fw_version") != expected:
        print(
            f"ringdot: warning: beacon reports firmware {info.get('fw_version')}, "
            f"this host expects {expected}",
            file=sys.stderr,
        )
    return info


def _progress(bars: dict[str, Any]) -> Any:
    """avrdude's write/verify progress as two bars (closed by the caller)."""
    from ringdot import progress

    def on_progress(phase: str, percent: int) -> None:
        bar = bars.get(phase)
        if bar is None:
            bar = bars[phase] = progress.bar(
                100, desc="writing" if phase == "write" else "verifying", unit="%"
            )
        bar.update(percent - bar.n)

    return on_progress


def _run_bus(args: argparse.Namespace, firmware: str) -> int:
    """--bus: one addressed beacon, or --all of a site (resumable)."""
    from ringdot.cli.main import print_json
    from ringdot.device.bus_flash import flash_over_bus
    from ringdot.device.credentials import load_site_key
    from ringdot.device.fleet_update import update_all

    options: dict[str, Any] = {
        "baud": args.modbus_baud,
        "parity": args.parity,
        "site_key": load_site_key(args.site_key_file),
        "avrdude": args.avrdude,
        "boot_wait_s": max(args.boot_wait, 1.0),
    }
    bars: dict[str, Any] = {}
    if not args.all:
        if args.site:
            raise ConfigError("--site goes with --all")
        try:
            res = flash_over_bus(
                args.bus, args.address, firmware, on_progress=_progress(bars), **options
            )
        finally:
            for bar in bars.values():
                bar.close()
        if args.json:
            print_json(res.as_dict())
        else:
            print(
                f"beacon {res.address}: flashed {res.flash.bytes_written} bytes over {args.bus} "
                f"({'verified' if res.flash.verified else 'not verified'}), back on Modbus with "
                f"firmware {res.version}, {res.seconds:.1f} s"
                + (" (recovered from its bootloader)" if res.recovered else "")
            )
        return 0

    from ringdot.formats.site import read_site

    if not args.site:
        raise ConfigError("--all needs --site site.yaml (the beacons' addresses)")
    site = read_site(args.site)
    addresses = [b.address for b in site.beacons if b.address is not None]
    if not addresses:
        raise ConfigError(f"{args.site}: no beacon has an address")
    state = Path(args.state or f"{args.site}.flash-state.json")

    def on_beacon(i: int, n: int, address: int) -> None:
        for bar in bars.values():
            bar.close()
        bars.clear()
        print(f"[{i + 1}/{n}] beacon {address}", file=sys.stderr)

    try:
        summary = update_all(
            args.bus,
            addresses,
            firmware,
            state,
            on_beacon=on_beacon,
            on_progress=_progress(bars),
            **options,
        )
    finally:
        for bar in bars.values():
            bar.close()
    if args.json:
        print_json(summary.as_dict())
    else:
        print(
            f"firmware {summary.version}: {len(summary.updated)} updated, "
            f"{len(summary.skipped)} already done, {len(summary.failed)} failed, "
            f"{len(summary.pending)} not tried (state: {state})"
        )
        for address, why in summary.failed.items():
            print(f"  beacon {address}: {why}")
    if not summary.complete:
        failed = ", ".join(str(a) for a in summary.failed)
        raise DeviceError(f"beacon {failed} failed; fix it and rerun (done beacons are skipped)")
    return 0
