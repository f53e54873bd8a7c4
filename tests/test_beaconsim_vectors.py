"""Every shared vector (protocol/vectors/*.vec) through the whole native firmware — config in EEPROM, app,
edge generator, host port, trace file: the trace's edges are the vector's edges tick for tick."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.builds import ROOT
from support.simulators import run_simulator
from support.traces import trace_ticks

VECTORS = sorted((ROOT / "protocol" / "vectors").glob("*.vec"))


def read_vector(path: Path) -> tuple[dict[str, str], np.ndarray, np.ndarray, int]:
    head: dict[str, str] = {}
    rows: list[tuple[int, int, int]] = []
    end = None
    in_edges = False
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if in_edges:
            if parts[0] == "end":
                end = int(parts[1])
                break
            rows.append((int(parts[0]), int(parts[1]), int(parts[2])))
        elif parts[0] == "edges":
            in_edges = True
        else:
            head[parts[0]] = parts[1] if len(parts) > 1 else ""
    assert end is not None, f"{path.name}: no end line"
    ticks = np.array([r[0] for r in rows], dtype=np.int64)
    levels = np.array([(r[1], r[2]) for r in rows], dtype=np.uint8).reshape(-1, 2)
    return head, ticks, levels, end


def test_there_are_vectors():
    assert len(VECTORS) >= 60


@pytest.mark.parametrize("path", VECTORS, ids=lambda p: p.stem)
def test_beacon_sim_reproduces_vector(tmp_path, path):
    head, want_ticks, want_levels, end = read_vector(path)
    clock = int(head["clock_hz"])
    sets = {
        "coding": head["coding"],
        "id": head["id"],
        "bits": head["bits"],
        "header": head["header"],
        "led_keys": head["led_keys"],
        "symbol_period": head["symbol_period_q16"],
        "carrier_n": head["carrier_n"],
        "hf_half_period": head["hf_half_period"],
    }
    args: list[str] = []
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    trace = tmp_path / "v.trace"
    duration = (end + 10) / clock  # a little past the end; rows at or after `end` are dropped below
    run_simulator(
        "beacon-sim",
        "--clock-hz",
        str(clock),
        "--duration",
        f"{duration:.9f}",
        "--trace",
        str(trace),
        *args,
    )
    header, ticks, levels = trace_ticks(trace)
    assert header["clock_hz"] == str(clock)
    keep = ticks < end
    assert keep.sum() == len(want_ticks)
    assert (ticks[keep] == want_ticks).all()
    assert (levels[keep] == want_levels).all()
