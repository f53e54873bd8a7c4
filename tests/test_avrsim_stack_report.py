"""firmware/tools/stack_depth.py: the worst-case stack figure ``make firmware`` prints.

Small AVR programs with known frames: the deepest path must be found through direct calls, tail
jumps, function pointers and interrupt handlers; recursion must be reported as unbounded; the flash
limit must fail the build; ``--tables`` (data objects known to hold no function pointers, such as
the CAN build's object dictionary) take their words out of the indirect-call targets.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from ringdot import board
from support.builds import ELF, require_build
from support.stack_tool import build_program, stack_report

PROGRAM = r"""
#include <avr/interrupt.h>
#include <stdint.h>
volatile uint8_t sink;
__attribute__((noinline)) void leaf(void) { volatile uint8_t b[40]; b[0] = 1; sink = b[0]; }
__attribute__((noinline)) void middle(void) { volatile uint8_t b[60]; b[0] = 2; leaf(); sink = b[0]; }
__attribute__((noinline)) void via_pointer(void) { volatile uint8_t b[150]; b[0] = 3; sink = b[0]; }
void (*volatile hook)(void) = via_pointer;
ISR(TIMER1_COMPA_vect) { volatile uint8_t b[10]; b[0] = 4; sink = b[0]; }
int main(void) { middle(); hook(); for (;;) {} }
"""

NESTING = r"""
#include <avr/interrupt.h>
#include <stdint.h>
volatile uint8_t sink;
ISR(TIMER0_COMPA_vect, ISR_NOBLOCK) { volatile uint8_t b[30]; b[0] = 5; sink = b[0]; }
ISR(USART_RX_vect) { volatile uint8_t b[20]; b[0] = UDR0; sei(); sink = b[0]; }
ISR(TIMER1_COMPA_vect) { volatile uint8_t b[10]; b[0] = 4; sink = b[0]; }
ISR(TIMER1_COMPB_vect) { volatile uint8_t b[12]; b[0] = 4; sink = b[0]; }
int main(void) { for (;;) {} }
"""

RECURSIVE = r"""
#include <stdint.h>
volatile uint8_t sink;
__attribute__((noinline)) uint8_t down(uint8_t n) { volatile uint8_t b[8]; b[0] = n;
    return n ? (uint8_t)(down((uint8_t)(n - 1)) + b[0]) : 0; }
int main(void) { sink = down(sink); for (;;) {} }
"""


def _frames(su_dir: Path) -> dict[str, int]:
    out = {}
    for line in next(su_dir.glob("*.su")).read_text().splitlines():
        name, size = line.split("\t")[:2]
        out[name.rsplit(":", 1)[-1]] = int(size)
    return out


def test_deepest_path_through_calls_pointers_and_isr(tmp_path):
    elf = build_program(tmp_path, PROGRAM)
    r = stack_report(elf, tmp_path)
    assert r.returncode == 0, r.stderr
    f = _frames(tmp_path)
    m = re.search(
        r"stack worst case (\d+) bytes \(main (\d+): ([^;]+); \+ ISR (\S+) (\d+)",
        r.stdout,
    )
    assert m, r.stdout
    worst, main_depth, path, isr, isr_depth = m.groups()
    # main -> via_pointer (150-byte frame, reached only through the function pointer) is deeper
    # than main -> middle -> leaf (60 + 40 bytes plus one more return address)
    assert path.strip() == "main > via_pointer"
    assert int(main_depth) == f["main"] + 2 + f["via_pointer"]
    assert isr == "__vector_11" and int(isr_depth) >= f["__vector_11"]
    assert int(worst) == int(main_depth) + int(isr_depth) + 2


def test_handlers_that_enable_interrupts_are_stacked(tmp_path):
    elf = build_program(tmp_path, NESTING)
    r = stack_report(elf, tmp_path)
    assert r.returncode == 0, r.stderr
    f = _frames(tmp_path)
    m = re.search(r"stack worst case (\d+) bytes \(main (\d+): [^;]+; \+ ISR (\S+) (\d+)", r.stdout)
    assert m, r.stdout
    worst, main_depth, chain, isr_depth = m.groups()
    # TIMER0_COMPA (vector 14) and USART_RX (18) enable interrupts: both may be interrupted, and
    # the deepest of the others (COMPB, 12-byte buffer) lies innermost
    assert chain.split("+") == ["__vector_14", "__vector_18", "__vector_12"]
    expected = f["__vector_14"] + f["__vector_18"] + f["__vector_12"] + 2 + 2
    assert int(isr_depth) == expected
    assert int(worst) == int(main_depth) + expected + 2


def test_recursion_is_unbounded_and_flash_limit_fails(tmp_path):
    elf = build_program(tmp_path, RECURSIVE)
    r = stack_report(elf, tmp_path)
    assert r.returncode == 1 and "unbounded" in r.stderr and "down" in r.stderr
    require_build(ELF)
    r = stack_report(ELF, ELF.parent / "app", limit=4096)
    assert r.returncode == 1 and "exceeds 4096" in r.stderr


def test_the_beacon_fits_and_reports(tmp_path):
    require_build(ELF)
    r = stack_report(ELF, ELF.parent / "app")
    assert r.returncode == 0, r.stderr
    flash = int(re.search(rf"flash (\d+) / {board.APP_FLASH_LIMIT}", r.stdout).group(1))
    size = subprocess.run(["avr-size", "-A", str(ELF)], capture_output=True, text=True, check=True)
    sec = {
        p[0]: int(p[1])
        for p in (ln.split() for ln in size.stdout.splitlines())
        if len(p) >= 2 and p[1].isdigit()
    }
    assert flash == sec[".text"] + sec[".data"] <= board.APP_FLASH_LIMIT
    # the edge worker (TIMER0_COMPA) and the UART receive handler enable interrupts, so an LED
    # compare interrupt may nest in both: all three are counted
    m = re.search(r"ISR (\S+) \d+", r.stdout)
    assert m, r.stdout
    assert set(m.group(1).split("+")) == {"__vector_14", "__vector_18", "__vector_11"} or set(
        m.group(1).split("+")
    ) == {"__vector_14", "__vector_18", "__vector_12"}


POINTER = r"""
#include <stdint.h>
volatile uint8_t sink;
__attribute__((noinline)) void leaf(void) { volatile uint8_t b[40]; b[0] = 1; sink = b[0]; }
__attribute__((noinline)) void via_pointer(void) { volatile uint8_t b[150]; b[0] = 3; sink = b[0]; }
void (*volatile hook)(void) = via_pointer;
int main(void) { leaf(); hook(); for (;;) {} }
"""


def test_tables_are_no_pointer_targets(tmp_path):
    elf = build_program(tmp_path, POINTER)
    with_pointer = stack_report(elf, tmp_path)
    assert "main > via_pointer" in with_pointer.stdout
    as_table = stack_report(elf, tmp_path, "--tables", "hook")
    assert "main > leaf" in as_table.stdout
    assert "indirect call with no known targets" in as_table.stdout
