"""Edge-trace files (ringdot.formats.trace; docs/formats.md, SPEC §5): round trips and malformed
input."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.errors import FormatError
from ringdot.formats.trace import read_trace, write_trace
from ringdot.protocol import EdgeTrace, default_timing, encode, packet_edges


def test_trace_round_trip_recovers_ticks(tmp_path):
    p = encode("upsook", 21, 5, led_keys="both")
    t = default_timing("upsook", 60.0, 5)
    ticks, levels = packet_edges(p, t, 3)
    tr = EdgeTrace.from_edges(
        ticks, levels, t.clock_hz, header={"coding": "upsook", "id": "21", "bits": "5"}
    )
    path = tmp_path / "a.trace"
    write_trace(path, tr, t.clock_hz)
    text = path.read_text().splitlines()
    assert "# clock_hz=16000000" in text and "# coding=upsook" in text
    first = [ln for ln in text if not ln.startswith("#")][:2]
    assert first[0] == "0 1 1" and first[1] == "25000 0 0"  # 400 ticks at 16 MHz = 25000 ns
    back = read_trace(path)
    assert np.array_equal(np.rint(back.t * t.clock_hz).astype(np.int64), ticks)
    assert np.array_equal(back.levels, levels)
    assert back.header["id"] == "21"


def test_periodic_trace_round_trip(tmp_path):
    p = encode("rupsook", 5, 3)
    t = default_timing("rupsook", 30.0, 3)
    tr = EdgeTrace.from_packet(p, t)
    path = tmp_path / "p.trace"
    write_trace(path, tr, t.clock_hz)
    back = read_trace(path)
    assert back.period == pytest.approx(tr.period, rel=1e-15)
    q = np.linspace(0, 3 * tr.period, 50)
    assert np.allclose(back.on_time(q, q + 1e-4), tr.on_time(q, q + 1e-4), atol=1e-6)


@pytest.mark.parametrize(
    "body, match",
    [
        ("# clock_hz=16000000\n0 1 1\n100 2 0\n", ":3: expected levels 0 or 1"),
        ("# clock_hz=16000000\n0 1\n", ":2: expected 't_ns ring dot'"),
        ("# clock_hz=16000000\n0 1 1\nabc 0 0\n", ":3: expected 't_ns ring dot'"),
        ("# clock_hz=16000000\n0 1 1\n-5 0 0\n", ":3: expected 't_ns ring dot'"),
        ("# clock_hz=16000000\n0 1 1\n" + "9" * 30 + " 0 0\n", ":3: expected 't_ns ring dot'"),
        ("# clock_hz=16000000\n9223372036854775808 1 1\n", ":2: expected levels 0 or 1 and t_ns"),
        ("# clock_hz=16000000\n100 1 1\n50 0 0\n", ":3: expected edge times not to decrease"),
        ("0 1 1\n", "trace: expected a '# clock_hz=...' header"),
        ("# clock_hz=-3\n0 1 1\n", ":1: expected clock_hz= a positive number"),
        ("# x=1\n# clock_hz=inf\n0 1 1\n", ":2: expected clock_hz= a positive number"),
        ("# clock_hz=16000000 period_s=nan\n0 1 1\n", ":1: expected period_s= a positive"),
        ("# clock_hz=16000000\n", ": expected edge lines"),
    ],
)
def test_malformed_traces(tmp_path, body, match):
    path = tmp_path / "bad.trace"
    path.write_text(body)
    with pytest.raises(FormatError, match=match):
        read_trace(path)


def test_trace_tail_reads_a_growing_part_file_line_by_line(tmp_path):
    from ringdot.formats.trace import TraceTail

    final = tmp_path / "b.trace"
    part = tmp_path / "b.trace.part"
    tail = TraceTail(final)
    tail.poll()  # nothing written yet
    assert tail.last_ns is None
    part.write_bytes(b"# clock_hz=16000000 id=3\n0 1 1\n2500")
    tail.poll()
    assert tail.header == {"clock_hz": "16000000", "id": "3"} and tail.last_ns == 0
    with open(part, "ab") as fh:
        fh.write(b"0 0 1\n")
    tail.poll()  # the partial line completed
    t, levels = tail.arrays()
    assert t.tolist() == [0, 25000] and levels.tolist() == [[1, 1], [0, 1]]
    part.rename(final)
    with open(final, "ab") as fh:
        fh.write(b"30000 1 x\n")
    with pytest.raises(FormatError, match=r"b.trace:4: expected 't_ns ring dot'"):
        tail.poll()
