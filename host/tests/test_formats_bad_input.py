"""Every file contract's reader against hostile input, through the command that reads it.

For each (format, case) the CLI must: exit 2, print exactly one stderr line
``ringdot: error: FILE:LINE: ... expected ...`` (no line only where the file has nothing to point
at), no traceback, finish well inside :data:`TIMEOUT_S`, and leave no output file behind. Most cases
call ``main()`` in-process under an alarm (fast); the hostile ones (``/dev/zero`` for every
format, the alias bomb, deep nesting) run ``python -m ringdot.cli.main`` in a subprocess. The
cases: non-UTF-8 bytes, NUL bytes (``/dev/zero`` itself), an empty file, deep nesting, a YAML alias
bomb, duplicate keys, huge numbers, NaN/Infinity, oversized input, and wrong types per format.

The poses format has no command that reads it; its reader gets the same cases in-process.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.errors import FormatError
from ringdot.formats._yaml import MAX_BYTES as YAML_MAX_BYTES
from ringdot.formats.bearings import write_bearings
from ringdot.formats.camera import write_camera
from ringdot.formats.detections import write_detections
from ringdot.formats.poses import read_poses
from ringdot.formats.site import site_from_dict, write_site
from ringdot.formats.trajectory import write_trajectory
from ringdot.sim.trajectory import Trajectory
from ringdot.vision.detections import FrameDetections, TrackRecord

TIMEOUT_S = 10  # generous: the point is "bounded", the readers fail in milliseconds

# A few hundred bytes that expand to 9^9 strings if aliases are followed.
ALIAS_BOMB = (
    'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    "b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
    "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\n"
    "d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\n"
    "f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n"
    "g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]\n"
    "h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]\n"
    "i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]\n"
    "beacons: *i\n"
)
BIG_INT = "9" * 5000
DEEP_JSON = "[" * 100_000 + "]" * 100_000
GOOD_TRACK = {"track": 0, "u": 10.0, "v": 12.0, "area": 5, "intensity": 90, "id": 1}


def _lines(*lines: str) -> bytes:
    return ("\n".join(lines) + "\n").encode()


def _json_lines(*objs: object) -> bytes:
    return _lines(*(o if isinstance(o, str) else json.dumps(o) for o in objs))


DEV_ZERO = object()  # the case "read /dev/zero itself"

# format -> {case: content}; content is bytes, or DEV_ZERO
YAML_COMMON = {
    "non_utf8": b"beacons:\n  - {id: 1, position: [0, 0, \xff]}\n",
    "nul": DEV_ZERO,
    "empty": b"",
    "deep": ("beacons: " + "[" * 10_000 + "]" * 10_000 + "\n").encode(),
    "alias_bomb": ALIAS_BOMB.encode(),
    "oversize": b"#" * (YAML_MAX_BYTES + 1),
    "control_char": b"beacons: []\nx: \x07\n",
    "python_tag": b"beacons: !!python/object/apply:os.system [true]\n",
}
JSONL_COMMON = {
    "non_utf8": b'{"frame": 0}\n{"frame": "\xc3\x28"}\n',
    "nul": DEV_ZERO,
    "deep": _lines('{"frame": 0, "t": 0, "obs": []}', DEEP_JSON),
    "nan": _lines('{"frame": 0, "t": NaN, "obs": [], "tracks": []}'),
    "infinity": _lines('{"frame": 0, "t": -Infinity, "obs": [], "tracks": []}'),
    "overflow_float": _lines('{"frame": 0, "t": 1e999, "obs": [], "tracks": []}'),
    "huge_int": _lines('{"frame": ' + BIG_INT + ', "t": 0, "obs": [], "tracks": []}'),
    "duplicate_key": _lines('{"frame": 0, "frame": 1, "t": 0, "obs": [], "tracks": []}'),
    "not_json": _lines("{frame: 0"),
    "not_an_object": _lines("[1, 2, 3]"),
    "frame_not_int": _lines('{"frame": "0", "t": 0, "obs": [], "tracks": []}'),
}

CASES: dict[str, dict[str, object]] = {
    "site": {
        **YAML_COMMON,
        "duplicate_key": b"beacons: []\nprotocol: {}\nbeacons: []\n",
        "huge_int": f"beacons:\n  - {{id: {BIG_INT}, position: [0, 0, 1]}}\n".encode(),
        "nan": b"beacons:\n  - {id: 1, position: [0, .nan, 1]}\n",
        "inf": b"beacons:\n  - {id: 1, position: [0, 0, 1e999]}\n",
        "wrong_type": b"beacons:\n  - {id: one, position: [0, 0, 1]}\n",
        "not_a_mapping": b"- 1\n- 2\n",
    },
    "camera": {
        **{k: v for k, v in YAML_COMMON.items() if k != "empty"},
        "deep": b"model: equidistant\nwidth: " + b"[" * 10_000 + b"]" * 10_000 + b"\n",
        "duplicate_key": b"model: equidistant\nwidth: 64\nheight: 48\nwidth: 65\n",
        "huge_int": f"model: equidistant\nwidth: {BIG_INT}\nheight: 48\n".encode(),
        "nan": b"model: equidistant\nwidth: 64\nheight: 48\nfov_deg: .nan\n",
        "inf": b"model: equidistant\nwidth: 64\nheight: 48\nfps: .inf\n",
        "wrong_type": b"model: equidistant\nwidth: 64\nheight: [48]\n",
        "bad_yaml": b"model: equidistant\nwidth: [64\n",
        "control_char": b"model: equidistant\nwidth: \x07\n",
        "python_tag": b"model: !!python/object/apply:os.system [true]\n",
        "opencv_bad": b"%YAML:1.0\n---\nK: [\n",
        "calib_results_nul": b"model: ocam\ncalib_results: /dev/zero\n",
    },
    "bearings": {
        **JSONL_COMMON,
        "obs_wrong_type": _json_lines({"frame": 0, "t": 0, "obs": [{"id": 1, "azimuth": "0"}]}),
        "gravity_zero": _json_lines({"frame": 0, "t": 0, "obs": [], "gravity": [0, 0, 0]}),
        "id_object": _json_lines({"frame": 0, "t": 0, "obs": [{"id": {}, "azimuth": 0}]}),
    },
    "detections": {
        **JSONL_COMMON,
        "track_wrong_type": _json_lines(
            {"frame": 0, "t": 0, "tracks": [{**GOOD_TRACK, "u": "10"}]}
        ),
        "track_missing_field": _json_lines(
            {"frame": 0, "t": 0, "tracks": [{"track": 0, "u": 1, "v": 2}]}
        ),
        "null_centroid": _json_lines({"frame": 0, "t": 0, "tracks": [{**GOOD_TRACK, "u": None}]}),
    },
    "truth": {
        **JSONL_COMMON,
        "x_wrong_type": _json_lines({"frame": 0, "t": 0, "x": "1", "y": 0, "heading": 0}),
        "tilt_wrong_shape": _json_lines(
            {"frame": 0, "t": 0, "x": 1, "y": 0, "z": 0, "heading": 0, "tilt": [0]}
        ),
    },
    "samples": {
        "non_utf8": b"1\n2\n\xff\n",
        "nul": DEV_ZERO,
        "empty": b"",
        "only_header": b"# fps=30\n",
        "nan": b"1\nnan\n",
        "inf": b"1\n-inf\n",
        "overflow_float": b"1\n1e999\n",
        "fps_inf": b"# fps=inf\n1\n",
        "two_numbers": b"# fps=30\n1 2\n",
        "word": b"1\nthree\n",
        "long_line": b"1" * (17 * 1024 * 1024),
    },
    "trace": {
        "non_utf8": b"# clock_hz=16000000 id=1\n0 1 1\n\xfe\n",
        "nul": DEV_ZERO,
        "empty": b"",
        "no_clock": b"# id=1\n0 1 1\n",
        "clock_inf": b"# clock_hz=inf id=1\n0 1 1\n",
        "clock_nan": b"# clock_hz=nan id=1\n0 1 1\n",
        "huge_t": f"# clock_hz=16000000 id=1\n{BIG_INT} 1 1\n".encode(),
        "negative_t": b"# clock_hz=16000000 id=1\n-1 1 1\n",
        "level_2": b"# clock_hz=16000000 id=1\n0 1 2\n",
        "decreasing": b"# clock_hz=16000000 id=1\n100 1 1\n50 0 0\n",
    },
    "trajectory": {
        "non_utf8": b"t,x,y,z,heading\n0,0,0,0,\xff\n",
        "nul": DEV_ZERO,
        "empty": b"",
        "bad_header": b"t,x,y\n0,0,0\n",
        "nan": b"t,x,y,z,heading\n0,0,0,0,nan\n",
        "inf": b"t,x,y,z,heading\n0,0,0,inf,0\n",
        "overflow_float": b"t,x,y,z,heading\n0,1e999,0,0,0\n",
        "huge_int": f"t,x,y,z,heading\n0,{BIG_INT},0,0,0\n".encode(),
        "wrong_count": b"t,x,y,z,heading\n0,0,0,0\n",
        "t_not_increasing": b"t,x,y,z,heading\n1,0,0,0,0\n1,0,0,0,0\n",
        "long_line": b"t,x,y,z,heading\n" + b"0" * 10_000 + b"\n",
    },
    "imu": {
        "non_utf8": b"t,ax,ay,az\n0,0,0,\xff\n",
        "nul": DEV_ZERO,
        "empty": b"",
        "bad_header": b"t,ax,ay\n0,0,1\n",
        "nan": b"t,ax,ay,az\n0,0,0,nan\n",
        "overflow_float": b"t,ax,ay,az\n0,1e999,0,9.8\n",
        "huge_int": f"t,ax,ay,az\n0,{BIG_INT},0,9.8\n".encode(),
        "wrong_count": b"t,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0\n",
        "t_not_increasing": b"t,tilt_x,tilt_y\n1,0,0\n1,0,0\n",
        "zero_force": b"t,ax,ay,az\n0,0,0,0\n",
        "long_line": b"t,ax,ay,az\n" + b"0" * 10_000 + b"\n",
    },
    "obstacles": {
        **YAML_COMMON,
        "duplicate_key": b"obstacles: []\nobstacles: []\n",
        "nan": b"obstacles:\n  - {min: [0, .nan, 0], max: [1, 1, 1]}\n",
        "flat_box": b"obstacles:\n  - {min: [0, 0, 0], max: [1, 0, 1]}\n",
        "two_numbers": b"obstacles:\n  - {min: [0, 0], max: [1, 1, 1]}\n",
        "unknown_key": b"obstacles:\n  - {min: [0, 0, 0], max: [1, 1, 1], size: 3}\n",
    },
    "frame_times": {
        "non_utf8": b"index,t\n0,0.0\n1,\xff\n",
        "nul": DEV_ZERO,
        "nan": b"0,0.0\n1,nan\n",
        "inf": b"0,inf\n",
        "huge_int": f"{BIG_INT},0.5\n".encode(),
        "word": b"0,zero\n",
        "one_column": b"0\n",
        "duplicate_index": b"0,0.0\n0,0.1\n",
        "long_line": b"0," + b"1" * 5000 + b"\n",
    },
    "firmware_hex": {
        "non_ascii": b":00000001FF\n\xc3\xa9\n",
        "non_utf8": b":00000001FF\n\xff\n",
        "nul": DEV_ZERO,
        "oversize": b":00000001FF\n" * 500_000,
        "not_hex": b":0000000Z01FF\n",
    },
}

SITE = {"beacons": [{"id": i + 1, "position": [float(i), float(i % 2), 3.0]} for i in range(4)]}


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> dict[str, Path]:
    """Valid companions for the file under test."""
    d = tmp_path_factory.mktemp("good")
    files = {
        "site": d / "site.yaml",
        "camera": d / "camera.yaml",
        "bearings": d / "bearings.jsonl",
        "detections": d / "detections.jsonl",
        "trajectory": d / "trajectory.csv",
    }
    write_site(site_from_dict(SITE), files["site"])
    write_camera(equidistant(64, 48), files["camera"])
    write_bearings(
        files["bearings"],
        [{"frame": 0, "t": 0.0, "obs": [{"id": 1, "azimuth": 0.1, "elevation": 1.0}]}],
    )
    track = TrackRecord(0, 30.0, 20.0, 5.0, 90.0, id=1)
    write_detections(files["detections"], [FrameDetections(0, 0.0, [track])])
    write_trajectory(Trajectory.static(1.0, 1.0, 0.5, duration=1.0), files["trajectory"])
    return files


def _argv(fmt: str, bad: Path, good: dict[str, Path], work: Path) -> tuple[list[str], Path | None]:
    """The command that reads a ``fmt`` file, and the output it must not leave behind."""
    out = work / "out.jsonl"
    video = work / "out.mkv"
    locate = ["locate", "--site", str(good["site"]), "--out", str(out)]
    render = ["sim", "render", "--site", str(good["site"]), "--camera", str(good["camera"])]
    render += ["--duration", "0.1", "--supersample", "1", "--out", str(video)]
    commands: dict[str, Callable[[], tuple[list[str], Path | None]]] = {
        "site": lambda: (["locate", "--bearings", str(good["bearings"]), "--site", str(bad),
                          "--out", str(out)], out),
        "camera": lambda: (locate + ["--detections", str(good["detections"]),
                                     "--camera-model", str(bad)], out),
        "bearings": lambda: (locate + ["--bearings", str(bad)], out),
        "detections": lambda: (locate + ["--detections", str(bad),
                                         "--camera-model", str(good["camera"])], out),
        "truth": lambda: (["run", "--video", str(work / "no-video.mkv"), "--camera-model",
                           str(good["camera"]), "--site", str(good["site"]), "--truth", str(bad),
                           "--out", str(out)], out),
        "samples": lambda: (["protocol", "decode", "--coding", "rupsook", "--bits", "9",
                             "--samples", str(bad)], None),
        "trace": lambda: (render + ["--trajectory", str(good["trajectory"]),
                                    "--traces", str(bad.parent)], video),
        "trajectory": lambda: (render + ["--trajectory", str(bad), "--steady"], video),
        "firmware_hex": lambda: (["flash", "--port", str(work / "no-port"), "--check-only",
                                  "--firmware", str(bad)], None),
        "imu": lambda: (locate + ["--bearings", str(good["bearings"]), "--imu", str(bad)], out),
        "obstacles": lambda: (["plan", "--site", str(good["site"]), "--camera-model",
                               str(good["camera"]), "--ceiling-obstacles", str(bad), "--plot",
                               str(work / "plan.png")], work / "plan.png"),
        "frame_times": lambda: (["decode", "--video", str(bad.parent), "--site",
                                 str(good["site"]), "--out", str(out)], out),
    }  # fmt: skip
    return commands[fmt]()


def _bad_file(fmt: str, content: object, work: Path) -> Path:
    folder = work / "in"
    folder.mkdir()
    path = folder / {"trace": "bad.trace", "frame_times": "timestamps.txt"}.get(fmt, f"bad.{fmt}")
    if fmt == "frame_times":  # the times belong to a folder of images
        cv2.imwrite(str(folder / "frame_000000.png"), np.zeros((8, 8), np.uint8))
    if content is DEV_ZERO:
        path.symlink_to("/dev/zero")
    else:
        path.write_bytes(content)  # type: ignore[arg-type]
    return path


NO_LINE = {"empty", "only_header", "no_clock"}  # nothing to point at
NAMED = {("camera", "calib_results_nul"): "/dev/zero"}  # the calibration camera.yaml names
# Run as a real process too: the console entry point, the hostile inputs that used to hang or
# exhaust memory.
SUBPROCESS = {(fmt, "nul") for fmt in CASES} | {("site", "alias_bomb"), ("camera", "deep")}


class _TookTooLong(BaseException):
    pass


def _in_process(argv: list[str], capsys) -> tuple[int, str]:
    from ringdot.cli.main import main

    def alarm(signum, frame):
        raise _TookTooLong(f"{argv} took more than {TIMEOUT_S} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT_S)
    try:
        rc = main(argv)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return rc, capsys.readouterr().err


def _subprocess(argv: list[str], cwd: Path) -> tuple[int, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "ringdot.cli.main", *argv],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env={k: v for k, v in os.environ.items() if k != "RINGDOT_DEBUG"},
        cwd=cwd,
    )
    return proc.returncode, proc.stderr


CLI_CASES = [
    pytest.param(fmt, case, id=f"{fmt}-{case}") for fmt, cases in CASES.items() for case in cases
]


@pytest.mark.parametrize("fmt, case", CLI_CASES)
def test_reader_refuses_bad_input_in_one_line(tmp_path, good, capsys, monkeypatch, fmt, case):
    monkeypatch.delenv("RINGDOT_DEBUG", raising=False)
    bad = _bad_file(fmt, CASES[fmt][case], tmp_path)
    argv, output = _argv(fmt, bad, good, tmp_path)
    if (fmt, case) in SUBPROCESS:
        rc, err = _subprocess(argv, tmp_path)
    else:
        rc, err = _in_process(argv, capsys)
    assert rc == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    line = "" if case in NO_LINE else r"\d+:"
    named = NAMED.get((fmt, case), str(bad))
    assert re.match(rf"ringdot: error: {re.escape(named)}:{line} .*expected", err), err
    if output is not None:
        assert not output.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]  # no partial or temp files


_POSE = {"frame": 0, "t": 0, "x": 1, "y": 0, "heading": 0, "method": "rbl", "inliers": [],
         "outliers": [], "residual_rms": None}  # fmt: skip
POSES_CASES = {
    **{k: v for k, v in JSONL_COMMON.items() if k != "frame_not_int"},
    "tilt_one_number": _json_lines({**_POSE, "tilt": [0.1]}),
    "solution_not_text": _json_lines({**_POSE, "solution": 3}),
    "covariance_unknown_axis": _json_lines(
        {**_POSE, "covariance": {"axes": ["x", "q"], "matrix": [[1, 0], [0, 1]]}}
    ),
    "covariance_not_square": _json_lines(
        {**_POSE, "covariance": {"axes": ["x", "y"], "matrix": [[1, 0], [0]]}}
    ),
    "covariance_asymmetric": _json_lines(
        {**_POSE, "covariance": {"axes": ["x", "y"], "matrix": [[1, 0.5], [0, 1]]}}
    ),
    "x_wrong_type": _json_lines(
        {
            "frame": 0,
            "t": 0,
            "x": "1",
            "y": 0,
            "heading": 0,
            "method": "rbl",
            "inliers": [],
            "outliers": [],
            "residual_rms": None,
        }
    ),  # fmt: skip
    "inliers_wrong_type": _json_lines(
        {
            "frame": 0,
            "t": 0,
            "x": 1,
            "y": 0,
            "heading": 0,
            "method": "rbl",
            "inliers": [[1]],
            "outliers": [],
            "residual_rms": None,
        }
    ),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(POSES_CASES))
def test_poses_reader_refuses_bad_input(tmp_path, case):
    bad = _bad_file("poses", POSES_CASES[case], tmp_path)
    with pytest.raises(FormatError) as info:
        read_poses(bad)
    msg = str(info.value)
    assert "\n" not in msg and re.match(rf"{re.escape(str(bad))}:\d+: .*expected", msg), msg


def test_the_cases_cover_every_reader():
    assert set(CASES) == {
        "site", "camera", "bearings", "detections", "truth", "samples", "trace", "trajectory",
        "frame_times", "firmware_hex", "imu", "obstacles",
    }  # fmt: skip
    for fmt, cases in CASES.items():
        assert {"non_utf8", "nul"} <= set(cases), fmt
