"""IMU CSV (formats/imu.py): the three layouts round-trip, bad files fail with file:line, and
camera.yaml's imu_rotation is read and checked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ringdot.camera import load as load_camera
from ringdot.errors import FormatError
from ringdot.formats.imu import ImuSamples, read_imu, read_imu_rotation, write_imu


def test_layouts_round_trip(tmp_path):
    t = np.array([0.0, 0.005, 0.01])
    acc = np.array([[0.1, 0.0, 9.8], [0.0, 0.2, 9.81], [0.0, 0.0, 9.79]])
    gyro = np.array([[0.0, 0.01, 0.0], [0.0, 0.0, 0.02], [0.001, 0.0, 0.0]])
    tilt = np.array([[0.01, -0.02], [0.0, 0.0], [0.02, 0.01]])
    for samples, header in (
        (ImuSamples(t=t, accel=acc), "t,ax,ay,az"),
        (ImuSamples(t=t, accel=acc, gyro=gyro), "t,ax,ay,az,gx,gy,gz"),
        (ImuSamples(t=t, tilt=tilt), "t,tilt_x,tilt_y"),
    ):
        path = tmp_path / "imu.csv"
        write_imu(samples, path)
        assert path.read_text().splitlines()[0] == header
        back = read_imu(path)
        assert back.columns == samples.columns
        np.testing.assert_allclose(back.table(), samples.table(), rtol=1e-8)


def test_comments_blank_lines_and_spaces_are_accepted(tmp_path):
    path = tmp_path / "imu.csv"
    path.write_text("# from the logger\n\n t , ax, ay , az\n0, 0, 0, 9.81\n\n0.01,0,0.1,9.8\n")
    s = read_imu(path)
    assert s.t.tolist() == [0.0, 0.01] and s.gyro is None


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("", None, "a header line"),
        ("t,ax,ay\n0,0,1\n", 1, "expected the header"),
        ("t,ax,ay,az\n", None, "at least one sample"),
        ("t,ax,ay,az\n0,0,0\n", 2, "expected 4 comma-separated values"),
        ("t,ax,ay,az\n0,0,0,nan\n", 2, "az: expected a finite number"),
        ("t,ax,ay,az\n0,0,0,x\n", 2, "az: expected a finite number"),
        ("t,ax,ay,az\n0,0,0,9.8\n0,0,0,9.8\n", 3, "t: expected more than"),
        ("t,ax,ay,az\n0,0,0,0\n", 2, "non-zero specific force"),
        ("t,tilt_x,tilt_y\n0,0,inf\n", 2, "tilt_y: expected a finite number"),
    ],
)
def test_bad_files_fail_with_file_and_line(tmp_path, text, line, message):
    path = tmp_path / "imu.csv"
    path.write_text(text)
    with pytest.raises(FormatError) as exc:
        read_imu(path)
    assert message in str(exc.value)
    if line is not None:
        assert f"{path}:{line}:" in str(exc.value)


def test_binary_and_non_utf8_files_are_refused(tmp_path):
    path = tmp_path / "imu.csv"
    path.write_bytes(b"t,ax,ay,az\n0,0,0,9.8\x00\n")
    with pytest.raises(FormatError, match="NUL"):
        read_imu(path)
    path.write_bytes(b"t,ax,ay,az\n0,0,0,\xff\n")
    with pytest.raises(FormatError, match="UTF-8"):
        read_imu(path)


CAMERA = "model: equidistant\nwidth: 640\nheight: 480\nfov_deg: 185\n"


def test_imu_rotation_in_camera_yaml(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text(CAMERA)
    assert read_imu_rotation(path) is None
    path.write_text(CAMERA + "imu_rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]]\n")
    rot = read_imu_rotation(path)
    np.testing.assert_allclose(rot, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert load_camera(path).width == 640  # the camera loader accepts the key


@pytest.mark.parametrize(
    "value, message",
    [
        ("[[1, 0, 0], [0, 1, 0]]", "3 rows of 3 finite numbers"),
        ("[[1, 0, 0], [0, 1, 0], [0, 0, .nan]]", "3 rows of 3 finite numbers"),
        ("[[2, 0, 0], [0, 1, 0], [0, 0, 1]]", "a rotation"),
        ("[[1, 0, 0], [0, 1, 0], [0, 0, -1]]", "a rotation"),
    ],
)
def test_bad_imu_rotation(tmp_path, value, message):
    path = tmp_path / "camera.yaml"
    path.write_text(CAMERA + f"imu_rotation: {value}\n")
    with pytest.raises(FormatError) as exc:
        read_imu_rotation(path)
    assert f"{path}:5: imu_rotation: expected" in str(exc.value) and message in str(exc.value)


def test_samples_check_their_shapes():
    with pytest.raises(ValueError):
        ImuSamples(t=np.zeros(2), accel=np.zeros((3, 3)))
    with pytest.raises(ValueError):
        ImuSamples(t=np.array([0.0, 0.0]), tilt=np.zeros((2, 2)))
    with pytest.raises(ValueError):
        ImuSamples(t=np.zeros(1))
    assert math.isclose(ImuSamples(t=np.zeros(1), tilt=np.zeros((1, 2))).t[0], 0.0)
