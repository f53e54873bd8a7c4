"""CLI round trips: bearings -> poses JSONL (nulls when invalid), Monte Carlo, errors exit 2."""

import json
import math

import numpy as np
import pytest
from ringdot.cli.main import main
from ringdot.position import predict_bearings

SITE = """beacons:
  - {id: 1, position: [0.0, 0.0, 3.0]}
  - {id: 2, position: [4.0, 0.0, 3.0]}
  - {id: 3, position: [4.0, 4.0, 3.0]}
  - {id: 4, position: [0.0, 4.0, 3.2]}
  - {id: 5, position: [2.0, 5.0, 3.0]}
"""
B = np.array([[0, 0, 3], [4, 0, 3], [4, 4, 3], [0, 4, 3.2], [2, 5, 3.0]])


@pytest.fixture
def files(tmp_path):
    site = tmp_path / "site.yaml"
    site.write_text(SITE)
    truth = []
    with open(tmp_path / "b.jsonl", "w") as fh:
        for k in range(6):
            x, y, h = 1.0 + 0.2 * k, 1.5, wrap_h(3.0 + 0.1 * k)
            az, el = predict_bearings(B, x, y, 0.1, h)
            obs = [
                {"id": i + 1, "azimuth": float(a), "elevation": float(e)}
                for i, (a, e) in enumerate(zip(az, el, strict=True))
            ]
            if k == 3:
                obs = obs[:2]  # too few: invalid pose
            if k == 4:
                obs[2]["id"] = 2  # duplicate id: invalid pose
            fh.write(json.dumps({"frame": k, "t": k / 30, "obs": obs}) + "\n")
            truth.append((x, y, h))
    return tmp_path, truth


def wrap_h(h):
    return (h + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("method", ["rbl", "hial", "lookup", "mex", "pnp"])
def test_bearings_to_poses_round_trip(files, method, capsys):
    d, truth = files
    out = d / f"p_{method}.jsonl"
    rc = main(
        [
            "locate",
            "--bearings",
            str(d / "b.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--method",
            method,
            "--out",
            str(out),
            "--json",
            "--camera-z",
            "0.1",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    invalid = (4,) if method == "lookup" else (3, 4)  # Lookup also works from 2 beacons (eq. 13-17)
    assert summary["frames"] == 6 and summary["valid"] == 6 - len(invalid)
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["frame"] for r in recs] == list(range(6))
    tol = 0.03 if method == "mex" else 1e-5
    for k, r in enumerate(recs):
        if k == 3 and method == "lookup":
            assert math.hypot(r["x"] - truth[k][0], r["y"] - truth[k][1]) < 1e-6
            continue
        if k in invalid:
            assert (
                r["x"] is None
                and r["y"] is None
                and r["heading"] is None
                and r["residual_rms"] is None
            )
            assert r["inliers"] == []
            continue
        x, y, h = truth[k]
        assert math.hypot(r["x"] - x, r["y"] - y) < tol
        assert abs(wrap_h(r["heading"] - h)) < 0.02
        assert r["method"] == method and sorted(r["inliers"]) == [1, 2, 3, 4, 5]


def test_filter_and_plot(files, capsys):
    d, _ = files
    rc = main(
        [
            "locate",
            "--bearings",
            str(d / "b.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--filter",
            "--out",
            str(d / "pf.jsonl"),
            "--plot",
            str(d / "map.png"),
        ]
    )
    assert rc == 0
    recs = [json.loads(line) for line in (d / "pf.jsonl").read_text().splitlines()]
    assert recs[3]["x"] is not None  # the filter coasts over the short gap
    assert (d / "map.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_errors_exit_2_with_one_line(files, capsys):
    d, _ = files
    bad = d / "bad.jsonl"
    bad.write_text('{"frame": 0, "t": 0, "obs": [{"id": 1}]}\n')
    rc = main(
        [
            "locate",
            "--bearings",
            str(bad),
            "--site",
            str(d / "site.yaml"),
            "--out",
            str(d / "o.jsonl"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "bad.jsonl:1" in err and "azimuth" in err
    assert not (d / "o.jsonl").exists()
    rc = main(
        [
            "locate",
            "--bearings",
            str(d / "missing.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--out",
            str(d / "o.jsonl"),
        ]
    )
    assert rc == 2
    rc = main(
        [
            "locate",
            "--detections",
            str(d / "b.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--out",
            str(d / "o.jsonl"),
        ]
    )
    assert rc == 2 and "--camera-model" in capsys.readouterr().err


def test_sim_montecarlo_small(tmp_path, capsys):
    rc = main(
        [
            "sim",
            "montecarlo",
            "rbl",
            "--grid-half",
            "1",
            "--realisations",
            "2",
            "--outliers",
            "0,1",
            "--no-mex",
            "--json",
            "--plot",
            str(tmp_path / "h.png"),
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outliers"]["0"]["rbl"]["mean"] < 0.1
    assert (tmp_path / "h.png").exists()
    assert main(["sim", "montecarlo", "rbl", "--outliers", "x"]) == 2


def test_detections_with_camera_model_and_gravity(tmp_path, capsys):
    from ringdot.camera import equidistant
    from ringdot.formats.camera import write_camera
    from ringdot.position import predict_rays, tilt_matrix

    cam = equidistant()
    write_camera(cam, tmp_path / "camera.yaml")
    (tmp_path / "site.yaml").write_text(SITE)
    up = np.array([math.sin(0.05), 0.0, math.cos(0.05)])  # tilted by ~2.9 deg
    rays = predict_rays(B, 1.2, 1.6, 0.1, 0.8, tilt=tilt_matrix(up))
    uv = cam.ray_to_pixel(rays)
    tracks = [
        {
            "track": k,
            "u": float(u),
            "v": float(v),
            "area": 20,
            "intensity": 200,
            "id": k + 1,
        }
        for k, (u, v) in enumerate(uv)
    ]
    tracks.append({"track": 9, "u": 10.0, "v": 10.0, "area": 3, "intensity": 50, "id": None})
    (tmp_path / "d.jsonl").write_text(
        json.dumps({"frame": 0, "t": 0.0, "tracks": tracks, "gravity": list(-up)}) + "\n"
    )
    rc = main(
        [
            "locate",
            "--detections",
            str(tmp_path / "d.jsonl"),
            "--camera-model",
            str(tmp_path / "camera.yaml"),
            "--site",
            str(tmp_path / "site.yaml"),
            "--out",
            str(tmp_path / "p.jsonl"),
        ]
    )
    assert rc == 0
    rec = json.loads((tmp_path / "p.jsonl").read_text())
    assert math.hypot(rec["x"] - 1.2, rec["y"] - 1.6) < 1e-6 and abs(rec["z"] - 0.1) < 1e-6
    assert abs(wrap_h(rec["heading"] - 0.8)) < 1e-6


def test_unknown_ids_are_outliers_and_bad_options_exit_2(files, capsys):
    d, truth = files
    lines = (d / "b.jsonl").read_text().splitlines()
    rec = json.loads(lines[0])
    rec["obs"].append({"id": 77, "azimuth": 0.3})  # not in the site
    (d / "u.jsonl").write_text(json.dumps(rec) + "\n")
    rc = main(
        [
            "locate",
            "--bearings",
            str(d / "u.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--out",
            str(d / "u_out.jsonl"),
        ]
    )
    assert rc == 0
    out = json.loads((d / "u_out.jsonl").read_text())
    assert (
        out["outliers"] == [77]
        and math.hypot(out["x"] - truth[0][0], out["y"] - truth[0][1]) < 1e-6
    )
    rc = main(
        [
            "locate",
            "--bearings",
            str(d / "b.jsonl"),
            "--site",
            str(d / "site.yaml"),
            "--out",
            str(d / "o.jsonl"),
            "--beacon-width",
            "-1",
        ]
    )
    assert rc == 2 and "--beacon-width" in capsys.readouterr().err
