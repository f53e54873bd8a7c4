"""The CAN variant's budget: beacon-can.elf fits the ATmega328P next to the bootloader, with its
static RAM plus worst-case stack inside the RAM, as ``make -C firmware all`` reports it (the object
dictionary passed as ``--tables``: it holds no function pointers; the tool's own tests are in
test_avrsim_stack_report.py)."""

from __future__ import annotations

import re

from ringdot import board
from support.builds import BUILD, require_build
from support.stack_tool import stack_report

CAN_ELF = BUILD / "avr" / "beacon-can.elf"


def test_the_can_variant_fits_and_reports():
    require_build(CAN_ELF)
    r = stack_report(CAN_ELF, CAN_ELF.parent / "can", "--tables", "rd_od_rows", ram=board.RAM_BYTES)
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
