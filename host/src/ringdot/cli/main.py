"""Entry point of the ``ringdot`` console script.

Exit status and stderr, whatever happens:

* an error the user can cause (:class:`RingdotError`, an ``OSError`` naming a file, an argparse
  usage error) is one line ``ringdot: error: ...`` and exit status 2;
* Ctrl-C, also while the commands are imported or the arguments parsed, is ``ringdot: interrupted``
  and exit status 130;
* anything else is a bug in ringdot: one line ``ringdot: internal error: ...`` and exit status 1,
  with the traceback only when the environment sets ``RINGDOT_DEBUG=1`` (for a bug report).

No case prints a traceback to a user who did not ask for one.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import pkgutil
import sys
import traceback
from collections.abc import Callable
from typing import Any

from ringdot import __version__
from ringdot.errors import RingdotError
from ringdot.video_logs import quiet_video_logs

EXIT_BAD_INPUT = 2
EXIT_INTERNAL_ERROR = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for a process killed by Ctrl-C


def _finite_float(text: str) -> float:
    """``type=float`` of every option: NaN and infinities are never a meaningful setting."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line and whose floats are finite."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("type", float, _finite_float)  # argparse looks ``type=`` up here first

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


# One-line descriptions of the command groups whose members come from several modules.
GROUP_HELP = {
    "analyze": "predict link behaviour: RUPSOOK design, UPSOOK outages, UFSOOK bit error rate",
    "calibrate": "calibration from a drive under surveyed beacons: the camera and its mount",
    "fleet": "many vehicles over MQTT: record every vehicle's poses and status",
    "protocol": "encode beacon IDs to symbols, decode per-frame sample files",
    "sim": "simulations: PER maps, scene rendering, Monte Carlo positioning studies",
    "spb": "samples-per-bit bench: measure SPB, calibrate a beacon's symbol clock",
    "survey": "site survey from a drive: register new beacons, correct badly surveyed ones",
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
    from ringdot.jsonable import jsonable  # numpy: not needed before a command runs

    print(json.dumps(jsonable(obj), indent=None, separators=(",", ":")))


def _os_error_line(exc: OSError) -> str:
    """``file: reason`` for an OSError (both names for a rename or copy)."""
    names = [str(n) for n in (exc.filename, exc.filename2) if n is not None]
    reason = exc.strerror or str(exc)
    return f"{' -> '.join(names)}: {reason}" if names else reason


def _run(argv: list[str] | None) -> int:
    quiet_video_logs()  # before any command can start FFmpeg
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


def main(argv: list[str] | None = None) -> int:
    try:
        return _run(argv)
    except RingdotError as exc:
        sys.stderr.write(f"ringdot: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("ringdot: interrupted\n")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (``ringdot ... | head``): not an error; keep Python's flush at exit
        # from complaining about the closed pipe
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
            pass
        return 0
    except OSError as exc:
        sys.stderr.write(f"ringdot: error: {_os_error_line(exc)}\n")
        return EXIT_BAD_INPUT
    except Exception as exc:
        if os.environ.get("RINGDOT_DEBUG") == "1":
            traceback.print_exc()
        sys.stderr.write(
            f"ringdot: internal error: {type(exc).__name__}: {' '.join(str(exc).split())} "
            "(a bug; RINGDOT_DEBUG=1 shows the traceback)\n"
        )
        return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
