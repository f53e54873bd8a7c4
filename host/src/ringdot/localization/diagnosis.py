"""Why a run located no frame: the first check of the chain that failed, in one sentence.

The checks follow the pipeline: the frames must have the camera model's size (a model calibrated
at another resolution maps every pixel to a wrong ray); some pixels must pass the binarisation
level Q (else no blob is ever found); some track must decode to a site ID; some frame must name
at least ``min_beacons`` beacons at once; and then RBL must find a consistent pose.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RunEvidence:
    """What a run saw, gathered frame by frame (:class:`~ringdot.localization.run.RunSummary`)."""

    image_size: tuple[int, int] | None = None
    """(width, height) of the first frame."""
    peak_level: float = 0.0
    """Brightest pixel of any frame (LSB)."""
    frames_with_blobs: int = 0
    most_named: int = 0
    """Most beacons named in one frame."""


def no_pose_reason(
    evidence: RunEvidence,
    camera_size: tuple[int, int],
    threshold: float,
    identified: int,
    min_beacons: int,
    fps: float | None,
    fps_nominal: float,
) -> str:
    """The failed check, for a run with frames but no pose."""
    size = evidence.image_size
    if size is not None and size != camera_size:
        return (
            f"model/image size mismatch: the frames are {size[0]}x{size[1]} pixels, the camera "
            f"model is for {camera_size[0]}x{camera_size[1]} (use the model calibrated for this "
            "camera and resolution)"
        )
    if evidence.frames_with_blobs == 0:
        return (
            f"no blobs: no pixel brighter than the binarisation level Q = {threshold:g} in any "
            f"frame (the brightest was {evidence.peak_level:g}); check the exposure, or lower "
            "--threshold"
        )
    if identified == 0:
        rate = "" if fps is None else f"; the video runs at {fps:g} frames/s"
        return (
            f"no IDs: blobs in {evidence.frames_with_blobs} frames, but no beacon ID of the site "
            f"was decoded (check the site's protocol: coding, bits, fps_nominal = "
            f"{fps_nominal:g}{rate}; and that the beacons transmit the site's IDs)"
        )
    if evidence.most_named < min_beacons:
        return (
            f"too few beacons: at most {evidence.most_named} named in one frame, "
            f"{min_beacons} needed (--min-beacons)"
        )
    return (
        "no consistent pose: enough beacons were named, but RBL rejected every solution "
        "(check the beacon positions in the site file and the camera model)"
    )
