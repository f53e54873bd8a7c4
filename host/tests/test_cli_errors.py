"""What a user sees when a command cannot do its job: exit 2, one line on stderr, no traceback,
no partial output; Ctrl-C is exit 130 and one line; output destinations are checked before the
work and special files (symlink, FIFO, device, ``-``) are written through, never replaced."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from ringdot.cli import main as cli_main
from ringdot.cli.main import main

SITE = """beacons:
  - {id: 1, position: [0.0, 0.0, 3.0]}
  - {id: 2, position: [4.0, 0.0, 3.0]}
  - {id: 3, position: [4.0, 4.0, 3.0]}
  - {id: 4, position: [0.0, 4.0, 3.2]}
"""
# bearings of the four beacons seen from (1, 1.5, 0) with heading 0, two frames
BEARINGS = "".join(
    json.dumps(
        {
            "frame": k,
            "t": k / 30,
            "obs": [
                {"id": 1, "azimuth": -2.158799, "elevation": 1.195549},
                {"id": 2, "azimuth": -0.463648, "elevation": 0.930274},
                {"id": 3, "azimuth": 0.694738, "elevation": 0.854195},
                {"id": 4, "azimuth": 2.446854, "elevation": 1.054738},
            ],
        }
    )
    + "\n"
    for k in range(2)
)
CAMERA = """model: kannala_brandt
fx: 39.64248528472723
fy: 39.64248528472723
cx: 79.5
cy: 63.5
k1: 0.0
k2: 0.0
k3: 0.0
k4: 0.0
fov_deg: 185.0
width: 160
height: 128
fps: 30.0
exposure_s: 0.001
"""
TRAJECTORY = "t,x,y,z,heading\n0,0,0,0.3,0\n1000,1,0,0.3,0\n"


@pytest.fixture
def d(tmp_path):
    (tmp_path / "site.yaml").write_text(SITE)
    (tmp_path / "b.jsonl").write_text(BEARINGS)
    (tmp_path / "camera.yaml").write_text(CAMERA)
    (tmp_path / "traj.csv").write_text(TRAJECTORY)
    (tmp_path / "samples.txt").write_text("".join(f"{v}\n" for v in [10, 200, 200] * 40))
    return tmp_path


def locate(d, out, plot=None):
    argv = ["locate", "--bearings", str(d / "b.jsonl"), "--site", str(d / "site.yaml")]
    argv += ["--out", str(out)]
    return argv + (["--plot", str(plot)] if plot is not None else [])


def encode(d, out):
    return ["protocol", "encode", "--coding", "rupsook", "--bits", "5", "--id", "3"] + [
        "--trace",
        str(out),
    ]


def ber_plot(d, out):
    argv = [
        "analyze",
        "ufsook-ber",
        "--n",
        "4",
        "--fps",
        "30",
        "--slip-frac",
        "0.1",
        "--exposure-frac",
    ]
    return (
        argv
        + ["0.2", "--low", "40", "--high", "160", "--thresholds", "60:140:20"]
        + [
            "--plot",
            str(out),
        ]
    )


def render(d, out, *extra):
    argv = ["sim", "render", "--site", str(d / "site.yaml"), "--camera", str(d / "camera.yaml")]
    argv += ["--trajectory", str(d / "traj.csv"), "--steady", "--duration", "0.1"]
    return argv + ["--out", str(out), *extra]


COMMANDS = {"locate": locate, "protocol encode": encode, "analyze ufsook-ber": ber_plot}


def run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def files(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def assert_one_line_error(rc, err, needle):
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("ringdot"), err
    assert needle in err and "Traceback" not in err


# ---- destinations that cannot be written: refused before any work ----------------------------


def _missing_folder(d):
    return d / "nodir" / "x.out"


def _file_as_folder(d):
    return d / "site.yaml" / "x.out"


def _folder(d):
    (d / "sub").mkdir()
    return d / "sub"


def _proc(d):
    return Path("/proc/ringdot-test.out")  # no one, not even root, can create a file here


def _read_only(d):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    (d / "ro").mkdir(mode=0o500)
    return d / "ro" / "x.out"


BAD_DESTINATIONS = {
    "missing folder": (_missing_folder, "does not exist"),
    "file as folder": (_file_as_folder, "not a folder"),
    "folder as file": (_folder, "is a folder"),
    "unwritable folder": (_proc, "cannot create a file"),
    "read-only folder": (_read_only, "cannot create a file"),
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", BAD_DESTINATIONS)
def test_bad_destination_exits_2_before_any_work(d, capsys, command, case):
    make, needle = BAD_DESTINATIONS[case]
    dest = make(d)
    before = files(d)
    rc, out, err = run(COMMANDS[command](d, dest), capsys)
    assert_one_line_error(rc, err, needle)
    assert str(dest) in err and out == ""
    assert files(d) == before


def test_bad_second_output_leaves_no_first_output(d, capsys):
    """The case of the issue: ``locate --out p.jsonl --plot nodir/map.png``."""
    rc, _, err = run(locate(d, d / "p.jsonl", d / "nodir" / "map.png"), capsys)
    assert_one_line_error(rc, err, "--plot")
    assert not (d / "p.jsonl").exists()


# every command that writes files, with inputs that do not exist: the destinations are checked first
EVERY_WRITER = {
    "run": (
        ["run", "--video", "no.mkv", "--camera-model", "no.yaml", "--site", "no.yaml"]
        + ["--out", "{ok}", "--detections", "{ok2}", "--plot", "{bad}"],
        "--plot",
    ),
    "decode": (
        ["decode", "--video", "no.mkv", "--site", "no.yaml", "--out", "{ok}"]
        + ["--annotate", "{bad}"],
        "--annotate",
    ),
    "locate": (
        ["locate", "--bearings", "no.jsonl", "--site", "no.yaml", "--out", "{ok}"]
        + ["--plot", "{bad}"],
        "--plot",
    ),
    "sim render": (
        ["sim", "render", "--site", "no.yaml", "--camera", "no.yaml", "--trajectory", "no.csv"]
        + ["--steady", "--duration", "1", "--out", "{ok}", "--truth", "{bad}"],
        "--truth",
    ),
    "sim per-map": (
        ["sim", "per-map", "--bits", "5", "--fps", "30", "--exposure", "1e-4", "--low", "40"]
        + ["--high", "160", "--spb", "3", "--thresholds", "100", "--plot", "{bad}"],
        "--plot",
    ),
    "sim montecarlo": (["sim", "montecarlo", "rbl", "--plot", "{bad}"], "--plot"),
    "spb measure": (["spb", "measure", "--samples", "no.txt", "--plot", "{bad}"], "--plot"),
    "protocol encode": (
        ["protocol", "encode", "--coding", "rupsook", "--bits", "5", "--trace", "{bad}"],
        "--trace",
    ),
    "analyze ufsook-ber": (ber_plot(Path("."), "{bad}"), "--plot"),
    "demo": (["demo", "--short", "--out", "{bad}"], "--out"),
}


@pytest.mark.parametrize("command", EVERY_WRITER)
def test_every_writer_checks_its_destinations_before_reading_any_input(d, capsys, command):
    template, option = EVERY_WRITER[command]
    names = {"{ok}": str(d / "a.out"), "{ok2}": str(d / "b.out"), "{bad}": str(d / "no" / "x.out")}
    before = files(d)
    rc, _, err = run([names.get(a, a) for a in template], capsys)
    assert_one_line_error(rc, err, f"{option} {d / 'no' / 'x.out'}: folder")
    assert files(d) == before


def test_one_file_for_two_outputs_is_refused(d, capsys):
    rc, _, err = run(locate(d, d / "p.jsonl", d / "p.jsonl"), capsys)
    assert_one_line_error(rc, err, "same destination as --out")
    assert not (d / "p.jsonl").exists()


def test_render_to_an_existing_non_empty_folder_is_refused(d, capsys):
    (d / "frames").mkdir()
    (d / "frames" / "keep.txt").write_text("mine")
    rc, _, err = run(render(d, d / "frames"), capsys)
    assert_one_line_error(rc, err, "new or empty folder")
    assert files(d / "frames") == {"keep.txt"}


# ---- special destinations are written through -----------------------------------------------


def _reference(d, command, capsys) -> bytes:
    ref = d / "reference.out"
    rc, _, err = run(COMMANDS[command](d, ref), capsys)
    assert rc == 0, err
    data = ref.read_bytes()
    ref.unlink()
    return data


@pytest.mark.parametrize("command", ["locate", "protocol encode"])
def test_symlink_destination_stays_a_link(d, capsys, command):
    expected = _reference(d, command, capsys)
    (d / "real").mkdir()
    target = d / "real" / "data.out"
    target.write_text("old")
    link = d / "link.out"
    link.symlink_to(target)
    rc, _, err = run(COMMANDS[command](d, link), capsys)
    assert rc == 0, err
    assert link.is_symlink() and target.read_bytes() == expected
    assert files(d / "real") == {"data.out"}


@pytest.mark.parametrize("command", ["locate", "protocol encode"])
def test_fifo_destination_gets_the_bytes_and_stays_a_fifo(d, capsys, command):
    expected = _reference(d, command, capsys)
    fifo = d / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    rc, _, err = run(COMMANDS[command](d, fifo), capsys)
    reader.join(timeout=30)
    assert rc == 0, err
    assert got == [expected]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_dev_null_stays_a_device(d, capsys):
    rc, _, err = run(locate(d, "/dev/null", "/dev/null"), capsys)
    assert rc == 0, err
    assert stat.S_ISCHR(os.lstat("/dev/null").st_mode)
    assert files(d) == {"site.yaml", "b.jsonl", "camera.yaml", "traj.csv", "samples.txt"}


def _cli(args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "ringdot.cli.main", *args],
        capture_output=True,
        timeout=120,
        **kw,
    )


@pytest.mark.parametrize("dest", ["-", "/dev/stdout"])
def test_stdout_destination_carries_only_the_file(d, dest):
    ref = _cli(locate(d, d / "ref.jsonl"))
    assert ref.returncode == 0, ref.stderr
    got = _cli(locate(d, dest))
    assert got.returncode == 0, got.stderr
    assert got.stdout == (d / "ref.jsonl").read_bytes()  # the summary went to stderr
    assert b"frames located" in got.stderr
    assert os.path.islink("/dev/stdout") or stat.S_ISCHR(os.lstat("/dev/stdout").st_mode)


# ---- bad option values ----------------------------------------------------------------------


BAD_OPTIONS = {
    "zero mirror normal": (lambda d: render(d, d / "o.mkv", "--mirror", "0,0,0,0,0,0"), "--mirror"),
    "mirror reflectance": (
        lambda d: render(d, d / "o.mkv", "--mirror", "1,1,1,0,0,1,5"),
        "--mirror",
    ),
    "NaN float option": (lambda d: render(d, d / "o.mkv", "--fps", "nan"), "--fps"),
    "infinite float option": (lambda d: locate(d, d / "p.jsonl") + ["--camera-z", "inf"], "inf"),
    "unrepresentable frame rate": (
        lambda d: encode(d, d / "t.txt") + ["--fps", "1e-300"],
        "--fps",
    ),
    "negative frame rate": (
        lambda d: ["spb", "measure", "--samples", str(d / "samples.txt"), "--fps", "-5"],
        "--fps",
    ),
    "empty range": (
        lambda d: ber_plot(d, d / "b.png")[:-2] + ["--thresholds", "1:0:0.1"],
        "--thresholds",
    ),
    "negative angle error": (
        lambda d: locate(d, d / "p.jsonl") + ["--angle-error-deg", "-1"],
        "--angle-error-deg",
    ),
    "bad ROI": (
        lambda d: ["spb", "measure", "--video", str(d / "samples.txt"), "--roi", "1,2"],
        "--roi",
    ),
}


@pytest.mark.parametrize("case", BAD_OPTIONS)
def test_bad_option_exits_2_with_one_line_naming_it(d, capsys, case):
    make, needle = BAD_OPTIONS[case]
    before = files(d)
    rc, _, err = run(make(d), capsys)
    assert_one_line_error(rc, err, needle)
    assert files(d) == before


# ---- what main does with the other exceptions ------------------------------------------------


def _raising(exc):
    def fail(*args):
        raise exc

    return fail


def test_os_error_is_one_line_naming_the_file(monkeypatch, capsys):
    monkeypatch.setattr(
        cli_main, "_run", _raising(PermissionError(13, "Permission denied", "x.bin"))
    )
    rc, _, err = run([], capsys)
    assert_one_line_error(rc, err, "x.bin: Permission denied")


def test_a_bug_is_one_line_without_traceback_unless_asked(monkeypatch, capsys):
    monkeypatch.setattr(cli_main, "_run", _raising(ValueError("bad\nthing")))
    monkeypatch.delenv("RINGDOT_DEBUG", raising=False)
    assert main([]) == 1
    err = capsys.readouterr().err
    assert err == (
        "ringdot: internal error: ValueError: bad thing "
        "(a bug; RINGDOT_DEBUG=1 shows the traceback)\n"
    )
    monkeypatch.setenv("RINGDOT_DEBUG", "1")
    assert main([]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_interrupt_while_the_commands_are_imported(monkeypatch, capsys):
    monkeypatch.setattr(cli_main, "build_parser", _raising(KeyboardInterrupt()))
    assert main(["locate"]) == 130
    assert capsys.readouterr().err == "ringdot: interrupted\n"


def test_sigint_during_a_long_render_exits_130_and_leaves_nothing(d):
    before = files(d)
    args = render(d, d / "long.mkv", "--truth", str(d / "truth.jsonl"))
    args[args.index("--duration") + 1] = "900"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ringdot.cli.main", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while files(d) == before and time.monotonic() < deadline:  # rendering has begun
            time.sleep(0.05)
        assert files(d) != before, "the render never started"
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.decode().splitlines()[-1] == "ringdot: interrupted"
    assert b"Traceback" not in err
    assert files(d) == before
