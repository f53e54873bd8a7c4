"""Kannala-Brandt model, the 185 degree equidistant lens, cv2.fisheye import, camera.yaml."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from ringdot.camera import (
    KannalaBrandtModel,
    equidistant,
    load,
    read_opencv_fisheye,
    write_opencv_fisheye,
)
from ringdot.errors import FormatError
from ringdot.formats.camera import write_camera


def rays_at(theta_deg, phi_deg):
    th, ph = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack(
        [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1
    ).reshape(-1, 3)


@pytest.fixture
def kb() -> KannalaBrandtModel:
    return KannalaBrandtModel(
        1280, 1024, fx=330.0, fy=328.0, cx=641.2, cy=509.7, k1=0.02, k2=-0.006, k3=0.001, k4=-0.0001
    )


def test_round_trip_including_beyond_ninety_degrees(kb):
    th, ph = np.meshgrid(np.linspace(0, 100, 51), np.linspace(-180, 180, 37))
    rays = rays_at(th, ph)
    uv = kb.ray_to_pixel(rays)
    assert np.isfinite(uv).all()
    np.testing.assert_allclose(kb.pixel_to_ray(uv), rays, atol=1e-10)
    px = np.stack(np.meshgrid(np.arange(0, 1280, 16.0), np.arange(0, 1024, 16.0)), -1).reshape(
        -1, 2
    )
    r = kb.pixel_to_ray(px)
    ok = np.isfinite(r).all(axis=1)
    assert np.max(np.degrees(np.arccos(np.clip(r[ok, 2], -1, 1)))) > 90
    np.testing.assert_allclose(kb.ray_to_pixel(r[ok]), px[ok], atol=1e-8)


def test_projection_by_hand():
    # theta = 60 deg, k1 = 0.1: theta_d = t (1 + 0.1 t^2) = 1.0471976 * 1.1096623 = 1.1620356
    cam = KannalaBrandtModel(100, 100, fx=100.0, fy=50.0, cx=10.0, cy=20.0, k1=0.1)
    uv = cam.ray_to_pixel(rays_at(60.0, 0.0))[0]
    np.testing.assert_allclose(uv, [10.0 + 116.20356, 20.0], atol=1e-4)
    uv = cam.ray_to_pixel(rays_at(60.0, 90.0))[0]
    np.testing.assert_allclose(uv, [10.0, 20.0 + 58.10178], atol=1e-4)


def test_equidistant_185_maps_rays_beyond_ninety_degrees_to_distinct_pixels():
    cam = equidistant(1280, 1024, 185.0)
    assert cam.field_of_view_deg == pytest.approx(185.0)
    theta = np.array([85.0, 89.0, 90.0, 90.5, 91.0, 92.0, 92.5])
    uv = cam.ray_to_pixel(rays_at(theta, 0.0))
    assert np.isfinite(uv).all()
    assert np.all(np.diff(uv[:, 0]) > 2.0)
    # r = f theta with the image circle = sensor height (1024 px) for 185 degrees
    f = 512.0 / np.radians(92.5)
    np.testing.assert_allclose(uv[:, 0] - cam.cx, f * np.radians(theta), rtol=1e-12)
    assert np.isnan(cam.ray_to_pixel(rays_at([93.0, 150.0, 180.0], 0.0))).all()
    assert np.isnan(cam.ray_to_pixel(np.zeros((1, 3)))).all()


def test_rays_need_not_be_unit_and_z_may_be_zero_or_negative():
    cam = equidistant(800, 800, 185.0)
    uv = cam.ray_to_pixel(np.array([[5.0, 0.0, 0.0], [3.0, 0.0, -0.05]]))
    assert np.isfinite(uv).all() and uv[1, 0] > uv[0, 0]


def test_opencv_fisheye_import_agrees_with_cv2_below_ninety_degrees(tmp_path):
    K = np.array([[331.5, 0.0, 640.3], [0.0, 330.9, 511.8], [0.0, 0.0, 1.0]])
    D = np.array([0.031, -0.012, 0.0042, -0.0007])
    path = tmp_path / "fisheye.yaml"
    write_opencv_fisheye(str(path), K, D, 1280, 1024)
    cam = load(path)
    assert isinstance(cam, KannalaBrandtModel) and (cam.width, cam.height) == (1280, 1024)
    rays = rays_at(*np.meshgrid(np.linspace(1, 80, 20), np.linspace(0, 350, 15)))
    ours = cam.ray_to_pixel(rays)
    theirs, _ = cv2.fisheye.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-6)
    # and ours keeps working where cv2's atan(r) model cannot: behind the image plane
    assert np.isfinite(cam.ray_to_pixel(rays_at(100.0, 30.0))).all()


def test_opencv_fisheye_errors(tmp_path):
    p = tmp_path / "nok.yaml"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("D", np.zeros((4, 1)))
    fs.release()
    with pytest.raises(FormatError, match="camera matrix"):
        load(p)
    p2 = tmp_path / "nosize.yaml"
    fs = cv2.FileStorage(str(p2), cv2.FILE_STORAGE_WRITE)
    fs.write("K", np.eye(3) * 300)
    fs.write("D", np.zeros((4, 1)))
    fs.release()
    with pytest.raises(FormatError, match="image_width"):
        read_opencv_fisheye(str(p2))
    cam = read_opencv_fisheye(str(p2), width=640, height=480)
    assert cam.width == 640


def test_camera_yaml_models(tmp_path):
    (tmp_path / "kb.yaml").write_text(
        "model: kannala_brandt\nwidth: 1280\nheight: 1024\nfx: 330\nfy: 330\ncx: 640\ncy: 512\n"
        "k1: 0.01\nk2: 0\nk3: 0\nk4: 0\nfps: 120\nexposure_s: 0.0002\n"
    )
    cam = load(tmp_path / "kb.yaml")
    assert (cam.fps, cam.exposure_s, cam.k1) == (120.0, 0.0002, 0.01)
    (tmp_path / "eq.yaml").write_text(
        "model: equidistant\nwidth: 1280\nheight: 1024\nfov_deg: 185\n"
    )
    eq = load(tmp_path / "eq.yaml")
    assert eq.field_of_view_deg == pytest.approx(185.0)
    write_camera(eq, tmp_path / "again.yaml")
    again = load(tmp_path / "again.yaml")
    r = rays_at([10.0, 91.0], [0.0, 45.0])
    np.testing.assert_allclose(again.ray_to_pixel(r), eq.ray_to_pixel(r), atol=1e-12)
    K = np.array([[300.0, 0, 320], [0, 300, 240], [0, 0, 1]])
    write_opencv_fisheye(str(tmp_path / "cv.yaml"), K, np.zeros(4), 640, 480)
    (tmp_path / "cvcam.yaml").write_text("model: opencv_fisheye\ncalibration: cv.yaml\nfps: 60\n")
    cv = load(tmp_path / "cvcam.yaml")
    assert cv.fps == 60 and cv.fx == 300.0


@pytest.mark.parametrize(
    "text, field",
    [
        ("model: pinhole\n", "model"),
        ("model: kannala_brandt\nwidth: 10\nheight: 10\nfx: -1\nfy: 1\ncx: 0\ncy: 0\n", "fx"),
        ("model: kannala_brandt\nwidth: 10\nheight: 10\nfx: 1\nfy: 1\ncx: 0\n", "cy"),
        ("model: kannala_brandt\nwidth: 0\nheight: 10\nfx: 1\nfy: 1\ncx: 0\ncy: 0\n", "width"),
        ("model: equidistant\nwidth: 10\nheight: 10\nfps: 0\n", "fps"),
        ("model: equidistant\nwidth: 10\nheight: 10\nfps: 30\nexposure_s: 0.1\n", "exposure_s"),
        ("model: equidistant\nwidth: 10\nheight: 10\nfoo: 1\n", "foo"),
        ("model: ocam\ncalib_results: 3\n", "calib_results"),
    ],
)
def test_camera_yaml_errors_name_the_field(tmp_path, text, field):
    path = tmp_path / "camera.yaml"
    path.write_text(text)
    with pytest.raises(FormatError) as info:
        load(path)
    line = info.value.where
    # the line of the field, or of the document start when the field is missing
    assert isinstance(line, int)
    assert text.splitlines()[line - 1].startswith(field if f"{field}:" in text else "model")
    assert str(info.value).startswith(f"{path}:{line}: {field}: expected ")
