"""``ringdot locate --method`` and ``--attitude`` on bearings of a tilted camera, ``--imu`` in
locate, and the run's pose filter at 2 m/s (it must follow the vehicle, not lag behind it)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from ringdot.cli.cmd_locate import METHOD_NAMES
from ringdot.cli.main import main
from ringdot.demo.scenario import field_path
from ringdot.formats.imu import ImuSamples, write_imu
from ringdot.localization.localizer import METHODS, RUN_FILTER
from ringdot.position import LEVEL_METHODS
from ringdot.position.filter import PoseFilter
from ringdot.position.pose import Pose
from ringdot.position.rotation import rotation_world_from_camera

# a 9 x 7 m room, 10 beacons at 3.0-3.6 m
BEACONS = np.array(
    [
        [0.5, 0.5, 3.0],
        [4.5, 0.3, 3.2],
        [8.5, 0.6, 3.1],
        [0.4, 3.5, 3.4],
        [4.6, 3.4, 3.6],
        [8.7, 3.6, 3.3],
        [0.6, 6.6, 3.1],
        [4.4, 6.7, 3.0],
        [8.4, 6.5, 3.2],
        [2.5, 5.0, 3.5],
    ]
)
TILT = (math.radians(1.0), math.radians(-0.6))
POSES = [(2.0 + 0.5 * k, 2.5 + 0.2 * k, 0.5, 0.3 + 0.1 * k) for k in range(8)]


def _camera_bearings(x, y, z, heading, tilt):
    """Azimuth/elevation of every beacon in the frame of a tilted camera (no gravity applied)."""
    r = rotation_world_from_camera(heading, *tilt)
    rays = (BEACONS - np.array([x, y, z])) @ r  # rows R^T (P - C)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    az = np.arctan2(rays[:, 1], rays[:, 0])
    el = np.arctan2(rays[:, 2], np.hypot(rays[:, 0], rays[:, 1]))
    return az, el


@pytest.fixture
def tilted(tmp_path):
    site = "beacons:\n" + "".join(
        f"  - {{id: {k + 1}, position: [{p[0]}, {p[1]}, {p[2]}]}}\n" for k, p in enumerate(BEACONS)
    )
    (tmp_path / "site.yaml").write_text(site)
    rng = np.random.default_rng(2)
    with open(tmp_path / "b.jsonl", "w") as fh:
        for k, (x, y, z, h) in enumerate(POSES):
            az, el = _camera_bearings(x, y, z, h, TILT)
            az += rng.normal(0, math.radians(0.02), az.shape)
            obs = [
                {"id": i + 1, "azimuth": float(a), "elevation": float(e)}
                for i, (a, e) in enumerate(zip(az, el, strict=True))
            ]
            obs[3]["azimuth"] += 0.4  # one outlier per frame
            fh.write(json.dumps({"frame": k, "t": k / 10, "obs": obs}) + "\n")
    return tmp_path


def _locate(d, capsys, *extra: str) -> list[dict]:
    out = d / "p.jsonl"
    args = ["locate", "--bearings", str(d / "b.jsonl"), "--site", str(d / "site.yaml")]
    assert main([*args, "--out", str(out), "--json", *extra]) == 0
    capsys.readouterr()
    return [json.loads(line) for line in out.read_text().splitlines()]


def _errors(records: list[dict]) -> np.ndarray:
    """2D errors (NaN for a frame without a pose)."""
    return np.array(
        [
            math.nan if r["x"] is None else math.hypot(r["x"] - p[0], r["y"] - p[1])
            for r, p in zip(records, POSES, strict=True)
        ]
    )


def test_method_lists_agree():
    assert set(METHOD_NAMES) == set(LEVEL_METHODS)
    assert set(METHODS) <= set(LEVEL_METHODS)


@pytest.mark.parametrize("method", ["rbl", "pnp-ransac", "hial", "lookup"])
def test_every_robust_method_gives_the_full_attitude_pose_of_a_tilted_camera(
    tilted, capsys, method
):
    extra = ("--camera-z", "0.5") if method == "lookup" else ()  # Lookup needs the height
    recs = _locate(tilted, capsys, "--method", method, *extra)
    assert all(r["method"] == method for r in recs)
    assert all(r["solution"] == "full-attitude" for r in recs)
    assert _errors(recs).max() < 0.02
    for r in recs:
        assert 4 in r["outliers"]  # the shuffled bearing is not used
        assert r["tilt"] == pytest.approx(list(TILT), abs=math.radians(0.1))
        assert r["covariance"]["axes"] == ["x", "y", "heading", "tilt_x", "tilt_y"]
    level = _locate(tilted, capsys, "--method", method, "--attitude", "level", *extra)
    if method == "pnp-ransac":  # PnP solves the whole attitude itself
        assert all(r["solution"] == "full-attitude" for r in level)
        return
    assert all(r["solution"] == "level" for r in level if r["x"] is not None)
    assert np.nanmean(_errors(level)) > 3 * _errors(recs).mean()  # the tilt costs the level model


@pytest.mark.parametrize("method", ["mex", "pnp"])
def test_reference_methods_run(tilted, capsys, method):
    recs = _locate(tilted, capsys, "--method", method)
    assert all(r["method"] == method and r["x"] is not None for r in recs)


def test_imu_tilt_levels_the_bearings_in_locate(tilted, capsys):
    t = np.array([0.0, 1.0])
    write_imu(ImuSamples(t=t, tilt=np.array([TILT, TILT])), tilted / "imu.csv")
    level = _locate(tilted, capsys, "--attitude", "level")
    with_imu = _locate(tilted, capsys, "--attitude", "level", "--imu", str(tilted / "imu.csv"))
    assert _errors(with_imu).max() < 0.02 < _errors(level).mean()


def test_run_filter_adds_at_most_a_fifth_at_2_m_s():
    """The field drive (0.8 m/s^2 up to 2 m/s, 1 m/s^2 braking, turns) measured with 4 mm of
    noise per frame at 30 fps: the filtered error stays within 1.2x the unfiltered one (the
    generic filter settings lag: about twice), and every filtered pose has a covariance."""
    path = field_path()
    t = np.arange(0.0, path.t[-1], 1 / 30)
    xyz, heading, _ = path.sample(t)
    rng = np.random.default_rng(0)

    def run(filt: PoseFilter) -> tuple[float, float]:
        raw_e, out_e = [], []
        for k in range(len(t)):
            n = rng.normal(0.0, 0.004, 2)
            pose = Pose(xyz[k, 0] + n[0], xyz[k, 1] + n[1], 0.4, heading[k])
            out = filt.update(t[k], pose)
            assert out.covariance is not None and out.covariance.shape == (3, 3)
            raw_e.append(math.hypot(*n))
            out_e.append(math.hypot(out.x - xyz[k, 0], out.y - xyz[k, 1]))
        return float(np.mean(out_e)), float(np.mean(raw_e))

    filtered, raw = run(PoseFilter(RUN_FILTER))
    assert filtered <= 1.2 * raw
    generic, raw2 = run(PoseFilter())
    assert generic > 1.5 * raw2  # what the run's filter settings fix
