"""Running ``ringdot`` (in this process, or as the installed console script) and mbpoll, Debian's
independent Modbus master, against a simulator's pty."""

from __future__ import annotations

import contextlib
import io
import subprocess

from support.builds import ROOT

PYTHON_BIN = ROOT / ".venv" / "bin"


def ringdot(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """Run ``ringdot ARGS`` in this process (same entry point as the console script, no interpreter
    start-up) and return its exit status and output like :func:`subprocess.run` would. ``timeout`` is
    accepted for call compatibility with :func:`ringdot_process`; the command's own timeouts apply."""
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
    """Read holding registers with mbpoll (8N1 on a pty, 0-based references)."""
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
