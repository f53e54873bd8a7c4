"""Samples files (ringdot.formats.samples; docs/formats.md): round trips, malformed input, and the
one behaviour both the SPB bench and ``protocol decode`` get."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.device.spb_sources import ArraySource
from ringdot.errors import FormatError, RingdotError
from ringdot.formats.samples import read_samples, write_samples


def test_samples_round_trip(tmp_path):
    path = tmp_path / "s.txt"
    vals = np.array([1.0, 2.5, 1e-7, 255.0, -3.25])
    write_samples(path, vals, fps=29.97)
    back, fps = read_samples(path)
    assert np.array_equal(back, vals) and fps == 29.97
    write_samples(path, vals)
    assert read_samples(path)[1] is None
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    "body, match",
    [
        ("1\n2\nthree\n", ":3: expected one number"),
        ("1\nnan\n", ":2: expected a finite"),
        ("# fps=abc\n1\n", ":1: expected fps="),
        ("1 2\n", ":1: expected one number"),
        ("# fps=inf\n1\n", ":1: expected fps= a positive"),
        ("# fps=-30\n1\n", ":1: expected fps= a positive"),
        ("1\n1e999\n", ":2: expected a finite"),
        ("", ": expected at least one sample"),
        ("# fps=30\n\n", ": expected at least one sample"),
    ],
)
def test_malformed_samples(tmp_path, body, match):
    path = tmp_path / "bad.txt"
    path.write_text(body)
    with pytest.raises(FormatError, match=match):
        read_samples(path)


@pytest.mark.parametrize("body", ["# fps=inf\n1 2\n", "", "# fps=30\n1\n2 3\n"])
def test_spb_bench_and_protocol_decode_read_samples_alike(tmp_path, body):
    path = tmp_path / "s.txt"
    path.write_text(body)
    with pytest.raises(FormatError) as direct:
        read_samples(path)
    with pytest.raises(FormatError) as bench:
        ArraySource.from_file(str(path))
    assert str(direct.value) == str(bench.value)


def test_spb_bench_reads_the_values_and_fps(tmp_path):
    path = tmp_path / "s.txt"
    write_samples(path, np.array([3.0, 4.5]), fps=25)
    src = ArraySource.from_file(str(path))
    assert src.fps == 25 and np.array_equal(src.read(10), [3.0, 4.5])


def test_writer_refuses_what_the_reader_would_refuse(tmp_path):
    for values, fps in (([], None), ([1.0, np.nan], None), ([1.0], float("inf"))):
        with pytest.raises(RingdotError, match="write_samples"):
            write_samples(tmp_path / "s.txt", np.array(values), fps)
    assert list(tmp_path.iterdir()) == []
