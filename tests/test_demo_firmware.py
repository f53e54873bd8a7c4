"""The demo's beacons run the real firmware: for every beacon of the embedded warehouse scenario, the
native simulator (beacon-sim, the firmware core built for the host) and the AVR simulator
(beacon-avrsim: simavr running the real ATmega328P ELF) produce the same LED edge trace.

Both start from the same factory EEPROM: beacon-sim stores the scenario's ``--set`` configuration
into an empty EEPROM file before it boots, and beacon-avrsim boots the ELF from a copy of that
file. The traces must agree edge for edge (timer ticks and LED levels) up to a constant start
offset (the AVR's boot time), and the headers must name the same program.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from ringdot.demo.run import beacon_sim_command, beacon_sim_path
from ringdot.demo.scenario import warehouse
from support.builds import ELF, require_build
from support.simulators import Simulator

DURATION_S = 1.0  # ~700 RUPSOOK symbols, 30 packets per beacon
CLOCK_HZ = 16_000_000


def _read(path: Path) -> tuple[dict[str, str], list[tuple[int, int, int]]]:
    """Header key/values and (tick, ring, dot) rows of an edge trace file."""
    header: dict[str, str] = {}
    rows: list[tuple[int, int, int]] = []
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            for item in line[1:].split():
                if "=" in item:
                    k, v = item.split("=", 1)
                    header[k] = v
            continue
        if line.strip():
            t_ns, ring, dot = line.split()
            # SPEC §5: t_ns = floor(tick * 1e9 / clock_hz + 1/2), so the tick is recovered exactly
            rows.append((round(int(t_ns) * CLOCK_HZ / 1e9), int(ring), int(dot)))
    return header, rows


def test_every_demo_beacon_traces_the_same_on_beacon_sim_and_beacon_avrsim(tmp_path):
    scenario = warehouse(short=True)
    sim = beacon_sim_path()
    require_build(ELF)
    native: dict[int, Path] = {}
    for b in scenario.site.beacons:
        eeprom = tmp_path / f"ee-{b.id}.bin"
        trace = tmp_path / f"sim-{b.id}.trace"
        cmd = beacon_sim_command(sim, scenario, b.id, trace, DURATION_S)
        subprocess.run(cmd + ["--eeprom", str(eeprom)], check=True, capture_output=True, timeout=60)
        shutil.copy(eeprom, tmp_path / f"avr-ee-{b.id}.bin")
        native[b.id] = trace
    # the AVR runs two at a time (the machine has two cores)
    ids = list(native)
    for k in range(0, len(ids), 2):
        sims = [
            Simulator(
                "beacon-avrsim",
                eeprom=tmp_path / f"avr-ee-{i}.bin",
                trace=tmp_path / f"avr-{i}.trace",
                duration=DURATION_S + 0.1,
                realtime=False,
                uart_pty=False,
                quiet=True,
                elf=ELF,
            )
            for i in ids[k : k + 2]
        ]
        for s in sims:
            assert s.wait(timeout=120) == 0, s.stderr()[-500:]

    for b in scenario.site.beacons:
        hs, es = _read(native[b.id])
        ha, ea = _read(tmp_path / f"avr-{b.id}.trace")
        opts = scenario.set_options(b.id)
        for h in (hs, ha):
            assert int(h["id"]) == b.id
            assert h["coding"] == "rupsook" and int(h["bits"]) == scenario.site.protocol.bits
            assert int(h["symbol_period_q16"]) == int(opts["symbol_period"])
            assert h["led_keys"] == "ring_dot" and h["header"] == "long"
        # ring/dot keys: the beacon is never dark, the dot is the ring's complement
        assert all(r != d for _, r, d in es) and all(r != d for _, r, d in ea)
        n = min(len(es), len(ea))
        assert n >= 0.95 * len(es) and n > 300, (b.id, len(es), len(ea))
        offset = ea[0][0] - es[0][0]
        shifted = [(t + offset, r, d) for t, r, d in es[:n]]
        assert shifted == ea[:n], f"beacon {b.id}: first difference at edge " + str(
            next(i for i in range(n) if shifted[i] != ea[i])
        )
