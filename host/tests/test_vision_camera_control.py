"""Live-camera settings (ringdot.vision.camera_control) through ``--camera N``, on a fake
``cv2.VideoCapture`` (no camera is attached here): camera.yaml's width, height, fps, exposure and
gain are set with auto-exposure off and colour conversion off, read back, and every setting the
device ignores or changes is reported in one warning line; frames are read in their own thread."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from ringdot.camera import equidistant
from ringdot.vision import sources
from ringdot.vision.camera_control import apply_settings, requested_settings
from ringdot.vision.sources import open_source


class FakeCapture:
    """A V4L2 device: stores what is set, except the properties in ``ignore`` (kept at the
    device's value) and ``clamp`` (name -> the value the device chooses instead)."""

    DEVICE = {
        cv2.CAP_PROP_FRAME_WIDTH: 640.0,
        cv2.CAP_PROP_FRAME_HEIGHT: 480.0,
        cv2.CAP_PROP_FPS: 30.0,
        cv2.CAP_PROP_EXPOSURE: 156.0,
        cv2.CAP_PROP_GAIN: 16.0,
        cv2.CAP_PROP_AUTO_EXPOSURE: 3.0,
        cv2.CAP_PROP_CONVERT_RGB: 1.0,
        cv2.CAP_PROP_FOURCC: float(cv2.VideoWriter_fourcc(*"YUYV")),
        cv2.CAP_PROP_POS_MSEC: 0.0,
        cv2.CAP_PROP_POS_FRAMES: 0.0,
    }
    ignore: set[int] = set()
    clamp: dict[int, float] = {}
    frames = 5

    def __init__(self, index, *args) -> None:
        self.props = dict(self.DEVICE)
        self.sets: list[tuple[int, float]] = []
        self.read_count = 0

    def isOpened(self) -> bool:  # noqa: N802 - OpenCV's name
        return True

    def set(self, prop: int, value: float) -> bool:
        self.sets.append((prop, float(value)))
        if prop in self.ignore:
            return False
        self.props[prop] = self.clamp.get(prop, float(value))
        return True

    def get(self, prop: int) -> float:
        return self.props.get(prop, -1.0)

    def read(self):
        if self.read_count >= self.frames:
            return False, None
        self.read_count += 1
        self.props[cv2.CAP_PROP_POS_FRAMES] = float(self.read_count)
        self.props[cv2.CAP_PROP_POS_MSEC] = 1000.0 * self.read_count / 60.0
        h, w = int(self.props[cv2.CAP_PROP_FRAME_HEIGHT]), int(self.props[cv2.CAP_PROP_FRAME_WIDTH])
        yuyv = np.zeros((h, w, 2), np.uint8)  # luma + chroma, as V4L2 gives YUYV unconverted
        yuyv[..., 0] = self.read_count
        yuyv[..., 1] = 128
        return True, yuyv

    def release(self) -> None:
        pass


CAMERA = equidistant(1280, 1024, 185.0, fps=60.0, exposure_s=100e-6)


@pytest.fixture
def fake(monkeypatch):
    made: list[FakeCapture] = []

    class Capture(FakeCapture):
        def __init__(self, *a) -> None:
            super().__init__(*a)
            made.append(self)

    monkeypatch.setattr(sources.cv2, "VideoCapture", Capture)
    Capture.ignore, Capture.clamp = set(), {}
    return Capture, made


def test_camera_yaml_settings_are_applied_and_read_back(fake, capsys) -> None:
    cls, made = fake
    cam = replace(CAMERA, gain=4.0)
    src = open_source(camera=0, camera_model=cam)
    cap = made[0]
    assert cap.props[cv2.CAP_PROP_AUTO_EXPOSURE] == 1.0  # manual, before the exposure is set
    assert [p for p, _ in cap.sets].index(cv2.CAP_PROP_AUTO_EXPOSURE) < [
        p for p, _ in cap.sets
    ].index(cv2.CAP_PROP_EXPOSURE)
    assert cap.props[cv2.CAP_PROP_EXPOSURE] == pytest.approx(1.0)  # 100 µs in V4L2 units
    assert cap.props[cv2.CAP_PROP_CONVERT_RGB] == 0.0
    assert cap.props[cv2.CAP_PROP_GAIN] == 4.0
    assert all(r.applied for r in src.settings_report)
    assert {r.name for r in src.settings_report} == {
        "width",
        "height",
        "fps",
        "exposure_s",
        "gain",
        "auto_exposure",
        "convert_rgb",
    }
    assert capsys.readouterr().err == ""
    frames = list(src)  # read in the capture thread, luma plane of the YUYV frames
    assert [f.image.shape for f in frames] == [(1024, 1280)] * 5
    assert [int(f.image[0, 0]) for f in frames] == [1, 2, 3, 4, 5]
    assert [f.index for f in frames] == [0, 1, 2, 3, 4]
    assert np.allclose(np.diff([f.t for f in frames]), 1 / 60)
    src.close()


@pytest.mark.parametrize(
    "prop, name",
    [
        (cv2.CAP_PROP_EXPOSURE, "exposure_s"),
        (cv2.CAP_PROP_GAIN, "gain"),
        (cv2.CAP_PROP_FPS, "fps"),
        (cv2.CAP_PROP_FRAME_WIDTH, "width"),
        (cv2.CAP_PROP_FRAME_HEIGHT, "height"),
        (cv2.CAP_PROP_AUTO_EXPOSURE, "auto_exposure"),
        (cv2.CAP_PROP_CONVERT_RGB, "convert_rgb"),
    ],
)
def test_each_ignored_setting_is_reported(fake, capsys, prop, name) -> None:
    cls, _ = fake
    cls.ignore = {prop}
    cam = replace(CAMERA, gain=4.0)
    src = open_source(camera=2, camera_model=cam)
    bad = [r for r in src.settings_report if not r.applied]
    assert [r.name for r in bad] == [name]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"ringdot: warning: camera 2: {name} ")
    assert "the device reports" in err[0] and "ignored or changed" in err[0]
    src.close()


def test_a_changed_value_is_reported_with_what_the_device_chose(fake, capsys) -> None:
    cls, _ = fake
    cls.clamp = {cv2.CAP_PROP_FPS: 50.0, cv2.CAP_PROP_EXPOSURE: 3.0}  # 300 µs
    src = open_source(camera=0, camera_model=CAMERA)
    bad = {r.name: r.got for r in src.settings_report if not r.applied}
    assert bad == {"fps": 50.0, "exposure_s": pytest.approx(300e-6)}
    err = capsys.readouterr().err
    assert "fps 60 asked, the device reports 50" in err
    assert "exposure_s 0.0001 asked, the device reports 0.0003" in err
    src.close()


def test_requested_settings_come_from_camera_yaml(tmp_path) -> None:
    from ringdot.camera import load

    p = tmp_path / "camera.yaml"
    p.write_text(
        "model: equidistant\nwidth: 640\nheight: 480\nfps: 25\nexposure_s: 0.0002\ngain: 8\n"
    )
    assert requested_settings(load(p)) == {
        "width": 640.0,
        "height": 480.0,
        "fps": 25.0,
        "exposure_s": 0.0002,
        "gain": 8.0,
    }
    assert "gain" not in requested_settings(CAMERA)


def test_exposure_is_rounded_to_the_v4l2_unit_without_a_warning() -> None:
    cap = FakeCapture(0)
    cap.clamp = {cv2.CAP_PROP_EXPOSURE: 1.0}  # 120 µs asked, the device takes 100 µs
    reports = apply_settings(cap, {"exposure_s": 120e-6})
    assert next(r for r in reports if r.name == "exposure_s").applied
