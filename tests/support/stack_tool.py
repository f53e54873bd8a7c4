"""``firmware/tools/stack_depth.py`` from the tests: build a small AVR program with
``-fstack-usage`` and run the tool over an ELF and its ``.su`` files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ringdot import board

from support.builds import ROOT

TOOL = ROOT / "firmware" / "tools" / "stack_depth.py"


def build_program(tmp: Path, source: str) -> Path:
    """``source`` compiled for the ATmega328P into ``tmp/prog.elf`` (its ``.su`` beside it)."""
    c = tmp / "prog.c"
    c.write_text(source)
    elf = tmp / "prog.elf"
    subprocess.run(
        ["avr-gcc", "-mmcu=atmega328p", "-Os", "-fstack-usage", "-o", str(elf), str(c)],
        check=True,
        cwd=tmp,
        capture_output=True,
    )
    return elf


def stack_report(
    elf: Path,
    su_dir: Path,
    *extra: str,
    limit: int = board.APP_FLASH_LIMIT,
    ram: int | None = None,
) -> subprocess.CompletedProcess[str]:
    """The tool's report (not checked: tests look at the exit status themselves)."""
    cmd = [sys.executable, str(TOOL), "--elf", str(elf), "--su-dir", str(su_dir)]
    cmd += ["--flash-limit", str(limit)]
    if ram is not None:
        cmd += ["--ram", str(ram)]
    return subprocess.run([*cmd, *extra], capture_output=True, text=True, check=False)
