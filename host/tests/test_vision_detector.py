"""The ROI detector equals the full-frame reference pipeline (same blobs, centroids to 1e-6 px)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from ringdot.errors import RingdotError
from ringdot.vision.detector import (
    Detector,
    DetectorConfig,
    candidate_boxes,
    full_frame_blobs,
    merge_boxes,
)


def _scene(rng: np.random.Generator, h: int, w: int, n: int, dtype=np.uint8) -> np.ndarray:
    top = 255 if dtype == np.uint8 else 4095
    img = rng.normal(0.04 * top, 0.02 * top, (h, w)).clip(0, top).astype(dtype)
    for _ in range(n):
        c = (int(rng.integers(-5, w + 5)), int(rng.integers(-5, h + 5)))
        cv2.circle(img, c, int(rng.integers(1, 15)), int(rng.integers(top // 5, top)), -1)
        if rng.random() < 0.5:  # a ring around a dot, sometimes touching neighbours
            cv2.circle(img, c, int(rng.integers(16, 26)), int(rng.integers(top // 5, top)), 3)
    return img


def assert_same_blobs(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.area == y.area
        assert x.bbox == y.bbox
        assert abs(x.u - y.u) < 1e-6 and abs(x.v - y.v) < 1e-6
        assert abs(x.u_w - y.u_w) < 1e-6 and abs(x.v_w - y.v_w) < 1e-6
        assert x.intensity_sum == y.intensity_sum
        assert x.intensity_peak == y.intensity_peak


CONFIGS = [
    DetectorConfig(),
    DetectorConfig(threshold=20, gauss_ksize=7, morph_ksize=5, dilations=2, erosions=1),
    DetectorConfig(threshold=80, gauss_ksize=0, morph_ksize=0),
    DetectorConfig(threshold=50, gauss_ksize=3, morph_ksize=3, dilations=1, erosions=2),  # open-ish
    DetectorConfig(
        threshold=30, gauss_ksize=5, gauss_sigma=2.0, morph_ksize=3, dilations=0, erosions=1
    ),
]


@pytest.mark.parametrize("cfg", CONFIGS)
def test_roi_detector_equals_full_frame_on_random_scenes(cfg: DetectorConfig) -> None:
    rng = np.random.default_rng(7)
    det = Detector(cfg)
    for _ in range(12):
        img = _scene(rng, 240, 320, int(rng.integers(0, 25)))
        ref = full_frame_blobs(img, cfg)
        assert_same_blobs(ref, det.detect(img))


def test_uint16_frames_and_edges() -> None:
    rng = np.random.default_rng(3)
    cfg = DetectorConfig(threshold=600)
    img = _scene(rng, 200, 260, 20, dtype=np.uint16)
    img[0, :] = 4000  # a lit border row touching everything at the top
    img[:, -1] = 4000
    assert_same_blobs(full_frame_blobs(img, cfg), Detector(cfg).detect(img))


def test_blob_properties_of_a_known_disc() -> None:
    img = np.zeros((100, 120), np.uint8)
    cv2.circle(img, (40, 30), 6, 200, -1)
    cfg = DetectorConfig(threshold=100, gauss_ksize=0, morph_ksize=0)
    (b,) = Detector(cfg).detect(img)
    ys, xs = np.nonzero(img)
    assert b.area == len(xs)
    assert b.u == pytest.approx(xs.mean(), abs=1e-9) and b.v == pytest.approx(ys.mean(), abs=1e-9)
    assert b.intensity_sum == 200 * len(xs) and b.intensity_peak == 200 and b.intensity_mean == 200
    assert b.bbox == (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)


def test_weighted_centroid_follows_brightness() -> None:
    img = np.zeros((50, 50), np.uint8)
    img[20, 20] = 100
    img[20, 21] = 200
    cfg = DetectorConfig(threshold=50, gauss_ksize=0, morph_ksize=0)
    (b,) = Detector(cfg).detect(img)
    assert b.u == pytest.approx(20.5)
    assert b.u_w == pytest.approx((20 * 100 + 21 * 200) / 300)


def test_cost_is_confined_to_lit_regions() -> None:
    img = np.zeros((1024, 1280), np.uint8)
    for i in range(12):
        cv2.circle(img, (80 + 100 * i, 100 + 70 * i), 8, 220, -1)
    det = Detector()
    blobs = det.detect(img)
    assert len(blobs) == 12
    processed = sum(w * h for _, _, w, h in det.last_windows)
    assert processed < 0.02 * img.size


def test_dark_frame_has_no_blobs_and_no_windows() -> None:
    det = Detector()
    assert det.detect(np.zeros((64, 64), np.uint8)) == []
    assert det.last_windows == []


def test_candidate_boxes_cover_every_bright_pixel() -> None:
    rng = np.random.default_rng(11)
    img = _scene(rng, 150, 200, 15)
    boxes = candidate_boxes(np.argwhere(img > 60)[:, ::-1])
    covered = np.zeros(img.shape, bool)
    for x0, y0, x1, y1 in boxes:
        covered[y0 : y1 + 1, x0 : x1 + 1] = True
    assert not np.any((img > 60) & ~covered)


def test_merged_boxes_do_not_touch() -> None:
    boxes = [(0, 0, 2, 2), (5, 5, 6, 6), (9, 0, 9, 0), (20, 20, 21, 21)]
    merged = merge_boxes(boxes, 1, 100, 100)
    for i, a in enumerate(merged):
        for b in merged[i + 1 :]:
            assert a[0] > b[2] + 1 or b[0] > a[2] + 1 or a[1] > b[3] + 1 or b[1] > a[3] + 1


def test_merge_is_the_fixed_point_of_pairwise_merging() -> None:
    """The sort-and-sweep merge gives the boxes a brute-force pairwise merge converges to."""
    rng = np.random.default_rng(2)
    x, y = rng.integers(0, 900, 300), rng.integers(0, 700, 300)
    boxes = [
        (a, b, a + int(rng.integers(0, 12)), b + int(rng.integers(0, 12)))
        for a, b in zip(x, y, strict=True)
    ]

    def touch(a, b) -> bool:
        return a[0] <= b[2] + 1 and b[0] <= a[2] + 1 and a[1] <= b[3] + 1 and b[1] <= a[3] + 1

    ref = [(max(0, a - 2), max(0, b - 2), min(999, c + 2), min(799, d + 2)) for a, b, c, d in boxes]
    changed = True
    while changed:
        changed = False
        for i in range(len(ref)):
            for j in range(i + 1, len(ref)):
                if touch(ref[i], ref[j]):
                    a, b = ref[i], ref.pop(j)
                    ref[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    changed = True
                    break
            if changed:
                break
    assert merge_boxes(boxes, 2, 1000, 800) == sorted(ref)


def test_noise_and_hot_pixels_take_the_full_frame_path_with_the_same_blobs() -> None:
    rng = np.random.default_rng(8)
    base = _scene(rng, 240, 320, 6)
    noisy = np.clip(base + rng.normal(0, 20, base.shape), 0, 255).astype(np.uint8)
    hot = base.copy()
    hot[rng.integers(0, 240, 400), rng.integers(0, 320, 400)] = 255
    det = Detector(DetectorConfig(threshold=60))
    for img in (noisy, hot):
        got = det.detect(img)
        assert det.last_full_frame
        ref = full_frame_blobs(img, DetectorConfig(threshold=60))
        assert [(b.u, b.v, b.area) for b in got] == [(b.u, b.v, b.area) for b in ref]
    det.detect(base)
    assert not det.last_full_frame


def test_bad_config_and_image_are_user_errors() -> None:
    with pytest.raises(RingdotError):
        DetectorConfig(gauss_ksize=4)
    with pytest.raises(RingdotError):
        Detector().detect(np.zeros((10, 10), np.float32))


def test_roi_detector_equals_full_frame_on_rendered_fisheye_frames() -> None:
    """Rendered frames: ring/dot beacons through a 185° fisheye, noise, blur, a mirror."""
    from ringdot.camera import equidistant
    from ringdot.formats.site import site_from_dict
    from ringdot.protocol import default_timing, encode
    from ringdot.protocol.trace import EdgeTrace
    from ringdot.sim.render import Renderer
    from ringdot.sim.scene import Mirror
    from ringdot.sim.trajectory import Trajectory

    ids = [1, 2, 5, 9, 12, 17, 20, 33, 40, 47, 51, 60]
    site = site_from_dict(
        {
            "protocol": {"coding": "rupsook", "bits": 6, "fps_nominal": 60.0},
            "geometry": {"dot_diameter": 0.08, "ring_inner": 0.14, "ring_outer": 0.26},
            "beacons": [
                {"id": i, "position": [(k % 4) * 1.5 - 2.2, (k // 4) * 1.5 - 1.5, 3.0]}
                for k, i in enumerate(ids)
            ],
        }
    )
    camera = equidistant(480, 360, 185.0, fps=60.0, exposure_s=3e-4)
    timing = default_timing("rupsook", 60.0, 6, "long")
    sources = {
        i: EdgeTrace.from_packet(encode("rupsook", i, 6, led_keys="ring_dot"), timing) for i in ids
    }
    renderer = Renderer(
        site,
        camera,
        Trajectory.static(0.2, -0.1, 0.5, 0.4, duration=0.2),
        sources,
        mirrors=[Mirror([2.8, 0.0, 0.0], [-1.0, 0.0, 0.0], reflectance=0.8)],
        gain=300.0,
        read_noise=4.0,
        black_level=10.0,
        blur_sigma=0.7,
        duration=0.1,
    )
    frames = [img for _, _, img in renderer.frames()]
    assert len(frames) >= 5
    for cfg in (DetectorConfig(), DetectorConfig(threshold=25, gauss_ksize=3, morph_ksize=5)):
        det = Detector(cfg)
        total = 0
        for img in frames:
            ref = full_frame_blobs(img, cfg)
            assert_same_blobs(ref, det.detect(img))
            total += len(ref)
        assert total >= 12 * len(frames)


def test_min_area_drops_small_components_in_both_implementations() -> None:
    rng = np.random.default_rng(21)
    img = _scene(rng, 200, 260, 25)
    img[rng.integers(0, 200, 40), rng.integers(0, 260, 40)] = 255  # isolated hot pixels
    cfg = DetectorConfig(min_area=30)
    ref = full_frame_blobs(img, cfg)
    assert all(b.area >= 30 for b in ref)
    assert len(ref) < len(full_frame_blobs(img, DetectorConfig()))
    assert_same_blobs(ref, Detector(cfg).detect(img))
