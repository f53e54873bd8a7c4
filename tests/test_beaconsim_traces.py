"""beacon-sim (firmware core built natively) writes edge traces that are exactly the SPEC §4 edges of the
Python implementation, carry a correct header, and decode with the host decoders to the configured ID;
``--count`` gives one trace per beacon, ``--duration`` ends cleanly."""

from __future__ import annotations

import pytest
from ringdot.protocol.lookup import is_valid_id
from support.beacon_config import CLOCK_HZ, Beacon, decode_trace
from support.simulators import run_simulator
from support.traces import trace_ticks

BEACONS = [
    Beacon("rupsook", 37, 9, "long", "ring_dot"),
    Beacon("rupsook", 301, 9, "short", "ring"),
    Beacon("rupsook", 48879, 16, "long", "both"),
    Beacon("tupsook", 300, 9, "long", "ring_dot"),
    Beacon("upsook", 21, 5, "long", "both"),
    Beacon("ufsook", 10, 5, "long", "ring"),
    Beacon("lookup", 37, 9, "long", "both"),
]


def _name(b: Beacon) -> str:
    return f"{b.coding}-{b.beacon_id}-{b.header}-{b.led_keys}"


@pytest.mark.parametrize("beacon", BEACONS, ids=_name)
def test_trace_equals_python_edges_and_decodes(tmp_path, beacon):
    assert beacon.coding != "lookup" or is_valid_id(beacon.beacon_id, beacon.bits)
    packet_s = beacon.packet_ticks_q16() / 65536 / CLOCK_HZ
    # RUPSOOK reads one packet over M / c frames (eq. 5.3); the others once per packet period
    m = beacon.packet().length
    reception_s = m * 3.6 / 2 / 30.0 if beacon.coding == "rupsook" else packet_s
    duration = max(1.0, 5 * reception_s + 0.1)
    trace = tmp_path / "beacon.trace"
    run_simulator(
        "beacon-sim", "--trace", str(trace), "--duration", f"{duration:.6f}", *beacon.set_args()
    )
    assert not trace.with_name(trace.name + ".part").exists()

    header, ticks, levels = trace_ticks(trace)
    t = beacon.timing
    assert header["clock_hz"] == str(CLOCK_HZ)
    assert header["address"] == "1"
    assert header["coding"] == beacon.coding
    assert header["id"] == str(beacon.beacon_id)
    assert header["bits"] == str(beacon.bits)
    assert header["header"] == beacon.header
    assert header["led_keys"] == beacon.led_keys
    assert header["symbol_period_q16"] == str(t.symbol_period_q16)
    assert header["carrier_n"] == str(t.carrier_n)
    assert header["hf_half_period"] == str(t.hf_half_period)
    assert header["program_error"] == "0"

    # tick for tick the Python encoder + edge generator (SPEC §4), up to the end of the run
    end = round(duration * CLOCK_HZ)
    ref_ticks, ref_levels = beacon.reference_edges(end)
    assert ticks[-1] < end
    assert len(ticks) == len(ref_ticks)
    assert (ticks == ref_ticks).all()
    assert (levels == ref_levels).all()

    # and a camera at the nominal frame rate reads the configured ID
    ids = decode_trace(trace, beacon, 0.01, duration - 0.01)
    assert ids, f"{_name(beacon)}: nothing decoded"
    assert set(ids) == {beacon.beacon_id}


def test_count_8_writes_eight_traces_at_consecutive_addresses(tmp_path):
    b = Beacon("rupsook", 5, 9)
    run_simulator("beacon-sim",
        "--count", "8", "--trace", str(tmp_path / "t{address}.trace"), "--eeprom",
        str(tmp_path / "bus.eep"), "--duration", "0.5", *b.set_args(),
    )  # fmt: skip
    for address in range(1, 9):
        header, ticks, _ = trace_ticks(tmp_path / f"t{address}.trace")
        assert header["address"] == str(address)
        assert header["beacon"] == str(address)
        assert header["id"] == "5"
        assert len(ticks) > 100
        assert (tmp_path / f"bus.eep.{address}").stat().st_size == 1024
    # without a placeholder the files get the suffix .k
    run_simulator(
        "beacon-sim", "--count", "3", "--trace", str(tmp_path / "plain.trace"), "--duration", "0.1"
    )
    for k in (1, 2, 3):
        header, _, _ = trace_ticks(tmp_path / f"plain.trace.{k}")
        assert header["address"] == str(k)


def test_duration_is_virtual_and_the_trace_complete(tmp_path):
    b = Beacon("upsook", 9, 5, led_keys="ring")
    trace = tmp_path / "d.trace"
    run_simulator("beacon-sim", "--trace", str(trace), "--duration", "1.25", *b.set_args())
    _, ticks, levels = trace_ticks(trace)
    end = int(1.25 * CLOCK_HZ)
    assert ticks[0] == 0
    assert ticks[-1] < end
    # the dot is constant off with ring keys; the last edges are inside the last HF/MARK symbols
    assert not levels[:, 1].any()
    ref_ticks, _ = b.reference_edges(end)
    assert ticks[-1] == ref_ticks[-1]
    # a 0-second run still writes the header and the levels at t = 0
    run_simulator("beacon-sim", "--trace", str(trace), "--duration", "0")
    header, ticks, _ = trace_ticks(trace)
    assert list(ticks) == [0] and header["coding"] == "rupsook"


def test_bad_arguments_exit_2_with_one_line(tmp_path):
    for args in (
        ["--duration", "1", "--set", "coding=nonsense"],
        ["--duration", "1", "--set", "bits=17"],
        [
            "--duration",
            "1",
            "--set",
            "coding=lookup",
            "--set",
            "bits=7",
            "--set",
            "id=112",
        ],
        ["--duration", "-1"],
        ["--bogus"],
        [],
    ):
        res = run_simulator("beacon-sim", *args, check=False)
        assert res.returncode == 2, args
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    (tmp_path / "short.eep").write_bytes(b"\xff" * 100)
    res = run_simulator(
        "beacon-sim", "--duration", "1", "--eeprom", str(tmp_path / "short.eep"), check=False
    )
    assert res.returncode == 2 and "1024" in res.stderr
    assert run_simulator("beacon-sim", "--help").stdout.startswith("usage: beacon-sim")


def test_count_continues_after_the_saved_address_of_beacon_1(tmp_path):
    eep = tmp_path / "bus.eep"
    run_simulator(
        "beacon-sim",
        "--eeprom",
        str(tmp_path / "bus.eep.1"),
        "--duration",
        "0.01",
        "--set",
        "address=20",
    )
    run_simulator(
        "beacon-sim",
        "--count",
        "3",
        "--eeprom",
        str(eep),
        "--trace",
        str(tmp_path / "t{n}"),
        "--duration",
        "0.01",
    )
    assert [trace_ticks(tmp_path / f"t{k}")[0]["address"] for k in (1, 2, 3)] == [
        "20",
        "21",
        "22",
    ]
