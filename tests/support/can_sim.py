"""The CAN variant on its simulated bus: ``beacon-sim --can`` (beacon-sim-can: the core built for
the host) or ``beacon-avrsim --can`` (the real beacon-can.elf in simavr with an MCP2515 model; with a count,
one simavr process per beacon behind one adapter), and a ``canopen`` Network on the SLCAN adapter either offers on a pty.

``CanSimulator(count, eeprom=..., extra=..., kind="beacon-sim")`` starts at construction and
returns once the first stdout line ``slcan: /dev/pts/N`` is there (``.port``); ``.stop()`` (SIGTERM, then SIGKILL, reaped),
``.restart()`` (same options and EEPROM files: a power cycle of every beacon), a context manager.
``network(port)`` is a connected ``canopen.Network`` (python-can's slcan interface, no 2 s sleep
after opening); ``lss_fast(network)`` shortens the LSS master's answer timeout, which the simulated
bus answers well within (every fastscan bit a beacon has set costs one timeout).
"""

from __future__ import annotations

import contextlib
import select
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import canopen
from ringdot import canopen_objects as co

from support.builds import AVRSIM, BEACON_SIM, BUILD, ROOT, require_build

BEACON_SIM_CAN = BUILD / "host" / "beacon-sim-can"
CAN_ELF = BUILD / "avr" / "beacon-can.elf"
LSS_TIMEOUT_S = 0.1


class CanSimulator:
    def __init__(
        self,
        count: int = 1,
        *,
        eeprom: Path | None = None,
        extra: tuple[str, ...] = (),
        kind: str = "beacon-sim",
    ) -> None:
        if kind == "beacon-avrsim":
            require_build(AVRSIM, CAN_ELF)
            self.command = [str(AVRSIM), "--can", "--quiet", "--elf", str(CAN_ELF)]
            if count > 1:
                self.command += ["--count", str(count)]
        else:
            require_build(BEACON_SIM, BEACON_SIM_CAN)
            self.command = [str(BEACON_SIM), "--can", "--count", str(count)]
        if eeprom is not None:
            self.command += ["--eeprom", str(eeprom)]
        self.command += list(extra)
        self.proc: subprocess.Popen[bytes] | None = None
        self.port = ""
        self.start()

    def start(self) -> None:
        assert self.proc is None
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            self.command, cwd=ROOT, stdout=subprocess.PIPE, stderr=self._stderr
        )
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], 10.0)
        line = self.proc.stdout.readline().decode() if ready else ""
        if not line.startswith("slcan: "):
            self.stop()
            raise AssertionError(f"{self.command}: no 'slcan:' line (got {line!r})")
        self.port = line.split(": ", 1)[1].strip()

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        proc, self.proc = self.proc, None
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout:
            proc.stdout.close()
        return proc.returncode

    def restart(self) -> None:
        self.stop()
        self.start()

    def stderr(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    def __enter__(self) -> CanSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


@contextlib.contextmanager
def network(port: str, bitrate: int = 250000) -> Iterator[canopen.Network]:
    net = canopen.Network()
    net.connect(interface="slcan", channel=port, bitrate=bitrate, sleep_after_open=0)
    try:
        yield net
    finally:
        net.disconnect()


def lss_fast(net: canopen.Network) -> canopen.lss.LssMaster:
    net.lss.RESPONSE_TIMEOUT = LSS_TIMEOUT_S
    return net.lss


def assign_node_ids(lss: canopen.lss.LssMaster, first_id: int) -> dict[int, int]:
    """LSS fastscan until nobody is left; each beacon found gets the next node-ID from
    ``first_id`` up, stored; returns {node-ID: LSS serial}."""
    found: dict[int, int] = {}
    misses = 0
    while misses < 3:  # an answer later than the timeout spoils one scan: scan again
        ok, ident = lss.fast_scan()
        if not ok:
            misses += 1
            continue
        misses = 0
        assert ident[:3] == [co.VENDOR_ID, co.PRODUCT_CODE, co.REVISION]
        node_id = first_id + len(found)
        lss.configure_node_id(node_id)
        lss.store_configuration()
        lss.send_switch_state_global(lss.WAITING_STATE)
        found[node_id] = ident[3]
    return found


def wait_for(predicate, timeout: float = 5.0, step: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()
