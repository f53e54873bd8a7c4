"""``ringdot analyze ...`` commands: JSON keys of the issue and one-line errors."""

from __future__ import annotations

import json

import pytest
from ringdot.cli.main import main


def run(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_rupsook_design_json(capsys):
    rc, out, _ = run(
        capsys,
        [
            "analyze",
            "rupsook-design",
            "--fps",
            "30",
            "--bits",
            "9",
            "--header",
            "short",
            "--spb",
            "3.5",
            "--cam-freq-error",
            "-0.1",
            "--json",
        ],
    )
    assert rc == 0
    doc = json.loads(out)
    for key in (
        "M",
        "a_lambda",
        "c_min",
        "c_max",
        "c_opt",
        "spb_min",
        "spb_max",
        "spb_opt",
        "symbol_period_s",
        "response_time_s",
        "spb_real",
    ):
        assert key in doc
    assert doc["M"] == 22 and doc["response_time_s"] == pytest.approx(2.6)
    rc, out, _ = run(
        capsys,
        [
            "analyze",
            "rupsook-design",
            "--fps",
            "30",
            "--bits",
            "5",
            "--exposure",
            "1e-4",
            "--low",
            "40",
            "--high",
            "160",
            "--threshold-error",
            "20",
            "--noise-max",
            "5",
            "--jitter",
            "1e-5",
            "--json",
        ],
    )
    doc = json.loads(out)
    assert rc == 0 and "spb_real" not in doc and doc["a_lambda"] > 0
    rc, out, _ = run(capsys, ["analyze", "rupsook-design", "--fps", "30", "--bits", "5"])
    assert rc == 0 and "spb_opt" in out


def test_upsook_outage_json(capsys):
    rc, out, _ = run(
        capsys,
        [
            "analyze",
            "upsook-outage",
            "--fps",
            "30",
            "--n",
            "4",
            "--slip",
            "0.2e-6",
            "--exposure",
            "250e-6",
            "--low",
            "7",
            "--high",
            "109",
            "--threshold",
            "50",
            "--noise-max",
            "1.8",
            "--jitter",
            "0",
            "--bits",
            "9",
            "--json",
        ],
    )
    assert rc == 0
    doc = json.loads(out)
    assert doc["period_s"] == pytest.approx(694, abs=1) and doc["unsafe_s"] == pytest.approx(
        8.5, rel=0.05
    )
    assert "lambda_s" in doc


def test_ufsook_ber_json_and_plot(tmp_path, capsys):
    png = tmp_path / "ber.png"
    rc, out, _ = run(
        capsys,
        [
            "analyze",
            "ufsook-ber",
            "--n",
            "4",
            "--fps",
            "30",
            "--slip-frac",
            "0.025",
            "--exposure-frac",
            "0.05",
            "--low",
            "5",
            "--high",
            "25",
            "--noise",
            "0.2",
            "--thresholds",
            "0:30:0.5",
            "--json",
            "--plot",
            str(png),
        ],
    )
    assert rc == 0
    doc = json.loads(out)
    assert len(doc["threshold"]) == 61 == len(doc["ber_space"]) == len(doc["ber_mark"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["analyze", "rupsook-design", "--fps", "0", "--bits", "9"], "fps"),
        (["analyze", "rupsook-design", "--fps", "30", "--bits", "20"], "1..16"),
        (["analyze", "rupsook-design", "--fps", "30", "--bits", "9", "--spb", "-1"], "spb"),
        (
            [
                "analyze",
                "upsook-outage",
                "--fps",
                "30",
                "--n",
                "4",
                "--slip",
                "0",
                "--exposure",
                "1e-4",
                "--low",
                "7",
                "--high",
                "109",
                "--threshold",
                "50",
            ],
            "slip",
        ),
        (
            [
                "analyze",
                "ufsook-ber",
                "--n",
                "4",
                "--fps",
                "30",
                "--slip-frac",
                "0.025",
                "--exposure-frac",
                "0.05",
                "--low",
                "5",
                "--high",
                "25",
                "--thresholds",
                "zero:1:2",
            ],
            "thresholds",
        ),
    ],
)
def test_bad_input(capsys, argv, needle):
    rc, _, err = run(capsys, argv)
    assert rc == 2 and err.count("\n") == 1 and needle in err
