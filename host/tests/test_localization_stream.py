"""LineStream (the live JSON-lines writer): opened at the first line, flushed per line, written
through symlinks and FIFOs, nothing created by a stream that never wrote."""

from __future__ import annotations

import json
import os
import threading

import pytest
from ringdot.errors import ConfigError
from ringdot.localization.stream import LineStream


def test_each_line_is_on_disk_when_write_returns(tmp_path):
    out = tmp_path / "p.jsonl"
    out.write_text("an older run\n")
    s = LineStream(out)
    assert out.read_text() == "an older run\n"  # untouched until the first line
    s.write({"frame": 0, "x": float("nan")})
    assert out.read_text() == '{"frame":0,"x":null}\n'
    s.write({"frame": 1})
    assert len(out.read_text().splitlines()) == 2
    s.abort()  # what was delivered stays
    assert len(out.read_text().splitlines()) == 2


def test_a_stream_that_never_wrote_creates_nothing(tmp_path):
    s = LineStream(tmp_path / "p.jsonl")
    s.close()
    LineStream(tmp_path / "q.jsonl").abort()
    assert list(tmp_path.iterdir()) == []


def test_symlink_and_fifo_are_written_through(tmp_path):
    target = tmp_path / "real.jsonl"
    link = tmp_path / "link.jsonl"
    link.symlink_to(target)
    s = LineStream(link)
    s.write({"a": 1})
    s.close()
    assert link.is_symlink() and target.read_text() == '{"a":1}\n'

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.extend(open(fifo).read().splitlines()))
    reader.start()
    s = LineStream(fifo)
    for k in range(3):
        s.write({"k": k})
    s.close()
    reader.join(5)
    assert [json.loads(x)["k"] for x in got] == [0, 1, 2] and fifo.exists()


def test_bad_destinations_fail_at_construction(tmp_path):
    with pytest.raises(ConfigError, match="--out .*does not exist"):
        LineStream(tmp_path / "missing" / "p.jsonl")
    with pytest.raises(ConfigError, match="is a folder"):
        LineStream(tmp_path)
