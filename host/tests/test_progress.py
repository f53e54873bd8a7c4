"""Feedback of long steps (ringdot.progress): off a terminal, a step still running after the first
period writes one status line to stderr, then one per period and a closing line; a short step writes
nothing; on a terminal the tqdm bar is used instead."""

from __future__ import annotations

import time

import pytest
from ringdot import progress


@pytest.fixture
def fast_status(monkeypatch):
    monkeypatch.setenv("RINGDOT_STATUS_EVERY", "0.1")
    monkeypatch.setattr(progress, "enabled", lambda: False)


def test_a_long_step_reports_periodically_in_a_log(fast_status, capsys):
    with progress.bar(50, "render", unit="frames") as p:
        for _ in range(5):
            p.update(10)
            time.sleep(0.07)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) >= 3
    assert all(line.startswith("ringdot: render: ") for line in lines)
    assert any("/50 frames (" in line for line in lines[:-1])
    assert lines[-1].startswith("ringdot: render: done, 50/50 frames (100%) in ")


def test_a_short_step_is_silent(fast_status, capsys):
    with progress.bar(3, "quick") as p:
        p.update(3)
    assert capsys.readouterr().err == ""


def test_a_step_without_count(fast_status, capsys):
    with progress.status("build the table"):
        time.sleep(0.25)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("ringdot: build the table: running, ")
    assert lines[-1].startswith("ringdot: build the table: done, ")


def test_the_iterator_form_counts(fast_status, capsys):
    out = []
    for x in progress.progress(range(4), total=4, desc="locate (lookup)", unit="frames"):
        out.append(x)
        time.sleep(0.05)
    assert out == [0, 1, 2, 3]
    assert (
        capsys.readouterr()
        .err.splitlines()[-1]
        .startswith("ringdot: locate (lookup): done, 4/4 frames")
    )


def test_default_periods(monkeypatch):
    monkeypatch.delenv("RINGDOT_STATUS_EVERY", raising=False)
    assert progress._periods() == (progress.FIRST_S, progress.EVERY_S) == (2.0, 10.0)
    monkeypatch.setenv("RINGDOT_STATUS_EVERY", "junk")
    assert progress._periods() == (2.0, 10.0)


def test_a_terminal_gets_the_bar(monkeypatch):
    monkeypatch.setattr(progress, "enabled", lambda: True)
    monkeypatch.setattr(progress, "TICK_S", 0.01)
    p = progress.bar(10, "x")
    assert p._bar is not None
    p.update(4)
    assert p.n == 4 and p._bar.n == 4
    time.sleep(0.05)  # the redraw thread runs meanwhile
    p.close()
    assert p._bar is None and p._thread is None


def test_spb_measure_reports_its_steps_in_a_log(fast_status, monkeypatch, tmp_path, capsys):
    from ringdot import sampling
    from ringdot.cli.main import main
    from ringdot.protocol import default_timing, encode
    from ringdot.protocol.trace import EdgeTrace

    timing = default_timing("spb", 30.0, 9, "long", spb=3.6)
    trace = EdgeTrace.from_packet(encode("spb", 0, 9, led_keys="both"), timing)
    x, _ = sampling.sample(trace, 3000, 29.97, exposure_s=100e-6, low=20, high=200, rng=3)
    samples = tmp_path / "s.txt"
    samples.write_text("# fps=29.97\n" + "\n".join(f"{v:.3f}" for v in x) + "\n")
    monkeypatch.setenv("RINGDOT_STATUS_EVERY", "0.001")  # every step here is "long"
    assert main(["spb", "measure", "--samples", str(samples), "--json"]) == 0
    err = capsys.readouterr().err.splitlines()
    steps = {line.split(": ")[2] for line in err if line.startswith("ringdot: spb measure: ")}
    assert {"estimating SPB from 3000 frames", "frames needed for +-0.01"} <= steps, err
