"""``ringdot sim per-map``: JSON contract and the Figure 5.5 PNG."""

from __future__ import annotations

import json

from ringdot.cli.main import main


def test_per_map_json_and_plot(tmp_path, capsys):
    png = tmp_path / "per.png"
    rc = main(
        [
            "sim",
            "per-map",
            "--coding",
            "rupsook",
            "--bits",
            "5",
            "--fps",
            "30",
            "--exposure",
            "100e-6",
            "--low",
            "40",
            "--high",
            "160",
            "--spb",
            "3.0:4.4:0.2",
            "--thresholds",
            "20:180:40",
            "--packets",
            "40",
            "--json",
            "--plot",
            str(png),
        ]
    )
    out, _ = capsys.readouterr()
    assert rc == 0
    doc = json.loads(out)
    assert len(doc["spb"]) == 8 and len(doc["threshold"]) == 5
    assert len(doc["per"]) == 8 and all(len(row) == 5 for row in doc["per"])
    assert min(min(r) for r in doc["per"]) == 0.0 and max(max(r) for r in doc["per"]) == 1.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_per_map_bad_range(capsys):
    rc = main(
        [
            "sim",
            "per-map",
            "--bits",
            "5",
            "--fps",
            "30",
            "--exposure",
            "1e-4",
            "--low",
            "40",
            "--high",
            "160",
            "--spb",
            "4:3:0.1",
            "--thresholds",
            "0:255:5",
        ]
    )
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "--spb" in err
