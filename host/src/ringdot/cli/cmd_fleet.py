"""``ringdot fleet record``: every vehicle's poses and status from an MQTT broker into one
JSON-lines file (:mod:`ringdot.fleet.recorder`). Vehicles: ``ringdot run --mqtt``."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ringdot.errors import ConfigError


def register(reg: Any) -> None:
    p = reg.subcommand(
        "fleet",
        "record",
        "subscribe to every vehicle's poses and status on an MQTT broker and record them",
        record,
    )
    p.add_argument(
        "--mqtt",
        metavar="mqtt://HOST:PORT/TOPIC",
        required=True,
        help="broker and topic prefix the vehicles publish under (ringdot run --mqtt)",
    )
    p.add_argument(
        "--out",
        metavar="fleet.jsonl",
        required=True,
        help="JSON lines, one per message ('-': stdout)",
    )
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument("--max-messages", type=int, help="stop after this many recorded messages")
    p.add_argument(
        "--until-finished",
        type=int,
        metavar="N",
        help="stop when N vehicles have reported the end of their run (finished or failed)",
    )
    p.add_argument(
        "--connect-timeout", type=float, default=5.0, help="seconds to wait for the broker (5)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def record(args: argparse.Namespace) -> int:
    from ringdot.cli.main import print_json
    from ringdot.fleet.recorder import FleetRecorder, FleetSummary
    from ringdot.fleet.topics import parse_broker_url
    from ringdot.jsonable import jsonable
    from ringdot.localization.stream import LineStream

    url = parse_broker_url(args.mqtt)
    for option, value in (
        ("--duration", args.duration),
        ("--connect-timeout", args.connect_timeout),
    ):
        if value is not None and not value > 0:
            raise ConfigError(f"{option}: expected a positive number of seconds")
    for option, value in (
        ("--max-messages", args.max_messages),
        ("--until-finished", args.until_finished),
    ):
        if value is not None and value < 1:
            raise ConfigError(f"{option}: expected a positive count")
    out = LineStream(args.out)
    info = sys.stderr if out.to_stdout or args.json else sys.stdout
    recorder = FleetRecorder(url, out, connect_timeout=args.connect_timeout)
    sys.stderr.write(f"fleet record: listening on {url}/+/pose and /+/status\n")
    sys.stderr.flush()

    def finished(summary: FleetSummary) -> bool:
        done = [v for v, s in summary.states.items() if s in ("finished", "failed")]
        return args.until_finished is not None and len(done) >= args.until_finished

    try:
        summary = recorder.run(args.duration, args.max_messages, finished)
    except BaseException:
        out.abort()
        raise
    out.close()
    if args.json:
        if out.to_stdout:  # stdout carries the recording
            sys.stderr.write(json.dumps(jsonable({**summary.to_json(), "out": args.out})) + "\n")
        else:
            print_json({**summary.to_json(), "out": args.out})
        return 0
    vehicles = summary.to_json()["vehicles"]
    per = ", ".join(f"{v}: {d['poses']} poses ({d['state'] or '?'})" for v, d in vehicles.items())
    info.write(
        f"recorded {summary.messages} messages from {len(vehicles)} vehicles"
        + (f" ({per})" if per else "")
        + (f", {summary.malformed} malformed" if summary.malformed else "")
        + f" -> {args.out}\n"
    )
    return 0
