"""The CAN variant's budget: beacon-can.elf fits the ATmega328P next to the bootloader, with its
static RAM plus worst-case stack inside the RAM, as ``make -C firmware all`` reports it; and the
stack tool's ``--tables`` (data objects known to hold no function pointers, the object dictionary)
take their words out of the indirect-call targets."""

from __future__ import annotations

import re
import subprocess
import sys

from ringdot import board
from support.builds import BUILD, ROOT, require_build

TOOL = ROOT / "firmware" / "tools" / "stack_depth.py"
CAN_ELF = BUILD / "avr" / "beacon-can.elf"

POINTER = r"""
#include <stdint.h>
volatile uint8_t sink;
__attribute__((noinline)) void leaf(void) { volatile uint8_t b[40]; b[0] = 1; sink = b[0]; }
__attribute__((noinline)) void via_pointer(void) { volatile uint8_t b[150]; b[0] = 3; sink = b[0]; }
void (*volatile hook)(void) = via_pointer;
int main(void) { leaf(); hook(); for (;;) {} }
"""


def _report(elf, su_dir, *extra: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, str(TOOL), "--elf", str(elf), "--su-dir", str(su_dir)]
    cmd += ["--flash-limit", str(board.APP_FLASH_LIMIT), "--ram", str(board.RAM_BYTES), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, check=False)


def test_the_can_variant_fits_and_reports():
    require_build(CAN_ELF)
    r = _report(CAN_ELF, CAN_ELF.parent / "can", "--tables", "rd_od_rows")
    assert r.returncode == 0, r.stdout + r.stderr
    flash = int(re.search(rf"flash (\d+) / {board.APP_FLASH_LIMIT}", r.stdout).group(1))
    ram = int(re.search(r"static RAM (\d+) /", r.stdout).group(1))
    stack = int(re.search(r"stack worst case (\d+) bytes", r.stdout).group(1))
    left = int(
        re.search(r"RAM left after static data and worst-case stack: (-?\d+)", r.stdout).group(1)
    )
    assert flash <= board.APP_FLASH_LIMIT
    assert left == board.RAM_BYTES - ram - stack >= 0
    print(f"beacon-can.elf: flash {flash} B, static RAM {ram} B, stack {stack} B, {left} B left")
    assert "main > rd_app_can_rx" in r.stdout or "main > rd_app_poll" in r.stdout


def test_tables_are_no_pointer_targets(tmp_path):
    c = tmp_path / "prog.c"
    c.write_text(POINTER)
    elf = tmp_path / "prog.elf"
    subprocess.run(
        ["avr-gcc", "-mmcu=atmega328p", "-Os", "-fstack-usage", "-o", str(elf), str(c)],
        check=True,
        cwd=tmp_path,
        capture_output=True,
    )
    with_pointer = _report(elf, tmp_path)
    assert "main > via_pointer" in with_pointer.stdout
    as_table = _report(elf, tmp_path, "--tables", "hook")
    assert "main > leaf" in as_table.stdout
    assert "indirect call with no known targets" in as_table.stdout
