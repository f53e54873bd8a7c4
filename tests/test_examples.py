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
    for key in ("fov_deg", "alpha", "fx", "cx", "k1", "exposure_s", "mount_tilt", "imu_rotation"):
        assert f"`{key}`" in formats
    for key in ("protocol", "geometry", "led_keys", "address", "coding", "passive"):
        assert f"`{key}`" in formats


# every reader module of ringdot.formats and the section of docs/formats.md that documents it
SECTIONS = {
    "site": "## site.yaml",
    "camera": "## camera.yaml",
    "trajectory": "## Trajectory CSV",
    "imu": "## IMU CSV",
    "obstacles": "## Ceiling obstacles",
    "frame_times": "## Frame-time files",
    "trace": "## Edge traces",
    "samples": "## Samples files",
    "detections": "## Detections JSONL",
    "bearings": "## Bearings JSONL",
    "poses": "## Poses JSONL",
    "truth": "## Ground truth JSONL",
}


def test_every_format_module_has_its_section():
    import pkgutil

    import ringdot.formats as formats

    modules = {m.name for m in pkgutil.iter_modules(formats.__path__)}
    contracts = {
        m for m in modules if not m.startswith("_") and m != "jsonl"
    }  # jsonl: shared rules
    assert contracts == set(SECTIONS), "a format module without a docs/formats.md section"
    text = (ROOT / "docs" / "formats.md").read_text()
    for section in SECTIONS.values():
        assert f"\n{section}" in text, section
