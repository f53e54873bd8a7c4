"""examples/run.sh runs as a newcomer would run it (a fresh shell, ringdot found through the
repository's .venv): it renders, locates, records and decodes, and every output it names exists
and is sound. The example's camera.yaml and site.yaml are the files docs/formats.md describes."""

from __future__ import annotations

import json
import os
import subprocess

from support.builds import ROOT

EXAMPLES = ROOT / "examples"


def test_the_examples_script_runs(tmp_path):
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env["PATH"] = "/usr/bin:/bin"  # no ringdot on the PATH: the script finds .venv itself
    res = subprocess.run(
        ["bash", str(EXAMPLES / "run.sh"), str(out)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    assert "6/6 beacons identified" in res.stdout and "wrong IDs 0" in res.stdout
    poses = [json.loads(x) for x in (out / "poses.jsonl").read_text().splitlines()]
    assert len(poses) == 120 and sum(p["x"] is not None for p in poses) > 60
    assert (out / "run.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"
    samples = sorted(p.name for p in (out / "samples").iterdir())
    assert len(samples) == 6 and all(name.startswith("id-") for name in samples)
    decoded = res.stdout.strip().splitlines()[-1]  # protocol decode of the first samples file
    first_id = samples[0].split("-")[1]
    assert f"id {first_id}" in decoded


def test_the_example_inputs_are_documented():
    formats = (ROOT / "docs" / "formats.md").read_text()
    for key in ("fov_deg", "fx", "cx", "k1", "exposure_s"):
        assert f"`{key}`" in formats
    for key in ("protocol", "geometry", "led_keys", "address", "coding", "passive"):
        assert f"`{key}`" in formats
