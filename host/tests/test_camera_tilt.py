"""Tilt compensation from gravity (Lookup eq. 3-4)."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.camera import level_rays, tilt_rotation
from ringdot.sim.trajectory import Pose


def test_level_camera_is_identity():
    np.testing.assert_allclose(tilt_rotation([0.0, 0.0, -9.81]), np.eye(3), atol=1e-15)


def test_accelerometer_reading_or_gravity_give_the_same_rotation():
    g = np.array([0.1, -0.2, -0.97])
    np.testing.assert_allclose(tilt_rotation(g), tilt_rotation(-g), atol=1e-15)


def test_eq3_by_hand_for_a_tilt_about_the_y_axis():
    # camera tilted so that "up" n = (sin b, 0, cos b): alpha = 0, T = Ry(-b) maps n to +z
    b = np.radians(10.0)
    g = -np.array([np.sin(b), 0.0, np.cos(b)])
    T = tilt_rotation(g)
    expected = np.array([[np.cos(b), 0, -np.sin(b)], [0, 1, 0], [np.sin(b), 0, np.cos(b)]])
    np.testing.assert_allclose(T, expected, atol=1e-15)
    np.testing.assert_allclose(T @ -g, [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("tilt", [(0.05, 0.0), (0.0, -0.12), (0.2, 0.15), (-0.3, 0.1)])
@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_levelled_rays_differ_from_world_rays_by_a_pure_yaw(tilt, heading):
    pose = Pose(0.0, np.zeros(3), heading, tilt)
    rng = np.random.default_rng(3)
    world = rng.normal(size=(50, 3))
    world /= np.linalg.norm(world, axis=1, keepdims=True)
    cam = world @ pose.rotation  # R^T w
    lev = level_rays(cam, pose.gravity_in_camera * 9.81)
    np.testing.assert_allclose(lev[:, 2], world[:, 2], atol=1e-12)  # elevations restored
    M = np.linalg.lstsq(world, lev, rcond=None)[0].T
    assert np.allclose(M[2], [0, 0, 1], atol=1e-12) and np.allclose(M[:, 2], [0, 0, 1], atol=1e-12)
    assert np.allclose(M @ M.T, np.eye(3), atol=1e-12)
    # minimal rotation: the residual yaw relative to the heading is second order in the tilt
    residual = np.arctan2(M[1, 0], M[0, 0]) + heading
    residual = (residual + np.pi) % (2 * np.pi) - np.pi
    assert abs(residual) <= 0.5 * (tilt[0] ** 2 + tilt[1] ** 2) + 1e-12


def test_bad_gravity_is_rejected():
    with pytest.raises(ValueError):
        tilt_rotation([0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        tilt_rotation([1.0, 2.0])
