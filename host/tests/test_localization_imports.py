"""``ringdot.localization`` is the product pipeline: importing it (and each of its modules) must not
pull in the simulator (``ringdot.sim``), the demo (``ringdot.demo``) or matplotlib."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

MODULES = [
    "ringdot.localization",
    "ringdot.localization.localizer",
    "ringdot.localization.naming",
    "ringdot.localization.run",
    "ringdot.localization.sinks",
    "ringdot.localization.evaluation",
    "ringdot.localization.plot",
    "ringdot.cli.cmd_run",
]

FORBIDDEN = ("ringdot.sim", "ringdot.demo", "matplotlib")


@pytest.mark.parametrize("module", MODULES)
def test_importing_does_not_import_the_simulator_or_the_demo(module):
    code = (
        "import importlib, json, sys\n"
        f"importlib.import_module({module!r})\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    loaded = json.loads(out)
    assert module in loaded
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert bad == []
