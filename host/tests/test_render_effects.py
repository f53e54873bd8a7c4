"""Renderer effects: mirror reflections, occluders, hidden windows, frame timing, drops, phases."""

from __future__ import annotations

import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.scene import Hidden, Mirror, Occluder
from ringdot.sim.trajectory import Trajectory, rotation_world_from_camera

CAM = equidistant(480, 480, 185.0)
GEOM = {"dot_diameter": 0.06, "ring_inner": 0.12, "ring_outer": 0.2}


def site(*beacons):
    return site_from_dict(
        {"beacons": [{"id": i, "position": list(p), "geometry": GEOM} for i, p in beacons]}
    )


def patch_sum(img, u, v, half=10):
    u, v = int(round(u)), int(round(v))
    return float(img[max(v - half, 0) : v + half + 1, max(u - half, 0) : u + half + 1].sum())


def renderer(s, camera_xyz=(0.0, 0.0, 0.0), **kw):
    kw.setdefault("fps", 10.0)
    kw.setdefault("bit_depth", 16)
    kw.setdefault("gain", 1000.0)
    traj = Trajectory.static(*camera_xyz, heading=0.0, duration=1.0)
    return Renderer(s, CAM, traj, {b.id: SteadySource() for b in s.beacons}, **kw)


def test_wall_mirror_adds_a_dimmer_mirrored_copy():
    s = site((1, (1.0, 0.0, 2.0)))
    wall = Mirror(point=[2.0, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], reflectance=0.3)
    r = renderer(s, mirrors=[wall])
    img, truth = r.render(0)
    direct = truth.centre_of(1, "beacon")
    mirrored = truth.centre_of(1, "reflection")
    assert direct is not None and mirrored is not None
    # the mirror image sits where the reflected point (3, 0, 2) projects
    rot = rotation_world_from_camera(0.0)
    expected = CAM.ray_to_pixel((np.array([[3.0, 0.0, 2.0]]) - 0.0) @ rot)[0]
    np.testing.assert_allclose(mirrored, expected, atol=1e-9)
    a, b = patch_sum(img, *direct), patch_sum(img, *mirrored)
    assert b > 0

    # dimmer by the reflectance and smaller: a downward disc at distance d and off-axis angle theta
    # spans a solid angle ~ cos(theta) / d^2, and the equidistant lens gives f^2 theta / sin(theta)
    # pixels per steradian
    def apparent(x):
        d, theta = np.hypot(x, 2.0), np.arctan2(x, 2.0)
        return np.cos(theta) / d**2 * theta / np.sin(theta)

    assert b / a == pytest.approx(0.3 * apparent(3.0) / apparent(1.0), rel=0.03)
    assert len([v for v in truth.views if v.kind == "reflection"]) == 1


def test_no_reflection_when_camera_or_beacon_is_behind_the_mirror_or_not_listed():
    wall = Mirror(point=[2.0, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], reflectance=0.3)
    s = site((1, (1.0, 0.0, 2.0)), (2, (2.5, 0.5, 2.0)))  # beacon 2 is behind the wall
    _, truth = renderer(s, mirrors=[wall]).render(0)
    assert [v.id for v in truth.views if v.kind == "reflection"] == [1]
    _, truth = renderer(s, camera_xyz=(3.0, 0.0, 0.0), mirrors=[wall]).render(0)
    assert not [v for v in truth.views if v.kind == "reflection"]
    only2 = Mirror(point=[2.0, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], ids=[2])
    _, truth = renderer(s, mirrors=[only2]).render(0)
    assert not [v for v in truth.views if v.kind == "reflection"]


def test_occluder_hides_the_beacon_during_its_time_window():
    s = site((1, (0.5, 0.0, 2.0)))
    shelf = Occluder.horizontal(0.0, -0.5, 1.0, 0.5, 1.0, t_start=0.25, t_end=0.55)
    r = renderer(s, occluders=[shelf])
    sums, occluded = [], []
    for pos in range(len(r)):
        img, truth = r.render(pos)
        sums.append(float(img.sum()))
        occluded.append(truth.views[0].occluded)
    times = r.frame_time
    inside = (times >= 0.25) & (times < 0.55)
    assert inside.any() and (~inside).any()
    assert all(s == 0 for s, i in zip(sums, inside, strict=True) if i)
    assert all(s > 1000 for s, i in zip(sums, inside, strict=True) if not i)
    assert occluded == list(inside)


def test_partial_occluder_removes_part_of_the_beacon():
    s = site((1, (0.0, 0.0, 2.0)))
    full = float(renderer(s).render(0)[0].sum())
    # a half-plane edge through the beacon's centre line of sight, halfway up
    half = Occluder.horizontal(0.0, -1.0, 1.0, 1.0, 1.0)
    img, truth = renderer(s, occluders=[half]).render(0)
    assert float(img.sum()) == pytest.approx(full / 2, rel=0.03)
    left = img[:, : int(round(truth.views[0].u)) - 1]
    right = img[:, int(round(truth.views[0].u)) + 2 :]
    assert left.sum() > 0 and right.sum() == 0  # +x (world) half is blocked: it is +u in the image


def test_hidden_window_hides_the_direct_view_only():
    s = site((1, (1.0, 0.0, 2.0)))
    wall = Mirror(point=[2.0, 0.0, 0.0], normal=[-1.0, 0.0, 0.0])
    r = renderer(s, mirrors=[wall], hidden=[Hidden(1, 0.0, 0.35)])
    img, truth = r.render(1)  # t = 0.1: hidden
    direct = [v for v in truth.views if v.kind == "beacon"][0]
    refl = [v for v in truth.views if v.kind == "reflection"][0]
    assert direct.occluded and not refl.occluded
    assert patch_sum(img, direct.u, direct.v) == 0 and patch_sum(img, refl.u, refl.v) > 0
    img, truth = r.render(5)  # t = 0.5: visible again
    direct = [v for v in truth.views if v.kind == "beacon"][0]
    assert not direct.occluded and patch_sum(img, direct.u, direct.v) > 0


def test_frame_times_with_rate_error_jitter_and_drops():
    s = site((1, (0.0, 0.0, 2.0)))
    r = renderer(s, fps=30.0, fps_error_hz=-0.1)
    np.testing.assert_allclose(r.frame_time, np.arange(len(r)) / 29.9, atol=1e-15)
    assert len(r) == 29  # floor(1 s * 29.9 Hz)
    r = renderer(s, fps=30.0, jitter_s=100e-6, seed=3)
    dev = r.frame_time - r.frame_index / 30.0
    assert np.abs(dev).max() <= 100e-6 and np.abs(dev).max() > 50e-6
    r = renderer(s, fps=30.0, drop_frames=frozenset({3, 7}))
    assert 3 not in r.frame_index and 7 not in r.frame_index and len(r) == 28
    frames = list(r.frames())
    assert [f[0] for f in frames] == list(r.frame_index)
    r = renderer(s, fps=100.0, drop_prob=0.1, seed=5)
    assert 80 <= len(r) < 100


def test_beacon_phases_are_random_per_beacon_but_reproducible():
    s = site((1, (0.0, 0.0, 2.0)), (2, (1.0, 0.0, 2.0)))
    a, b = renderer(s, seed=11), renderer(s, seed=11)
    assert a.clock_phase == b.clock_phase
    assert a.clock_phase[1] != a.clock_phase[2]
    c = renderer(s, seed=12)
    assert c.clock_phase != a.clock_phase
    assert renderer(s, phases={1: 0.25}).clock_phase[1] == 0.25
    assert all(0 <= p < 0.1 for p in a.clock_phase.values())  # within one frame period (10 fps)


def test_passive_lights_are_drawn_steady():
    s = site_from_dict({"beacons": [], "passive": [{"name": "lamp", "position": [0.5, 0.5, 2.0]}]})
    r = Renderer(s, CAM, Trajectory.static(0, 0, 0), {}, fps=10.0)
    img, truth = r.render(0)
    assert truth.views[0].kind == "passive" and truth.views[0].id == "lamp"
    assert patch_sum(img, truth.views[0].u, truth.views[0].v) > 0


def test_floor_mirror_image_lies_beyond_ninety_degrees_off_axis():
    wide = equidistant(480, 480, 220.0)
    s = site((1, (5.0, 0.0, 1.0)))  # mirror image at (5, 0, -1): 106.7 deg off axis
    floor = Mirror(point=[0.0, 0.0, 0.0], normal=[0.0, 0.0, 1.0], reflectance=0.5)
    traj = Trajectory.static(0.0, 0.0, 0.5)
    r = Renderer(
        s, wide, traj, {1: SteadySource()}, mirrors=[floor], fps=10.0, gain=1000.0, bit_depth=16
    )
    img, truth = r.render(0)
    refl = [v for v in truth.views if v.kind == "reflection"]
    assert len(refl) == 1 and refl[0].in_image
    ray = wide.pixel_to_ray([[refl[0].u, refl[0].v]])[0]
    assert ray[2] < 0  # below the horizon: more than 90 degrees off the optical axis
    np.testing.assert_allclose(ray, np.array([5.0, 0.0, -1.5]) / np.hypot(5.0, 1.5), atol=1e-9)
    assert patch_sum(img, refl[0].u, refl[0].v) > 0
    # the 185 degree lens does not reach that far below the horizon
    r185 = Renderer(s, CAM, traj, {1: SteadySource()}, mirrors=[floor], fps=10.0)
    assert not [v for v in r185.truth(0).views if v.kind == "reflection"]
