"""Renderer speed: frames/s at 1280x1024 with 12 beacons, against a naive full-frame renderer that
casts every sub-pixel ray of the sensor at every beacon (same camera model, same supersampling)."""

from __future__ import annotations

import time

import numpy as np
from ringdot.camera import equidistant
from ringdot.formats.site import site_from_dict
from ringdot.sim.render import Renderer, SteadySource
from ringdot.sim.trajectory import PathBuilder

SUPERSAMPLE = 2  # kept small so the naive baseline stays within memory and time


def _scene():
    cam = equidistant(1280, 1024, 185.0, fps=60.0, exposure_s=1e-3)
    beacons = [
        {"id": 4 * i + j, "position": [1.5 * i, 1.5 * j, 3.0]} for i in range(3) for j in range(4)
    ]
    site = site_from_dict({"beacons": beacons})
    traj = PathBuilder(0.5, 0.5, z=0.4).straight(2.0, speed=1.0).turn(np.pi / 2, radius=1.0).build()
    return cam, site, traj


def _naive_frame(cam, site, pose, rays_cam: np.ndarray, gain: float) -> np.ndarray:
    """Every sub-pixel ray against every beacon, full frame."""
    h, w, s = cam.height, cam.width, SUPERSAMPLE
    rot = pose.rotation
    acc = np.zeros(h * s * w * s)
    origin = pose.position
    chunk = 1 << 18
    for start in range(0, len(rays_cam), chunk):
        d = np.nan_to_num(rays_cam[start : start + chunk]) @ rot.T
        for b in site.beacons:
            g = b.geometry
            n = g.normal
            denom = d @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(denom < 0, float(np.dot(b.position - origin, n)) / denom, np.nan)
            rho = np.linalg.norm(origin + t[:, None] * d - b.position, axis=1)
            ring = (rho >= g.ring_inner / 2) & (rho <= g.ring_outer / 2)
            dot = rho <= g.dot_diameter / 2
            acc[start : start + chunk] += gain * (ring | dot)
    img = acc.reshape(h, s, w, s).mean(axis=(1, 3))
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def run(report) -> None:
    cam, site, traj = _scene()
    sources = {b.id: SteadySource() for b in site.beacons}
    r = Renderer(
        site,
        cam,
        traj,
        sources,
        supersample=SUPERSAMPLE,
        read_noise=2.0,
        black_level=4.0,
        duration=2.0,
    )
    n = min(60, len(r))
    r.render(0)
    t0 = time.perf_counter()
    for i in range(n):
        r.render(i)
    ours = (time.perf_counter() - t0) / n

    s = SUPERSAMPLE
    us = (np.arange(cam.width * s) + 0.5) / s - 0.5
    vs = (np.arange(cam.height * s) + 0.5) / s - 0.5
    uu, vv = np.meshgrid(us, vs)
    rays_cam = cam.pixel_to_ray(np.stack([uu.ravel(), vv.ravel()], axis=1))  # intrinsics: once
    frames = 2
    t0 = time.perf_counter()
    for i in range(frames):
        _naive_frame(cam, site, r.pose_at(float(r.frame_time[i])), rays_cam, 200.0)
    naive = (time.perf_counter() - t0) / frames
    report.compare(
        "render 1280x1024, 12 beacons, 2x2 supersampling",
        ours,
        naive,
        "naive full frame",
        per="frame",
    )
    report.figure("render 1280x1024, 12 beacons: frames/s", 1.0 / ours, "frames/s")
    r4 = Renderer(site, cam, traj, sources, read_noise=2.0, black_level=4.0, duration=2.0)
    r4.render(0)
    t0 = time.perf_counter()
    for i in range(n):
        r4.render(i)
    report.figure(
        "render 1280x1024, 12 beacons, 4x4 (default): frames/s",
        n / (time.perf_counter() - t0),
        "frames/s",
    )
