"""Start and stop the firmware simulators (beacon-sim, beacon-avrsim) for the host device-tool
system tests.

Both share one command shape (DESIGN.md): ``--uart-pty`` prints ``pty: /dev/pts/N`` on stdout,
``--eeprom FILE``, ``--trace FILE``, ``--realtime``; beacon-sim also ``--count N``. Modbus over the
pty needs real-time pacing (the host's timeouts are wall-clock). Every simulator is stopped by its
own process id.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from ringdot.device.modbus_client import BeaconClient

ROOT = Path(__file__).resolve().parents[1]
SIMULATORS = {
    "beacon-sim": ROOT / "firmware" / "build" / "host" / "beacon-sim",
    "beacon-avrsim": ROOT / "firmware" / "build" / "sim" / "beacon-avrsim",
}
PYTHON_BIN = ROOT / ".venv" / "bin"


def sim_path(kind: str) -> Path:
    path = SIMULATORS[kind]
    if not path.exists():
        pytest.skip(f"{path.relative_to(ROOT)} is not built (make -C firmware all)")
    return path


class Simulator:
    """One running simulator process with its pty."""

    def __init__(
        self,
        kind: str,
        eeprom: Path,
        trace: Path | None = None,
        count: int | None = None,
        extra: tuple[str, ...] = (),
    ) -> None:
        self.kind = kind
        self.eeprom = eeprom
        self.trace = trace
        self.count = count
        self.extra = extra
        self.proc: subprocess.Popen[bytes] | None = None
        self.port = ""
        self.start()

    def start(self) -> None:
        cmd = [
            str(sim_path(self.kind)),
            "--uart-pty",
            "--realtime",
            "--eeprom",
            str(self.eeprom),
        ]
        if self.trace is not None:
            cmd += ["--trace", str(self.trace)]
        if self.count is not None:
            cmd += ["--count", str(self.count)]
        cmd += list(self.extra)
        self.proc = subprocess.Popen(
            cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL
        )
        self.port = self._read_pty_line()
        threading.Thread(target=self._drain, args=(self.proc.stdout,), daemon=True).start()
        self._wait_until_answering()

    def _wait_until_answering(self, limit_s: float = 10.0) -> None:
        """Block until beacon 1 answers: a fixed boot delay is too short when simavr runs slower
        than real time on a loaded machine (tests then see a first request time out)."""
        deadline = time.monotonic() + limit_s
        while time.monotonic() < deadline:
            assert self.proc is not None and self.proc.poll() is None, "simulator exited"
            with BeaconClient(self.port) as c:
                if c.probe():
                    return
            time.sleep(0.05)
        raise AssertionError(f"{self.kind} on {self.port}: no answer within {limit_s} s")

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
                    if line.startswith("pty: "):
                        name = line[5:].strip()
                        if os.path.exists(name):
                            return name
            elif self.proc.poll() is not None:
                break
        self.stop()
        raise AssertionError(f"{self.kind} printed no 'pty: ' line; stdout was {buf[:300]!r}")

    @staticmethod
    def _drain(
        stream,
    ) -> None:  # keep the pipe from filling up and blocking the simulator
        try:
            while stream.read(4096):
                pass
        except (OSError, ValueError):
            pass

    def stop(self) -> None:
        """Stop gracefully (SIGTERM), then kill if it does not exit."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self.proc = None

    def kill(self) -> None:
        """Kill abruptly (a power cut / crashed simulator)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)
        self.stop()

    def restart(self) -> None:
        self.stop()
        self.start()

    def __enter__(self) -> Simulator:  # noqa: PYI034
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def ringdot(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """Run ``ringdot ARGS`` in this process (same entry point as the console script, no interpreter start-up)
    and return its exit status and output like :func:`subprocess.run` would."""
    import contextlib
    import io

    from ringdot.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse usage errors
            code = int(exc.code or 0)
    return subprocess.CompletedProcess(["ringdot", *args], code, out.getvalue(), err.getvalue())


def ringdot_process(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """Run the installed ``ringdot`` console script as a separate process (as a user would)."""
    return subprocess.run(
        [str(PYTHON_BIN / "ringdot"), *args],
        check=False,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def mbpoll_holding(port: str, address: int, start: int, count: int) -> list[int]:
    """Read holding registers with Debian's mbpoll (independent Modbus master; 8N1 on a pty)."""
    res = subprocess.run(
        ["mbpoll", "-m", "rtu", "-a", str(address), "-b", "19200", "-P", "none", "-s", "1", "-0", "-1",
         "-t", "4", "-r", str(start), "-c", str(count), "-o", "1", port],
        check=False, capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    values: dict[int, int] = {}
    for line in res.stdout.splitlines():
        line = line.strip()
        if line.startswith("[") and "]:" in line:
            ref, _, val = line[1:].partition("]:")
            values[int(ref)] = int(val.split()[0])
    return [values[start + i] for i in range(count)]


def _live(trace: Path) -> Path:
    """beacon-sim writes FILE.part while it runs (renamed on exit)."""
    part = trace.with_name(trace.name + ".part")
    return part if part.exists() else trace


def trace_edges_after(trace: Path, t_from_ns: int) -> int:
    """Number of edges in a trace file at or after ``t_from_ns`` (is the beacon transmitting?)."""
    n = 0
    with open(_live(trace), encoding="ascii", errors="replace") as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            parts = line.split()
            if len(parts) >= 3 and int(parts[0]) >= t_from_ns:
                n += 1
    return n


def trace_last_ns(trace: Path) -> int:
    last = 0
    with open(_live(trace), encoding="ascii", errors="replace") as fh:
        for line in fh:
            if line[:1].isdigit():
                last = int(line.split()[0])
    return last


def trace_header(trace: Path) -> dict[str, str]:
    """``# key=value`` items of a trace file's header lines."""
    out: dict[str, str] = {}
    with open(_live(trace), encoding="ascii", errors="replace") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            for item in line[1:].split():
                k, sep, v = item.partition("=")
                if sep:
                    out[k] = v
    return out
