"""The output options of a command, checked before it runs and committed together when it ends.

``@writes("--out", "--plot")`` on a command function opens a :class:`ringdot.fileio.OutputSet`
with the values of those options before the command does any work: a destination that cannot be
written fails at once (exit 2), and when the command fails later none of its outputs appear.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable

from ringdot.fileio import OutputSet

Command = Callable[[argparse.Namespace], int | None]


def _attribute(option: str) -> str:
    return option.lstrip("-").replace("-", "_")


def writes(*options: str, folders: tuple[str, ...] = ()) -> Callable[[Command], Command]:
    """Decorate a command whose ``options`` name output files (``folders``: output folders)."""

    def decorate(func: Command) -> Command:
        @functools.wraps(func)
        def run(args: argparse.Namespace) -> int | None:
            destinations = {o: getattr(args, _attribute(o)) for o in options}
            with OutputSet(destinations, folders=folders):
                return func(args)

        return run

    return decorate
