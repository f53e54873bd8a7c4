"""Commissioning the real binary over its simulated RS-485 bus: ``ringdot beacon`` (pymodbus) unlocks,
sets ID and coding, applies, saves and reboots; the values survive the reboot, mbpoll (libmodbus) reads
them independently, the EEPROM file holds them, and the LED trace after the reboot decodes to the new ID.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time

import numpy as np
import pytest
from ringdot.formats.trace import read_trace
from ringdot.protocol import decode_samples
from support.cli import ringdot_process
from support.simulators import Simulator, run_simulator
from support.traces import read_bus_log, wait_simulated

NEW_ID = 0x4D


def _ringdot(*args: str) -> dict:
    r = ringdot_process(*args, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}


@pytest.mark.slow
def test_commission_save_reboot_read_back(tmp_path):
    assert shutil.which("mbpoll"), "mbpoll (Debian package) is needed"
    eeprom, trace_path, bus = (
        tmp_path / "ee.bin",
        tmp_path / "t.trace",
        tmp_path / "bus.log",
    )
    with Simulator(
        "beacon-avrsim", eeprom=eeprom, trace=trace_path, bus_log=bus, duration=60, quiet=True
    ) as sim:
        port = sim.port
        out = _ringdot(
            "beacon",
            "--port",
            port,
            "set",
            f"beacon_id={NEW_ID}",
            "coding=rupsook",
            "--apply",
            "--save",
            "--json",
        )
        assert out["applied"] and out["saved"]
        _ringdot("beacon", "--port", port, "reboot")
        time.sleep(0.5)
        got = _ringdot("beacon", "--port", port, "get", "beacon_id", "coding", "--json")
        assert got == {"beacon_id": NEW_ID, "coding": "rupsook"}
        r = subprocess.run(
            [
                "mbpoll",
                "-m",
                "rtu",
                "-a",
                "1",
                "-b",
                "19200",
                "-P",
                "even",
                "-t",
                "4",
                "-r",
                "1",
                "-c",
                "3",
                "-1",
                port,
            ],
            capture_output=True,
            text=True,
            timeout=30,
            check=False,
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert f"[1]: \t{NEW_ID}" in r.stdout and "[3]: \t2" in r.stdout
        wait_simulated(bus, after_last_reset_s=5.0)  # LED trace of the rebooted beacon
        assert sim.stop() == 0

    resets = [t for t, kind, _ in read_bus_log(bus) if kind == "reset"]
    assert len(resets) == 1  # the commanded reboot
    trace = read_trace(trace_path)
    start = (resets[-1] - int(trace.header["program_start_ns"])) / 1e9 + 0.05
    t0 = np.arange(start, float(trace.t[-1]) - 1e-3, 1 / 30)
    on = trace.on_time(t0, t0 + 200e-6)
    ids = [d.id for d in decode_samples("rupsook", 9, 3.0 * on[:, 0] + on[:, 1])]
    assert ids and all(i == NEW_ID for i in ids), ids

    # a second run from the same EEPROM file transmits the saved ID from power-on
    trace2 = tmp_path / "t2.trace"
    run_simulator(
        "beacon-avrsim", "--eeprom", str(eeprom), "--duration", "0.2", "--trace", str(trace2), "--quiet",
        timeout=60,
    )  # fmt: skip
    assert read_trace(trace2).header["id"] == str(NEW_ID)
