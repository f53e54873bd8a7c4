"""Starting and stopping the firmware simulators, beacon-sim (the core built natively) and beacon-avrsim
(simavr running the AVR ELF). Both take one command shape: ``--uart-pty`` prints
``pty: /dev/pts/N`` on stdout, ``--eeprom FILE``, ``--trace FILE``, ``--duration S``, ``--realtime``;
beacon-sim also ``--count N``, beacon-avrsim ``--elf``, ``--bus-log``, ``--quiet``.

``Simulator`` is a running process: it waits for the pty line and then until the beacon answers a Modbus
read (polling against a deadline: simavr runs slower than real time on a loaded machine), and on exit it
stops the process by its own id (SIGTERM, then SIGKILL) and reaps it. ``run_simulator`` is a batch run to
completion. ``leaked_simulators`` finds simulator processes of this test process still alive.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import IO

from support.builds import ROOT, SIMULATORS, simulator_path
from support.raw_bus import RawBus


def run_simulator(
    kind: str, *args: str, check: bool = True, timeout: float = 120.0
) -> subprocess.CompletedProcess[str]:
    """Run ``kind ARGS`` to completion (a batch run: ``--duration``, no pty) and return its output;
    with ``check`` a non-zero exit is an assertion naming the command and its stderr."""
    cmd = [str(simulator_path(kind)), *args]
    for attempt in range(5):
        try:
            res = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, check=False, cwd=ROOT
            )
            break
        except OSError:  # ETXTBSY/ENOENT while a concurrent `make` relinks the binary
            if attempt == 4:
                raise
            time.sleep(1.0)
    if check and res.returncode != 0:
        raise AssertionError(f"{kind} {' '.join(args)} exited {res.returncode}: {res.stderr}")
    return res


def make_eeprom(path: Path, settings: dict[str, object]) -> Path:
    """A 1 KiB EEPROM image holding ``settings`` (register names, beacon-sim ``--set`` syntax). beacon-sim
    runs the same core as the AVR build, so it writes the config-store layout both read."""
    if path.exists():
        path.unlink()
    sets = [a for key, value in settings.items() for a in ("--set", f"{key}={value}")]
    run_simulator("beacon-sim", "--eeprom", str(path), "--duration", "0.001", *sets, timeout=30)
    assert path.stat().st_size == 1024
    return path


class Simulator:
    """One running simulator. With ``uart_pty`` (the default) ``port`` is its pty, and the constructor
    returns once beacon ``ready_address`` answers (``ready_address=None``: do not wait, e.g. while a
    bootloader owns the UART). ``realtime`` paces virtual time to the wall clock (both simulators do
    so anyway on a pty: the host's Modbus timeouts are wall-clock). ``elf`` and ``bus_log`` are
    beacon-avrsim's, ``count`` beacon-sim's; ``extra`` are further options, passed as they are."""

    def __init__(
        self,
        kind: str,
        *,
        eeprom: Path | None = None,
        trace: Path | None = None,
        bus_log: Path | None = None,
        elf: Path | None = None,
        count: int | None = None,
        duration: float | None = None,
        realtime: bool = True,
        uart_pty: bool = True,
        quiet: bool = False,
        extra: tuple[str, ...] | list[str] = (),
        ready_address: int | None = 1,
        ready_timeout: float = 30.0,
    ) -> None:
        self.kind = kind
        self.eeprom, self.trace, self.bus_log = eeprom, trace, bus_log
        self.uart_pty = uart_pty
        self.ready_address, self.ready_timeout = ready_address, ready_timeout
        self.command = [str(simulator_path(kind))]
        if uart_pty:
            self.command.append("--uart-pty")
        if realtime:
            self.command.append("--realtime")
        for flag, value in (
            ("--eeprom", eeprom),
            ("--trace", trace),
            ("--bus-log", bus_log),
            ("--elf", elf),
            ("--count", count),
            ("--duration", duration),
        ):
            if value is not None:
                self.command += [flag, str(value)]
        if quiet:
            self.command.append("--quiet")
        self.command += [str(a) for a in extra]
        self.proc: subprocess.Popen[bytes] | None = None
        self.port = ""
        self.returncode: int | None = None
        self._stderr: IO[bytes] | None = None
        self.start()

    # ---- life cycle ----
    def start(self) -> None:
        """Start the process; with a pty, wait for its name and until the beacon answers."""
        assert self.proc is None, f"{self.kind} is already running"
        self._stderr = tempfile.TemporaryFile()
        self.returncode = None
        self.proc = subprocess.Popen(
            self.command,
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE if self.uart_pty else subprocess.DEVNULL,
            stderr=self._stderr,
        )
        if not self.uart_pty:
            return
        try:
            self.port = self._read_pty_line()
            # keep the pipe from filling up and blocking the simulator
            threading.Thread(target=_drain, args=(self.proc.stdout,), daemon=True).start()
            if self.ready_address is not None:
                with self.open_bus() as bus:
                    bus.wait_answering(self.ready_address, self.ready_timeout)
        except BaseException:
            self.kill()
            raise

    def _read_pty_line(self) -> str:
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        buf = b""
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            r, _, _ = select.select([fd], [], [], 0.1)
            if r:
                chunk = os.read(fd, 4096)
                if not chunk:
                    break
                buf += chunk
                for line in buf.decode(errors="replace").split("\n")[:-1]:  # complete lines only
                    if line.startswith("pty: ") and os.path.exists(line[5:].strip()):
                        return line[5:].strip()
            elif self.proc.poll() is not None:
                break
        raise AssertionError(
            f"{self.kind} printed no 'pty: ' line; stdout {buf[:300]!r}, stderr {self.stderr()[-500:]!r}"
        )

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def poll(self) -> int | None:
        """The exit status once the process has ended (it stays known after ``stop``)."""
        if self.proc is not None and self.proc.poll() is not None:
            self._reap()
        return self.returncode

    def wait(self, timeout: float = 30.0) -> int:
        """Wait for the process to end by itself (``--duration``, a power cut); its exit status."""
        if self.proc is not None:
            self.proc.wait(timeout=timeout)
            self._reap()
        assert self.returncode is not None
        return self.returncode

    def stop(self, timeout: float = 30.0) -> int | None:
        """Stop gracefully (SIGTERM: the trace file is completed), SIGKILL if it does not exit; reap.
        Returns the exit status (negative: killed by that signal)."""
        if self.proc is None:
            return self.returncode
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self._reap()
        return self.returncode

    def kill(self) -> None:
        """Kill abruptly (a power cut, a crashed simulator) and reap."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self._reap()

    def restart(self) -> None:
        """Stop and start again with the same options (same EEPROM file: a power cycle)."""
        self.stop()
        self.start()

    def _reap(self) -> None:
        assert self.proc is not None
        self.returncode = self.proc.wait(timeout=10)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self.proc = None

    def stderr(self) -> str:
        """What the simulator wrote to stderr so far (its last start)."""
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    # ---- talking to it ----
    def open_bus(self, baud: int = 19200) -> RawBus:
        """A raw Modbus connection on the pty (see support.raw_bus)."""
        assert self.port, f"{self.kind} was started without --uart-pty"
        return RawBus(self.port, baud, alive=self.alive)

    def __enter__(self) -> Simulator:  # noqa: PYI034
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def __repr__(self) -> str:
        pid = self.proc.pid if self.proc is not None else None
        return f"Simulator({self.kind}, pid={pid}, port={self.port!r})"


def _drain(stream: IO[bytes]) -> None:
    try:
        while stream.read(4096):
            pass
    except (OSError, ValueError):
        pass


def leaked_simulators(kill: bool = True) -> list[str]:
    """Simulator processes that are children of this process and still alive, as "kind (pid N): cmd";
    with ``kill`` they are killed and reaped so that one leak does not disturb later tests."""
    names = {p.name for p in SIMULATORS.values()}
    me = os.getpid()
    found: list[str] = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        pid = int(entry)
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            state, ppid = stat.rsplit(")", 1)[1].split()[:2]
            if int(ppid) != me or state == "Z":
                continue
            exe = os.readlink(f"/proc/{pid}/exe").removesuffix(" (deleted)")
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
        except (OSError, ValueError, IndexError):
            continue  # ended meanwhile
        if Path(exe).name not in names:
            continue
        found.append(f"{Path(exe).name} (pid {pid}): {cmd}")
        if kill:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
    return found
