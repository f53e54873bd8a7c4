"""``ringdot protocol encode|decode``: output contracts and one-line errors with exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ringdot.analysis.rupsook import timing_for
from ringdot.cli.main import main
from ringdot.formats.samples import write_samples
from ringdot.formats.trace import read_trace
from ringdot.protocol import EdgeTrace, encode
from ringdot.sampling import sample


def run(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_encode_json(capsys):
    rc, out, _ = run(
        capsys, ["protocol", "encode", "--coding", "rupsook", "--bits", "9", "--id", "37", "--json"]
    )
    assert rc == 0
    doc = json.loads(out)
    assert doc["symbols"] == encode("rupsook", 37, 9).symbols and doc["M"] == 23
    for coding, sym in [
        ("tupsook", "YXXXY"),
        ("upsook", "FM"),
        ("ufsook", "FM"),
        ("lookup", "1110"),
    ]:
        rc, out, _ = run(
            capsys, ["protocol", "encode", "--coding", coding, "--bits", "5", "--id", "5", "--json"]
        )
        assert rc == 0 and json.loads(out)["symbols"].startswith(sym)
    rc, out, _ = run(
        capsys,
        [
            "protocol",
            "encode",
            "--coding",
            "rupsook",
            "--bits",
            "3",
            "--id",
            "5",
            "--header",
            "short",
        ],
    )
    assert rc == 0 and out.strip() == "HHHL" + "HLLHHL"


def test_encode_writes_a_trace(tmp_path, capsys):
    path = tmp_path / "t.trace"
    rc, out, _ = run(
        capsys,
        [
            "protocol",
            "encode",
            "--coding",
            "upsook",
            "--bits",
            "5",
            "--id",
            "21",
            "--led-keys",
            "both",
            "--fps",
            "60",
            "--trace",
            str(path),
            "--packets",
            "3",
            "--json",
        ],
    )
    assert rc == 0
    tr = read_trace(path)
    assert tr.header["coding"] == "upsook" and tr.header["id"] == "21"
    assert json.loads(out)["edges"] == tr.t.size


def test_decode_json(tmp_path, capsys):
    pkt = encode("rupsook", 300, 9, led_keys="both")
    tr = EdgeTrace.from_packet(pkt, timing_for(30.0, 9, "long", 3.6))
    x, _ = sample(tr, 300, 30.0, exposure_s=100e-6, low=40, high=160, start_s=0.01)
    path = tmp_path / "s.txt"
    write_samples(path, np.round(x), fps=30)
    rc, out, _ = run(
        capsys,
        [
            "protocol",
            "decode",
            "--coding",
            "rupsook",
            "--bits",
            "9",
            "--samples",
            str(path),
            "--json",
        ],
    )
    assert rc == 0
    doc = json.loads(out)
    assert doc["decoded"] and {d["id"] for d in doc["decoded"]} == {300}
    assert all(0 <= d["sample"] < 300 for d in doc["decoded"]) and doc["fps"] == 30
    rc, out, _ = run(
        capsys, ["protocol", "decode", "--coding", "rupsook", "--bits", "9", "--samples", str(path)]
    )
    assert rc == 0 and "id 300" in out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["protocol", "encode", "--coding", "rupsook", "--bits", "5", "--id", "32"], "0..31"),
        (["protocol", "encode", "--coding", "rupsook", "--bits", "17", "--id", "1"], "1..16"),
        (["protocol", "encode", "--coding", "rupsook", "--bits", "0", "--id", "0"], "1..16"),
        (["protocol", "encode", "--coding", "lookup", "--bits", "5", "--id", "14"], "header"),
        (
            [
                "protocol",
                "encode",
                "--coding",
                "rupsook",
                "--bits",
                "5",
                "--id",
                "2",
                "--header",
                "short",
            ],
            "bit",
        ),
        (
            [
                "protocol",
                "encode",
                "--coding",
                "rupsook",
                "--bits",
                "5",
                "--id",
                "3",
                "--fps",
                "-30",
                "--trace",
                "/tmp/x",
            ],
            "fps",
        ),
        (
            [
                "protocol",
                "encode",
                "--coding",
                "rupsook",
                "--bits",
                "5",
                "--id",
                "3",
                "--spb",
                "0",
                "--trace",
                "/tmp/x",
            ],
            "spb",
        ),
        (["protocol", "encode", "--coding", "nope", "--bits", "5"], "coding"),
        (
            [
                "protocol",
                "decode",
                "--coding",
                "rupsook",
                "--bits",
                "5",
                "--samples",
                "/nonexistent/s.txt",
            ],
            "nonexistent",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    assert rc == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_malformed_samples_file_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.txt"
    path.write_text("10\n20\nthirty\n")
    rc, _, err = run(
        capsys, ["protocol", "decode", "--coding", "upsook", "--bits", "5", "--samples", str(path)]
    )
    assert rc == 2 and err.count("\n") == 1 and "bad.txt:3" in err
