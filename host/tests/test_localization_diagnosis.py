"""``no_pose_reason``: the first failed check of the chain, in pipeline order."""

from __future__ import annotations

from ringdot.localization.diagnosis import RunEvidence, no_pose_reason


def _reason(evidence: RunEvidence, identified: int = 3) -> str:
    return no_pose_reason(evidence, (640, 480), 40.0, identified, 3, 29.97, 30.0)


def test_the_checks_in_pipeline_order():
    seen = RunEvidence(image_size=(640, 480), peak_level=200, frames_with_blobs=50, most_named=5)
    assert _reason(seen).startswith("no consistent pose: ")
    few = RunEvidence(image_size=(640, 480), peak_level=200, frames_with_blobs=50, most_named=2)
    assert _reason(few) == "too few beacons: at most 2 named in one frame, 3 needed (--min-beacons)"
    no_ids = _reason(few, identified=0)
    assert no_ids.startswith("no IDs: blobs in 50 frames") and "29.97 frames/s" in no_ids
    dark = RunEvidence(image_size=(640, 480), peak_level=12, frames_with_blobs=0)
    assert _reason(dark, identified=0).startswith(
        "no blobs: no pixel brighter than the binarisation level Q = 40 in any frame "
        "(the brightest was 12)"
    )
    other = RunEvidence(image_size=(1280, 960), peak_level=12, frames_with_blobs=0)
    assert _reason(other, identified=0).startswith(
        "model/image size mismatch: the frames are 1280x960 pixels, the camera model is for 640x480"
    )
