"""Renderer geometry: projected beacon centres follow the camera model and the pose convention."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ringdot.camera import equidistant, load
from ringdot.formats.site import site_from_dict
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.trajectory import PathBuilder, Trajectory, rotation_world_from_camera

DATA = Path(__file__).parent / "data"


def grid_site(n=3, spacing=1.5, z=3.0, **geometry):
    beacons = []
    for i in range(n):
        for j in range(n):
            b = {"id": i * n + j, "position": [i * spacing - spacing, j * spacing - spacing, z]}
            if geometry:
                b["geometry"] = geometry
            beacons.append(b)
    return site_from_dict({"beacons": beacons})


def blob_centroid(img, u, v, half=12):
    u0, v0 = int(round(u)) - half, int(round(v)) - half
    patch = img[max(v0, 0) : v0 + 2 * half + 1, max(u0, 0) : u0 + 2 * half + 1].astype(float)
    vv, uu = np.mgrid[
        max(v0, 0) : max(v0, 0) + patch.shape[0], max(u0, 0) : max(u0, 0) + patch.shape[1]
    ]
    w = patch.sum()
    return (uu * patch).sum() / w, (vv * patch).sum() / w, w


@pytest.mark.parametrize("camera_name", ["equidistant", "ocam"])
def test_truth_centres_are_the_camera_model_projection(camera_name):
    cam = (
        equidistant(640, 512, 185.0)
        if camera_name == "equidistant"
        else load(DATA / "ocam_calib_results_360sl.txt")
    )
    site = grid_site()
    traj = Trajectory(
        t=np.array([0.0, 1.0]),
        xyz=np.array([[0.2, -0.3, 0.8], [0.5, 0.1, 0.8]]),
        heading=np.array([0.3, 0.9]),
        tilt=np.array([[0.05, -0.02], [0.1, 0.04]]),
    )
    r = Renderer(site, cam, traj, {b.id: SteadySource() for b in site.beacons}, fps=10.0)
    assert len(r) == 10
    for pos in (0, 7):
        truth = r.truth(pos)
        p = truth.pose
        rot = rotation_world_from_camera(p.heading, *p.tilt)
        rays = (site.positions() - p.position) @ rot
        expected = cam.ray_to_pixel(rays)
        seen = {v.id: (v.u, v.v) for v in truth.views if v.kind == "beacon"}
        assert set(seen) == {b.id for b in site.beacons}
        for i, b in enumerate(site.beacons):
            np.testing.assert_allclose(seen[b.id], expected[i], atol=1e-9)
        _, again = r.render(pos)
        assert [(v.id, v.u, v.v) for v in again.views] == [(v.id, v.u, v.v) for v in truth.views]


def test_rendered_blob_centroids_sit_on_the_projected_centres():
    cam = equidistant(640, 512, 185.0)
    site = grid_site(dot_diameter=0.06, ring_inner=0.1, ring_outer=0.16)
    traj = Trajectory.static(0.1, 0.2, 0.5, heading=0.4, duration=0.2)
    r = Renderer(
        site,
        cam,
        traj,
        {b.id: SteadySource() for b in site.beacons},
        fps=10.0,
        bit_depth=16,
        gain=2000.0,
        supersample=6,
    )
    img, truth = r.render(0)
    for v in truth.views:
        cu, cv, w = blob_centroid(img, v.u, v.v)
        assert w > 0
        assert np.hypot(cu - v.u, cv - v.v) < 0.1, v


def test_pose_convention_heading_and_axes():
    cam = equidistant(401, 401, 185.0)
    site = site_from_dict({"beacons": [{"id": 1, "position": [1.0, 0.0, 1.0]}]})
    cx = cy = 200.0
    # heading 0: camera +x = world +x -> the beacon is right of the centre (u > cx), on row v = cy
    r0 = Renderer(site, cam, Trajectory.static(0, 0, 0, heading=0.0), {1: SteadySource()}, fps=4.0)
    v0 = r0.truth(0).views[0]
    assert v0.u > cx + 50 and abs(v0.v - cy) < 1e-9
    # heading +90 deg: camera +y = world -x, so the beacon at world +x is at -y: above the centre
    r1 = Renderer(
        site, cam, Trajectory.static(0, 0, 0, heading=np.pi / 2), {1: SteadySource()}, fps=4.0
    )
    v1 = r1.truth(0).views[0]
    assert abs(v1.u - cx) < 1e-9 and v1.v < cy - 50
    # 45 deg elevation = 45 deg off axis: r = f * pi/4 with f = 200.5 / (92.5 deg)
    f = 200.5 / np.radians(92.5)
    assert v0.u - cx == pytest.approx(f * np.pi / 4, rel=1e-12)


def test_beacons_behind_the_camera_or_facing_away_are_not_drawn():
    cam = equidistant(320, 256, 185.0)
    site = site_from_dict(
        {
            "beacons": [
                {"id": 1, "position": [0.0, 0.0, -1.0]},  # below a camera that looks up
                {
                    "id": 2,
                    "position": [0.5, 0.0, 2.0],
                    "geometry": {"normal": [0, 0, 1]},
                },  # faces the ceiling
                {"id": 3, "position": [-0.5, 0.0, 2.0]},
            ]
        }
    )
    r = Renderer(
        site, cam, Trajectory.static(0, 0, 0), {i: SteadySource() for i in (1, 2, 3)}, fps=4.0
    )
    img, truth = r.render(0)
    assert [v.id for v in truth.views] == [3]
    assert img.sum() > 0


def test_moving_camera_path_moves_the_blob():
    cam = equidistant(320, 256, 185.0)
    site = site_from_dict({"beacons": [{"id": 1, "position": [2.0, 0.0, 3.0]}]})
    traj = PathBuilder(0.0, 0.0, z=0.5).straight(1.0, speed=1.0).build()
    r = Renderer(site, cam, traj, {1: SteadySource()}, fps=10.0)
    us = [r.truth(i).views[0].u for i in range(len(r))]
    assert np.all(np.diff(us) < 0)  # driving toward the beacon: it moves toward the image centre


def test_tilted_camera_levelled_bearings_recover_the_true_elevations():
    from ringdot.camera import level_rays
    from ringdot.sim.render import project_point

    cam = load(DATA / "ocam_calib_results_360sl.txt")
    site = grid_site()
    tilt = (0.08, -0.05)
    traj = Trajectory(
        t=np.array([0.0, 1.0]),
        xyz=np.array([[0.3, 0.2, 0.5], [0.3, 0.2, 0.5]]),
        heading=np.array([0.7, 0.7]),
        tilt=np.array([tilt, tilt]),
    )
    r = Renderer(site, cam, traj, {b.id: SteadySource() for b in site.beacons}, fps=4.0)
    truth = r.truth(0)
    rec = truth.to_json()
    assert rec["tilt"] == list(tilt)
    gravity = np.array(rec["gravity"])
    uv = np.array([(v.u, v.v) for v in truth.views])
    rays = level_rays(cam.pixel_to_ray(uv), gravity)
    d = site.positions([v.id for v in truth.views]) - truth.pose.position
    true_el = np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    np.testing.assert_allclose(
        np.arctan2(rays[:, 2], np.hypot(rays[:, 0], rays[:, 1])), true_el, atol=1e-4
    )
    # azimuth differences between beacons are preserved (heading-free ADoA input)
    az = np.arctan2(rays[:, 1], rays[:, 0])
    true_az = np.arctan2(d[:, 1], d[:, 0])
    diff = np.angle(np.exp(1j * (np.diff(az) - np.diff(true_az))))
    assert np.abs(diff).max() < 1e-3
    np.testing.assert_allclose(
        project_point(cam, truth.pose, site.positions([truth.views[0].id])[0]), uv[0]
    )
