"""Entry point of the ``ringdot`` console script.

Errors a user can cause end as one line on stderr and exit status 2 (argparse usage errors too);
nothing the user did wrong produces a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
from collections.abc import Callable
from typing import Any

from ringdot import __version__
from ringdot.errors import RingdotError
from ringdot.jsonable import jsonable

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


# One-line descriptions of the command groups whose members come from several modules.
GROUP_HELP = {
    "analyze": "predict link behaviour: RUPSOOK design, UPSOOK outages, UFSOOK bit error rate",
    "protocol": "encode beacon IDs to symbols, decode per-frame sample files",
    "sim": "simulations: PER maps, scene rendering, Monte Carlo positioning studies",
    "spb": "samples-per-bit bench: measure SPB, calibrate a beacon's symbol clock",
}


class Registry:
    """Where command modules add commands: top-level ones and group members (``sim per-map``)."""

    def __init__(self, subparsers: argparse._SubParsersAction) -> None:
        self._sub = subparsers
        self._groups: dict[str, argparse._SubParsersAction] = {}

    def command(
        self, name: str, help: str, func: Callable[[argparse.Namespace], int | None]
    ) -> _Parser:
        p = self._sub.add_parser(name, help=help, description=help)
        p.set_defaults(func=func)
        return p

    def group(self, name: str, help: str) -> argparse._SubParsersAction:
        if name not in self._groups:
            gp = self._sub.add_parser(name, help=help, description=help)
            self._groups[name] = gp.add_subparsers(
                dest=f"{name}_command", required=True, metavar="COMMAND"
            )
        return self._groups[name]

    def subcommand(
        self, group: str, name: str, help: str, func: Callable[[argparse.Namespace], int | None]
    ) -> _Parser:
        p = self.group(group, GROUP_HELP.get(group, f"{group} commands")).add_parser(
            name, help=help, description=help
        )
        p.set_defaults(func=func)
        return p


def build_parser() -> _Parser:
    parser = _Parser(prog="ringdot", description="ringdot visible-light positioning tools")
    parser.add_argument("--version", action="version", version=f"ringdot {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )
    reg = Registry(sub)
    import ringdot.cli as pkg

    for mod in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if mod.name.startswith("cmd_"):
            importlib.import_module(f"ringdot.cli.{mod.name}").register(reg)
    return parser


def print_json(obj: Any) -> None:
    """Machine output for ``--json``: one JSON document on stdout (NaN becomes null)."""
    print(json.dumps(jsonable(obj), indent=None, separators=(",", ":")))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RingdotError as exc:
        sys.stderr.write(f"ringdot: error: {exc}\n")
        return EXIT_BAD_INPUT
    except (FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        name = exc.filename if exc.filename is not None else ""
        sys.stderr.write(f"ringdot: error: {name}: {exc.strerror or exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("ringdot: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
