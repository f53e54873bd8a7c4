"""Trajectory CSV, interpolation and the path builder used by the renderer, tests and the demo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.errors import FormatError
from ringdot.formats.trajectory import read_trajectory, write_trajectory
from ringdot.sim.trajectory import PathBuilder, Trajectory, rotation_world_from_camera


def test_csv_round_trip_with_tilt(tmp_path):
    traj = Trajectory(
        t=np.array([0.0, 0.5, 1.0]),
        xyz=np.array([[0, 0, 0.5], [0.5, 0.1, 0.5], [1.0, 0.2, 0.6]]),
        heading=np.array([0.0, 0.2, 0.4]),
        tilt=np.array([[0.0, 0.0], [0.01, -0.02], [0.02, 0.0]]),
    )
    write_trajectory(traj, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == "t,x,y,z,heading,tilt_x,tilt_y"
    again = read_trajectory(tmp_path / "t.csv")
    np.testing.assert_allclose(again.xyz, traj.xyz)
    np.testing.assert_allclose(again.tilt, traj.tilt)
    p = again.pose_at(0.25)
    np.testing.assert_allclose(p.position, [0.25, 0.05, 0.5])
    assert p.heading == pytest.approx(0.1) and p.tilt == pytest.approx((0.005, -0.01))
    assert again.pose_at(5.0).heading == pytest.approx(0.4)  # clamped after the end


def test_heading_interpolates_across_the_wrap():
    traj = Trajectory(
        np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([math.pi - 0.1, -math.pi + 0.1])
    )
    h = traj.pose_at(0.5).heading
    assert math.cos(h) == pytest.approx(-1.0)


@pytest.mark.parametrize(
    "text, line, what",
    [
        ("t,x,y\n0,1,2\n", 1, "header"),
        ("t,x,y,z,heading\n0,0,0,0\n", 2, "5 comma-separated"),
        ("t,x,y,z,heading\n0,0,0,0,a\n", 2, "heading: expected a finite number"),
        ("t,x,y,z,heading\n0,0,0,0,0\n0,1,0,0,0\n", 3, "t: expected more than the previous"),
        ("# only a comment\n", None, "at least one row"),
        ("t,x,y,z,heading\n0,0,0,0,inf\n", 2, "finite"),
    ],
)
def test_csv_errors(tmp_path, text, line, what):
    p = tmp_path / "t.csv"
    p.write_text(text)
    with pytest.raises(FormatError, match=what) as info:
        read_trajectory(p)
    assert info.value.where == line


def test_path_builder_straight_arc_stop():
    traj = (
        PathBuilder(1.0, 2.0, z=0.4, direction=0.0)
        .straight(2.0, speed=1.0)
        .turn(math.pi / 2, radius=1.0)
        .stop(0.5)
        .turn(-math.pi / 2, rate=2.0)
        .build()
    )
    # straight: 2 s to (3, 2); quarter circle of radius 1 to the left at 1 m/s: pi/2 s to (4, 3)
    p = traj.pose_at(2.0)
    np.testing.assert_allclose(p.position, [3.0, 2.0, 0.4], atol=1e-12)
    p = traj.pose_at(2.0 + math.pi / 2)
    np.testing.assert_allclose(p.position[:2], [4.0, 3.0], atol=1e-9)
    assert p.heading == pytest.approx(math.pi / 2)
    # on the arc the distance to the turn centre (3, 3) stays 1 and the speed stays 1 m/s
    ts = np.linspace(2.0, 2.0 + math.pi / 2, 50)
    xyz, heading, _ = traj.sample(ts)
    np.testing.assert_allclose(np.hypot(xyz[:, 0] - 3.0, xyz[:, 1] - 3.0), 1.0, atol=1e-4)
    # stop then turn in place: position fixed, heading back to 0 after pi/4 s
    end = traj.t[-1]
    assert end == pytest.approx(2.0 + math.pi / 2 + 0.5 + math.pi / 4)
    np.testing.assert_allclose(traj.pose_at(end).position[:2], [4.0, 3.0], atol=1e-9)
    assert traj.pose_at(end).heading == pytest.approx(0.0, abs=1e-12)
    speeds = np.hypot(*np.diff(traj.xyz[:, :2], axis=0).T) / np.diff(traj.t)
    assert speeds.max() <= 1.0 + 1e-9


def test_rotation_convention():
    r = rotation_world_from_camera(math.pi / 2)
    np.testing.assert_allclose(r[:, 0], [0, 1, 0], atol=1e-15)  # camera +x along world +y
    np.testing.assert_allclose(r[:, 2], [0, 0, 1], atol=1e-15)  # optical axis up
    t = rotation_world_from_camera(0.0, 0.1, 0.0)
    np.testing.assert_allclose(t[:, 2], [0, -math.sin(0.1), math.cos(0.1)], atol=1e-15)
    assert np.allclose(t @ t.T, np.eye(3))


def test_builder_rejects_bad_segments():
    with pytest.raises(ValueError):
        PathBuilder(0, 0).straight(-1.0)
    with pytest.raises(ValueError):
        PathBuilder(0, 0).stop(0.0)
