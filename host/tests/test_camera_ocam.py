"""OCamCalib (Scaramuzza) model: parsing, frame conversion, round trips, >90 degree rays, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ringdot.camera import OcamModel, load, read_calib_results
from ringdot.errors import FormatError

DATA = Path(__file__).parent / "data"
REAL = DATA / "ocam_calib_results_360sl.txt"  # ches00/360-SL-Metasurface calib_results.txt, 640x400


@pytest.fixture(scope="module")
def real() -> OcamModel:
    cam = load(REAL)
    assert isinstance(cam, OcamModel)
    return cam


def grid(cam, step=8.0):
    u, v = np.meshgrid(np.arange(0, cam.width, step), np.arange(0, cam.height, step))
    return np.stack([u.ravel(), v.ravel()], axis=1)


def test_parses_the_published_file(real):
    assert (real.width, real.height) == (640, 400)
    assert real.pol == (-1.890172e02, 0.0, 2.564080e-03, -5.912461e-06, 2.369445e-08)
    assert len(real.invpol) == 11 and real.invpol[0] == 266.128731 and real.invpol[-1] == -0.658070
    assert (real.center_row, real.center_col) == (199.772421, 320.450876)
    assert (real.c, real.d, real.e) == (1.000124, -0.000228, -0.000155)


def test_centre_pixel_looks_along_the_optical_axis(real):
    ray = real.pixel_to_ray([[320.450876, 199.772421]])[0]
    np.testing.assert_allclose(ray, [0.0, 0.0, 1.0], atol=1e-12)


def test_cam2world_by_hand(real):
    # Pixel 100 columns right of the centre: (row, col) offset (0, 100).
    #   det = c - d e = 1.000124 - (-0.000228)(-0.000155) = 1.00012396466
    #   x' = (0 - d*100)/det = 0.0227971740,  y' = (c*100)/det = 100.0000035
    #   r = 100.0000061
    #   z' = -189.0172 + 2.56408e-3 r^2 - 5.912461e-6 r^3 + 2.369445e-8 r^4 = -166.91941
    #   ours = (y', x', -z') / |.| = (0.5139226, 0.00011716, 0.8578366)
    ray = real.pixel_to_ray([[420.450876, 199.772421]])[0]
    np.testing.assert_allclose(ray, [0.5139226, 0.00011716, 0.8578366], atol=2e-7)
    # +x toward increasing u, +y toward increasing v (row): this pixel is right of the centre
    assert ray[0] > 0 and abs(ray[1]) < 1e-3


def test_world2cam_by_hand_at_ninety_degrees(real):
    # A ray at 90 deg has elevation theta = 0 in OCamCalib's frame, so rho = invpol[0] = 266.128731.
    # Ours (1, 0, 0) = OCam (0, 1, 0): x = 0, y = rho -> row = d*rho + row0, col = rho + col0.
    # Ours (0, 1, 0) = OCam (1, 0, 0): x = rho, y = 0 -> row = c*rho + row0, col = e*rho + col0.
    uv = real.ray_to_pixel(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    np.testing.assert_allclose(uv[0], [586.579607, 199.711744], atol=1e-6)
    np.testing.assert_allclose(uv[1], [320.409626, 465.934152], atol=1e-6)


def test_round_trip_across_the_image_below_0p01_px(real):
    uv = grid(real, 4.0)
    rays = real.pixel_to_ray(uv)
    assert np.isfinite(rays).all()  # the whole sensor is inside the model
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    back = real.ray_to_pixel(rays)  # via invpol
    assert np.max(np.abs(back - uv)) < 0.01
    exact = real.ray_to_pixel_exact(rays)  # polynomial root
    assert np.max(np.abs(exact - uv)) < 1e-6


def test_real_lens_sees_beyond_ninety_degrees_with_distinct_pixels(real):
    angles = np.radians([85.0, 90.0, 91.0, 95.0, 100.0, 110.0, 120.0])
    rays = np.stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)], axis=1)
    uv = real.ray_to_pixel(rays)
    assert np.isfinite(uv).all()
    radius = uv[:, 0] - real.center_col
    assert np.all(np.diff(radius) > 1.0)  # distinct and monotonic
    np.testing.assert_allclose(real.pixel_to_ray(uv), rays, atol=1e-4)


def _write_185_no_invpol(path: Path) -> None:
    """A synthetic 185 deg lens: pol fitted to an equidistant lens r = f*psi, no invpol section."""
    f, width, height = 300.0, 1000, 1000
    r = np.linspace(1.0, f * np.radians(92.5), 400)
    minus_z = r / np.tan(r / f)  # pol(r) = -r / tan(psi)
    s = r / r[-1]  # scaled for a well-conditioned fit
    A = np.stack([np.ones_like(s), s**2, s**3, s**4, s**5], axis=1)
    coef = np.linalg.lstsq(A, -minus_z, rcond=None)[0] / r[-1] ** np.array([0, 2, 3, 4, 5])
    pol = [coef[0], 0.0, *coef[1:]]
    path.write_text(
        "# synthetic 185 degree lens, direct polynomial only\n\n"
        f"{len(pol)} " + " ".join(f"{c:.12e}" for c in pol) + "\n\n"
        "# center\n499.5 499.5\n\n# affine\n1 0 0\n\n# size\n"
        f"{height} {width}\n"
    )


def test_185_degree_lens_without_invpol_uses_exact_root(tmp_path):
    path = tmp_path / "calib_results.txt"
    _write_185_no_invpol(path)
    cam = load(path)
    assert cam.invpol == ()
    assert cam.field_of_view_deg > 185.0
    angles = np.radians([80.0, 90.0, 90.5, 91.0, 92.0, 92.5])
    rays = np.stack([np.zeros_like(angles), np.sin(angles), np.cos(angles)], axis=1)
    uv = cam.ray_to_pixel(rays)
    assert np.isfinite(uv).all()
    rows = uv[:, 1]
    assert np.all(np.diff(rows) > 1.0)  # rays beyond 90 deg land on distinct, farther pixels
    np.testing.assert_allclose(uv[:, 0], 499.5, atol=1e-9)
    np.testing.assert_allclose(cam.pixel_to_ray(uv), rays, atol=1e-9)
    px = grid(cam, 25.0)
    rays = cam.pixel_to_ray(px)
    ok = np.isfinite(rays).all(axis=1)
    assert ok.mean() > 0.5
    assert np.max(np.abs(cam.ray_to_pixel(rays[ok]) - px[ok])) < 1e-6


def test_rays_outside_the_field_of_view_are_nan(real):
    behind = np.array([[0.0, 0.0, -1.0], [0.1, 0.0, -1.0]])
    assert np.isnan(real.ray_to_pixel(behind)).all()
    far = real.pixel_to_ray([[5000.0, 200.0]])
    assert np.isnan(far).all()


def test_camera_yaml_referencing_calib_results(tmp_path):
    (tmp_path / "calib_results.txt").write_text(REAL.read_text())
    (tmp_path / "camera.yaml").write_text(
        "model: ocam\ncalib_results: calib_results.txt\nfps: 60\nexposure_s: 0.0005\n"
    )
    cam = load(tmp_path / "camera.yaml")
    assert cam.fps == 60 and cam.exposure_s == 0.0005 and cam.width == 640
    (tmp_path / "bad.yaml").write_text(
        "model: ocam\ncalib_results: calib_results.txt\nwidth: 641\n"
    )
    with pytest.raises(FormatError, match="width"):
        load(tmp_path / "bad.yaml")


def test_inline_ocam_in_camera_yaml_matches_the_file(tmp_path, real):
    from ringdot.formats.camera import write_camera

    write_camera(real, tmp_path / "camera.yaml")
    again = load(tmp_path / "camera.yaml")
    uv = grid(real, 40.0)
    np.testing.assert_allclose(again.pixel_to_ray(uv), real.pixel_to_ray(uv), atol=1e-15)


@pytest.mark.parametrize(
    "text, where, what",
    [
        ("", "end", "number of direct"),
        ("5 -1 0 x 0 0\n", 1, "pol coefficient 2"),
        ("2 -100 0\n11 1 2\n", "end", "invpol coefficient 2"),
        ("2 -100 0\n1 200\n10 10\n1 0 0\n400\n", "end", "image width"),
        ("2 -100 0\n1 200\n10 10\n1 0 0\n400 640\n7\n", 6, "nothing after"),
        ("2 100 0\n1 200\n10 10\n1 0 0\n400 640\n", 1, "negative constant"),
        ("2 -100 0\n1 200\n10 10\n1 0 0\n400.5 640\n", 5, "height as a positive integer"),
        ("2.5 -100 0\n", 1, "integer"),
    ],
)
def test_format_errors_name_line_and_expectation(tmp_path, text, where, what):
    path = tmp_path / "calib_results.txt"
    path.write_text(text)
    with pytest.raises(FormatError, match=what) as info:
        read_calib_results(str(path))
    assert info.value.where == where
    assert str(path) in str(info.value)
