"""Flashing over a cable (``ringdot flash --port``) through optiboot and through our bootloader
(firmware/boot, which listens after an external reset too): beacon-avrsim runs the bootloader on a
pty, ``ringdot flash`` writes the real beacon.hex with avrdude, the beacon boots it, answers over
Modbus and transmits its ID.

The board starts with a different application (beacon-faults.elf, not stamped: our bootloader
finds no startable image and waits); opening the pty resets the MCU into the bootloader
(--reset-on-open, the DTR auto-reset). The flash image after the session must equal
beacon.hex, and the LED trace after the last reset must decode (host RUPSOOK decoder, simulated
camera) to the ID saved in the EEPROM. A corrupted hex file is refused before the port is touched.
"""

from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pytest
from ringdot.device.intel_hex import read_hex
from ringdot.formats.trace import read_trace
from ringdot.protocol import decode_samples
from support.builds import BOOTLOADER, FAULTS_ELF, HEX, OPTIBOOT, require_build
from support.cli import ringdot_process
from support.simulators import Simulator, make_eeprom
from support.traces import read_bus_log, wait_simulated

ID, BITS = 0x2D, 9


def _camera_samples(trace, t_start: float, t_end: float, fps: float = 30.0) -> np.ndarray:
    """Per-frame blob brightness of a ring/dot beacon: the ring (outer, larger) counts 3x the dot."""
    t0 = np.arange(t_start, t_end - 1e-3, 1 / fps)
    on = trace.on_time(t0, t0 + 200e-6)
    return 3.0 * on[:, 0] + 1.0 * on[:, 1]


@pytest.mark.slow
@pytest.mark.parametrize("bootloader", [OPTIBOOT, BOOTLOADER], ids=["optiboot", "firmware-boot"])
def test_flash_real_hex_through_the_cable(tmp_path, bootloader):
    require_build(FAULTS_ELF, HEX, bootloader)
    assert shutil.which("avrdude"), "avrdude (Debian package) is needed"
    eeprom = make_eeprom(tmp_path / "ee.bin", {"coding": "rupsook", "id": ID, "bits": BITS})
    trace_path, bus, dump = (
        tmp_path / "t.trace",
        tmp_path / "bus.log",
        tmp_path / "flash.bin",
    )
    with Simulator(
        "beacon-avrsim",
        eeprom=eeprom,
        trace=trace_path,
        bus_log=bus,
        duration=60,
        quiet=True,
        elf=FAULTS_ELF,
        extra=["--bootloader", bootloader, "--reset-on-open", "--flash-dump", dump],
        ready_address=None,  # opening the pty would reset into optiboot: the first open is avrdude's
    ) as sim:
        port = sim.port

        # a corrupted file is refused and nothing reaches the board
        bad = tmp_path / "bad.hex"
        lines = HEX.read_text().splitlines()
        lines[5] = lines[5][:-2] + ("00" if lines[5][-2:] != "00" else "01")
        bad.write_text("\n".join(lines) + "\n")
        r = ringdot_process("flash", "--port", port, "--firmware", str(bad), timeout=60)
        assert r.returncode == 2
        assert "checksum" in r.stderr and "Traceback" not in r.stderr
        time.sleep(0.2)
        assert not [e for e in read_bus_log(bus) if e[1] in ("rx", "reset")]

        r = ringdot_process(
            "flash", "--port", port, "--firmware", str(HEX), "--verify-info", "--json", timeout=120
        )
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["verified"] is True and out["signature"] == "0x1e950f"
        assert out["info"]["vendor"] == "ringdot" and out["info"]["product"] == "beacon"
        assert out["info"]["fw_version"] == out["info"]["expected_fw_version"]
        wait_simulated(bus, after_last_reset_s=5.0)  # LED trace of the new application
        assert sim.stop() == 0

    # every byte of beacon.hex (application and image trailer); the pages between them that the
    # image does not cover keep the old application's bytes (outside the trailer's CRC)
    image = dump.read_bytes()
    assert all(image[a] == v for a, v in read_hex(HEX).memory.items()), (
        "flash after the session differs from beacon.hex"
    )

    # the trace after the last reset (optiboot -> new application) decodes to the saved ID
    resets = [t for t, kind, _ in read_bus_log(bus) if kind == "reset"]
    trace = read_trace(trace_path)
    start = (resets[-1] - int(trace.header["program_start_ns"])) / 1e9 + 0.05
    samples = _camera_samples(trace, start, float(trace.t[-1]))
    assert samples.size > 110
    ids = [d.id for d in decode_samples("rupsook", BITS, samples)]
    assert ids and all(i == ID for i in ids), ids
