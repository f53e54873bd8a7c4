#!/usr/bin/env python3
"""Flash/RAM use and worst-case stack depth of an AVR ELF.

Stack depth: per-function frame sizes come from gcc's ``-fstack-usage`` files (``*.su``); functions
without one (avr-libc, libgcc) are measured from their disassembly (pushes plus ``sbiw/subi`` of the
frame pointer). The call graph comes from ``avr-objdump -d``: ``call``/``rcall`` add the callee's
depth plus the 2-byte return address; ``jmp``/``rjmp`` into another function is a tail call;
``icall`` may reach any function whose word address is stored in the data image (function-pointer
tables such as ``rd_port``). Interrupt handlers (``__vector_N``) nest only when they enable
interrupts themselves (a ``sei`` in the handler's own code, e.g. ``ISR_NOBLOCK``); each handler runs
at most once in a chain of nested handlers. The worst case is therefore the deepest path from
``main`` plus every nesting handler plus the deepest other handler, each with its 2-byte interrupt
return address.

Exit status 1 when the flash image exceeds ``--flash-limit`` or a cycle makes the depth unbounded.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

FUNC_RE = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
INSN_RE = re.compile(r"^\s*([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(\S+)\s*(.*)$")
TARGET_RE = re.compile(r"<([^>+]+)(\+0x[0-9a-f]+)?>")
FRAME_RE = re.compile(r"(?:sbiw\s+r28,\s*0x([0-9a-f]+))|(?:subi\s+r28,\s*0x([0-9a-f]+))")
RETURN_ADDRESS = 2  # bytes pushed by call/rcall and by an interrupt on a 32 KB part


def run(cmd: list[str]) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def read_su(su_dir: Path) -> dict[str, int]:
    """Function name -> static frame size from every ``.su`` file below ``su_dir``."""
    sizes: dict[str, int] = {}
    for su in su_dir.rglob("*.su"):
        for line in su.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) >= 2:
                name = parts[0].rsplit(":", 1)[-1]
                sizes[name] = max(sizes.get(name, 0), int(parts[1]))
    return sizes


def disassemble(elf: Path) -> dict[str, list[tuple[str, str]]]:
    """Function name -> list of (mnemonic, operands)."""
    funcs: dict[str, list[tuple[str, str]]] = {}
    current: list[tuple[str, str]] | None = None
    for line in run(["avr-objdump", "-d", str(elf)]).splitlines():
        m = FUNC_RE.match(line)
        if m:
            current = funcs.setdefault(m.group(2), [])
            continue
        m = INSN_RE.match(line)
        if m and current is not None:
            current.append((m.group(2), m.group(3)))
    return funcs


def function_addresses(elf: Path) -> dict[int, str]:
    """Word address -> function name (code symbols of type FUNC)."""
    out: dict[int, str] = {}
    for line in run(["avr-nm", "--defined-only", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "tT":
            addr = int(parts[0], 16)
            if addr < 0x800000:
                out[addr // 2] = parts[2]
    return out


# Indirect calls whose targets are set in code, so their addresses are not in the data image: the
# Modbus server calls the register handlers through rd_mb_handler, which commission.c fills in.
CODE_POINTER_CALLS = {"rd_mb_process": ("rd_regs_read", "rd_regs_write", "rd_serial_ops")}


def pointer_targets(
    elf: Path, addrs: dict[int, str], tables: frozenset[str] = frozenset()
) -> set[str]:
    """Functions whose word address appears as a 16-bit little-endian value in .data/.rodata,
    outside the data objects named in ``tables`` (constant tables known to hold no pointers, e.g.
    the CANopen object dictionary, whose indexes 0x2000.. look like word addresses)."""
    text = run(["avr-objdump", "-s", "-j", ".data", str(elf)]) if _has(elf, ".data") else ""
    data = bytearray()
    start = 0
    for line in text.splitlines():
        m = re.match(r"^\s*([0-9a-f]+) ((?:[0-9a-f]{2,8} ?){1,4})", line)
        if m:
            if not data:
                start = int(m.group(1), 16)
            data += bytes.fromhex(m.group(2).replace(" ", ""))
    text_bytes = _string_bytes(data)
    if tables:
        for line in run(["avr-nm", "-S", str(elf)]).splitlines():
            parts = line.split()
            if len(parts) == 4 and parts[3] in tables:
                at, size = int(parts[0], 16) - start, int(parts[1], 16)
                text_bytes.update(range(at, at + size))
    found = set()
    for i in range(len(data) - 1):
        if i in text_bytes or i + 1 in text_bytes:
            continue  # a string literal (e.g. "t-" of "ringdot-beacon" looked like one) or table
        word = data[i] | (data[i + 1] << 8)
        if word in addrs and not addrs[word].startswith("__"):  # not vectors or runtime
            found.add(addrs[word])
    return found


def _string_bytes(data: bytearray) -> set[int]:
    """Offsets of bytes in NUL-terminated runs of at least 4 printable ASCII characters: C string
    literals (AVR keeps them in .data), not function pointers."""
    out: set[int] = set()
    start = 0
    for i, b in enumerate(data):
        if 0x20 <= b <= 0x7E:
            continue
        if b == 0 and i - start >= 4:
            out.update(range(start, i))
        start = i + 1
    return out


def _has(elf: Path, section: str) -> bool:
    return section in run(["avr-objdump", "-h", str(elf)])


def local_size(name: str, body: list[tuple[str, str]], su: dict[str, int]) -> int:
    if name in su:
        return su[name]
    size = sum(1 for mnem, _ in body if mnem == "push")
    for mnem, ops in body:
        m = FRAME_RE.search(f"{mnem} {ops}")
        if m:
            size += int(m.group(1) or m.group(2), 16)
    return size


def analyse(
    elf: Path, su_dir: Path, tables: frozenset[str] = frozenset()
) -> tuple[int, int, str, int, str, list[str]]:
    """(main depth, main path, ISR depth, ISR name, warnings)."""
    su = read_su(su_dir)
    funcs = disassemble(elf)
    addrs = function_addresses(elf)
    icall_targets = pointer_targets(elf, addrs, tables)
    warnings: list[str] = []
    memo: dict[str, tuple[int, list[str]]] = {}
    active: set[str] = set()

    def depth(name: str) -> tuple[int, list[str]]:
        if name in memo:
            return memo[name]
        if name in active:
            raise RecursionError(name)
        active.add(name)
        body = funcs.get(name, [])
        own = local_size(name, body, su)
        best, best_path = 0, []
        for mnem, ops in body:
            callees: list[tuple[str, int]] = []
            if mnem in ("call", "rcall", "jmp", "rjmp"):
                m = TARGET_RE.search(ops)
                if m and m.group(2) is None and m.group(1) in funcs:
                    is_call = mnem.endswith("call")
                    if m.group(1) == name and not is_call:
                        continue  # a jump to its own start is a loop
                    callees.append((m.group(1), RETURN_ADDRESS if is_call else 0))
            elif mnem in ("icall", "eicall"):
                if not icall_targets:
                    warnings.append(f"{name}: indirect call with no known targets")
                targets = icall_targets | set(CODE_POINTER_CALLS.get(name, ()))
                callees += [(t, RETURN_ADDRESS) for t in sorted(targets) if t != name]
            for callee, extra in callees:
                if extra == 0 and callee in active:
                    continue  # a tail jump back into a running function: its frame is already counted
                d, p = depth(callee)
                if d + extra > best:
                    best, best_path = d + extra, p
        active.discard(name)
        memo[name] = (own + best, [name, *best_path])
        return memo[name]

    main_depth, main_path = depth("main")
    # handlers that enable interrupts can be interrupted: all of them may be stacked, plus the
    # deepest of the others innermost
    nesting: list[tuple[str, int]] = []
    plain_depth, plain_name = 0, ""
    for name in sorted(funcs):
        if re.fullmatch(r"__vector_\d+", name):
            d, _ = depth(name)
            if any(mnem == "sei" for mnem, _ in funcs[name]):
                nesting.append((name, d))
            elif d > plain_depth or not plain_name:
                plain_depth, plain_name = d, name
    chain = nesting + ([(plain_name, plain_depth)] if plain_name else [])
    if not chain:
        return main_depth, main_path, 0, "-", warnings
    # reported as one figure: the sum of the chain's handlers and the return addresses between them
    isr_depth = sum(d for _, d in chain) + RETURN_ADDRESS * (len(chain) - 1)
    isr_name = "+".join(n for n, _ in chain)
    return main_depth, main_path, isr_depth, isr_name, warnings


def sizes(elf: Path) -> tuple[int, int]:
    """(flash bytes, static RAM bytes) from ``avr-size -A``."""
    sec: dict[str, int] = {}
    for line in run(["avr-size", "-A", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sec[parts[0]] = int(parts[1])
    flash = sec.get(".text", 0) + sec.get(".data", 0)
    ram = sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)
    return flash, ram


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", type=Path, required=True)
    ap.add_argument("--su-dir", type=Path, required=True)
    ap.add_argument("--flash-limit", type=int, required=True)
    ap.add_argument("--ram", type=int, default=2048)
    ap.add_argument(
        "--tables",
        default="",
        help="comma-separated data objects that hold no function pointers",
    )
    args = ap.parse_args()
    flash, ram = sizes(args.elf)
    tables = frozenset(t for t in args.tables.split(",") if t)
    try:
        main_depth, main_path, isr_depth, isr_name, warnings = analyse(
            args.elf, args.su_dir, tables
        )
    except RecursionError as exc:
        print(f"stack: unbounded (recursion through {exc})", file=sys.stderr)
        return 1
    worst = main_depth + isr_depth + RETURN_ADDRESS
    print(f"avr: flash {flash} / {args.flash_limit} bytes ({100 * flash / args.flash_limit:.1f} %)")
    print(
        f"avr: static RAM {ram} / {args.ram} bytes; stack worst case {worst} bytes "
        f"(main {main_depth}: {' > '.join(main_path)}; + ISR {isr_name} {isr_depth} + 2)"
    )
    print(f"avr: RAM left after static data and worst-case stack: {args.ram - ram - worst} bytes")
    for w in sorted(set(warnings)):
        print(f"avr: warning: {w}")
    if flash > args.flash_limit:
        print(
            f"avr: error: flash image {flash} bytes exceeds {args.flash_limit} "
            "(32 KB minus the optiboot section)",
            file=sys.stderr,
        )
        return 1
    if ram + worst > args.ram:
        print(
            "avr: error: static RAM plus worst-case stack exceed the RAM",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
