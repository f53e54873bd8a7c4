"""Bearings conventions, tilt compensation, JSONL files, back-projection and the pose filter."""

import json
import math

import numpy as np
import pytest
from ringdot.errors import FormatError
from ringdot.formats.bearings import BearingsFrame, read_bearings, write_bearings
from ringdot.formats.poses import write_poses
from ringdot.position import (
    FilterConfig,
    Pose,
    PoseFilter,
    locate_rbl,
    predict_bearings,
    predict_pixels,
    predict_rays,
    rays_to_bearings,
    tilt_matrix,
)
from ringdot.position.angles import wrap
from ringdot.sim.montecarlo import EquidistantFisheye


def test_azimuth_convention():
    # a beacon due +y of the camera, camera heading 0: azimuth +90 deg (counter-clockwise from +x)
    az, el = predict_bearings([[0.0, 5.0, 5.0]], 0.0, 0.0, 0.0, 0.0)
    assert az[0] == pytest.approx(math.pi / 2) and el[0] == pytest.approx(math.pi / 4)
    # camera turned by +90 deg: the same beacon is now straight along the camera x axis
    az, _ = predict_bearings([[0.0, 5.0, 5.0]], 0.0, 0.0, 0.0, math.pi / 2)
    assert az[0] == pytest.approx(0.0)
    # rays -> bearings is the inverse of bearings -> rays
    rays = predict_rays([[1.0, -2.0, 3.0], [-4.0, 0.5, -0.2]], 0.1, 0.2, 0.3, 0.4)
    a2, e2 = rays_to_bearings(rays)
    a1, e1 = predict_bearings([[1.0, -2.0, 3.0], [-4.0, 0.5, -0.2]], 0.1, 0.2, 0.3, 0.4)
    assert np.allclose(a1, a2) and np.allclose(e1, e2)
    assert e1[1] < 0  # below the horizon: more than 90 deg off axis, still fine


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_tilt_compensation_restores_bearings(sign):
    rng = np.random.default_rng(4)
    b = np.column_stack([rng.uniform(-5, 5, (6, 2)), np.full(6, 3.0)])
    # level-frame -> tilted camera frame by a 4 deg tilt towards 30 deg
    up = np.array(
        [
            math.sin(math.radians(4)) * math.cos(0.5),
            math.sin(math.radians(4)) * math.sin(0.5),
            math.cos(math.radians(4)),
        ]
    )
    t = tilt_matrix(up)  # maps the measured up vector to +z
    assert np.allclose(t @ up, [0, 0, 1])
    rays_tilted = predict_rays(b, 0.5, 0.5, 0.0, 1.0, tilt=t)
    gravity = -sign * up  # either sign is accepted (gravity direction or accelerometer reading)
    az, el = rays_to_bearings(rays_tilted, gravity)
    az0, el0 = predict_bearings(b, 0.5, 0.5, 0.0, 1.0)
    assert np.allclose(wrap(az - az0), 0, atol=1e-12) and np.allclose(el, el0, atol=1e-12)
    pose = locate_rbl(b, az, el)
    assert math.hypot(pose.x - 0.5, pose.y - 0.5) < 1e-9
    # uncompensated, the pose is off by a few cm per degree
    az_raw, el_raw = rays_to_bearings(rays_tilted)
    off = locate_rbl(b, az_raw, el_raw)
    assert 0.02 < math.hypot(off.x - 0.5, off.y - 0.5) < 0.5


def test_backprojected_pixels_are_where_the_camera_sees_the_points():
    # (naming blobs from these pixels: host/tests/test_localization_naming.py)
    cam = EquidistantFisheye()
    b = np.array([[1.0, 1.0, 3.0], [-2.0, 1.5, 3.0], [0.5, -3.0, 3.2], [3.0, -1.0, 3.0]])
    uv = predict_pixels(cam, b, 0.2, 0.1, 0.0, 0.7)
    rays = predict_rays(b, 0.2, 0.1, 0.0, 0.7)
    assert np.allclose(cam.ray_to_pixel(rays), uv)
    az, el = predict_bearings(b, 0.2, 0.1, 0.0, 0.7)
    back = rays_to_bearings(cam.pixel_to_ray(uv))
    assert np.allclose(wrap(back[0] - az), 0.0, atol=1e-9) and np.allclose(back[1], el, atol=1e-9)


def test_bearings_jsonl_round_trip_and_errors(tmp_path):
    f = BearingsFrame(
        frame=3,
        t=0.1,
        ids=[7, 9],
        azimuth=np.array([0.1, -2.0]),
        elevation=np.array([0.5, np.nan]),
        uv=np.array([[10.0, 20.0], [np.nan, np.nan]]),
        gravity=np.array([0.0, 0.1, -1.0]),
    )
    p = tmp_path / "b.jsonl"
    write_bearings(p, [f])
    rec = json.loads(p.read_text())
    assert rec["obs"][1] == {"id": 9, "azimuth": -2.0} and rec["obs"][0]["u"] == 10.0
    back = read_bearings(p)[0]
    assert (
        back.ids == [7, 9]
        and np.isnan(back.elevation[1])
        and np.allclose(back.gravity, [0, 0.1, -1])
    )
    p.write_text('{"frame": 1, "obs": [{"id": 1, "azimuth": "x"}]}\n')
    with pytest.raises(FormatError, match=r"b.jsonl:1.*azimuth"):
        read_bearings(p)
    p.write_text("{nope\n")
    with pytest.raises(FormatError, match="b.jsonl:1: expected one JSON object"):
        read_bearings(p)
    # atomic writer: a failing record leaves no half-written file and no temp files
    out = tmp_path / "poses.jsonl"
    with pytest.raises(TypeError):
        write_poses(out, [{"x": 1.0}, {"x": object()}])
    assert not out.exists() and list(tmp_path.glob(".poses*")) == []


def test_filter_wraps_heading_and_coasts_over_gaps():
    cfg = FilterConfig(max_gap=0.5)
    f = PoseFilter(cfg)
    out = []
    for k in range(40):
        t = k / 30.0
        h = wrap(3.0 + 0.6 * t)  # turning through +-pi
        pose = (
            Pose(x=0.5 * t, y=0.0, z=0.1, heading=h) if not 20 <= k < 25 else Pose.invalid("lost")
        )
        out.append(f.update(t, pose))
    assert all(p.valid for p in out)
    for k in range(26, 40):
        t = k / 30.0
        assert abs(wrap(out[k].heading - wrap(3.0 + 0.6 * t))) < 0.02
        assert abs(out[k].x - 0.5 * t) < 0.02
    assert out[22].reason == "predicted"
    # a long gap resets the filter: invalid output until a pose arrives again
    late = f.update(3.0, Pose.invalid("lost"))
    assert not late.valid and late.to_record([], 0, 3.0)["x"] is None
    again = f.update(3.1, Pose(x=5.0, y=5.0, z=None, heading=0.0))
    assert again.valid and again.x == 5.0


def test_filter_rejects_a_jump_then_follows_a_real_one():
    f = PoseFilter(FilterConfig(max_rejects=3))
    for k in range(10):
        f.update(k * 0.1, Pose(x=1.0, y=1.0, z=None, heading=0.0))
    glitch = f.update(1.0, Pose(x=9.0, y=1.0, z=None, heading=0.0))
    assert abs(glitch.x - 1.0) < 0.05
    reasons = []
    for k in range(3):
        p = f.update(1.1 + 0.1 * k, Pose(x=4.0, y=1.0, z=None, heading=0.0))
        reasons.append(p.reason)
    assert "filter re-initialised" in reasons and abs(p.x - 4.0) < 1e-6
