"""``ringdot flash``: write beacon firmware through the serial bootloader (avrdude + optiboot)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from ringdot import board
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
    p.add_argument("--port", required=True, help="serial port of the board (e.g. /dev/ttyUSB0)")
    p.add_argument(
        "--firmware", default=None, help="Intel HEX file (default firmware/build/avr/beacon.hex)"
    )
    p.add_argument("--baud", type=int, default=115200, help="bootloader bit rate (default 115200)")
    p.add_argument(
        "--part",
        default=board.AVRDUDE_PART,
        help=f"avrdude part name (default {board.AVRDUDE_PART}, hardware/board.yaml)",
    )
    p.add_argument("--avrdude", default=None, help="avrdude program (default: from PATH)")
    p.add_argument(
        "--sync-timeout",
        type=float,
        default=3.0,
        metavar="S",
        help="seconds to wait for the bootloader's answer after the reset (default 3)",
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
    p.add_argument("--json", action="store_true", help="machine-readable output")


def run(args: argparse.Namespace) -> int:
    from ringdot import progress
    from ringdot.cli.main import print_json
    from ringdot.device.flash import flash_firmware, load_firmware

    if not (args.sync_timeout > 0 and math.isfinite(args.sync_timeout)):
        raise ConfigError("--sync-timeout: expected a positive number of seconds")
    firmware = args.firmware or _default_firmware()
    if not Path(firmware).exists():
        raise DeviceError(f"{firmware}: no such firmware file (build it with: make firmware)")
    image = load_firmware(firmware)
    if args.check_only:
        result: dict[str, Any] = {"firmware": firmware, "bytes": image.size, "valid": True}
        if args.json:
            print_json(result)
        else:
            print(f"{firmware}: valid Intel HEX, {image.size} bytes, fits below the bootloader")
        return 0

    bars: dict[str, Any] = {}

    def on_progress(phase: str, percent: int) -> None:
        bar = bars.get(phase)
        if bar is None:
            bar = bars[phase] = progress.bar(
                100, desc="writing" if phase == "write" else "verifying", unit="%"
            )
        bar.update(percent - bar.n)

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
