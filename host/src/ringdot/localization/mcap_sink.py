"""``ringdot run --mcap run.mcap``: a recording that opens in Foxglove (and any MCAP reader).

Channels (JSON encoding; schemas in :mod:`.foxglove`, plus ringdot's own records):

======================  ========================  ================================================
topic                   schema                    content, per frame
======================  ========================  ================================================
``/camera/pose``        foxglove.PoseInFrame      camera pose in ``world`` (frames with a fix)
``/tf``                 foxglove.FrameTransform   ``world`` -> ``camera`` (frames with a fix)
``/beacons``            foxglove.SceneUpdate      site beacons coloured by this frame's RBL
                                                  (inlier/outlier/unseen), lines camera->inliers
``/camera/annotated``   foxglove.CompressedImage  the frame with its tracks drawn, JPEG
                                                  (only with ``images=True``)
``/ringdot/pose``       ringdot.Pose              the poses JSONL record (docs/formats.md)
``/ringdot/bearings``   ringdot.Bearings          the bearings JSONL record: the observations
======================  ========================  ================================================

Message times are the frame times (s -> ns). The file is written to a temporary file beside the
destination and renamed on :meth:`McapSink.close` (chunked, zstd, with a summary and index).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

import numpy as np

from ringdot.fileio import commit, discard, temp_beside
from ringdot.jsonable import jsonable
from ringdot.localization import foxglove
from ringdot.localization.localizer import FrameResult
from ringdot.site import Site

PROFILE = ""  # no ROS profile: plain JSON channels
_RINGDOT_POSE = {
    "title": "ringdot.Pose",
    "type": "object",
    "description": "One poses JSONL record (docs/formats.md, poses JSONL)",
}
_RINGDOT_BEARINGS = {
    "title": "ringdot.Bearings",
    "type": "object",
    "description": "One bearings JSONL record (docs/formats.md, bearings JSONL)",
}


def _json(message: Any) -> bytes:
    return json.dumps(jsonable(message), separators=(",", ":"), allow_nan=False).encode()


class McapSink:
    """An :class:`~ringdot.localization.sinks.ImageSink` writing one MCAP file per run."""

    def __init__(
        self,
        path: str | Path,
        site: Site,
        *,
        images: bool = False,
        jpeg_quality: int = 80,
        camera_z: float = 0.0,
    ) -> None:
        from mcap.writer import Writer

        self.path = Path(path)
        self.site = site
        self.images = images
        self.jpeg_quality = int(jpeg_quality)
        self.camera_z = camera_z
        self.messages = 0
        self._tmp: Path | None = temp_beside(self.path, ".mcap")
        self._fh: IO[bytes] = open(self._tmp, "wb")
        self._writer = Writer(self._fh)
        self._writer.start(profile=PROFILE, library="ringdot")
        self._channels: dict[str, int] = {}
        schemas = dict(foxglove.SCHEMAS)
        schemas["ringdot.Pose"] = _RINGDOT_POSE
        schemas["ringdot.Bearings"] = _RINGDOT_BEARINGS
        ids = {
            name: self._writer.register_schema(name, "jsonschema", _json(body))
            for name, body in schemas.items()
        }
        for topic, schema in (
            ("/camera/pose", "foxglove.PoseInFrame"),
            ("/tf", "foxglove.FrameTransform"),
            ("/beacons", "foxglove.SceneUpdate"),
            ("/ringdot/pose", "ringdot.Pose"),
            ("/ringdot/bearings", "ringdot.Bearings"),
        ) + ((("/camera/annotated", "foxglove.CompressedImage"),) if images else ()):
            self._channels[topic] = self._writer.register_channel(topic, "json", ids[schema])

    def _add(self, topic: str, t: float, message: Any) -> None:
        ns = max(0, int(round(t * 1e9)))
        self._writer.add_message(self._channels[topic], ns, _json(message), ns)
        self.messages += 1

    def write(self, result: FrameResult) -> None:
        pose = foxglove.camera_pose(result, self.camera_z)
        if pose is not None:
            self._add("/camera/pose", result.t, foxglove.pose_in_frame(result, pose))
            self._add("/tf", result.t, foxglove.frame_transform(result, pose))
        self._add("/beacons", result.t, foxglove.beacon_scene(self.site, result, pose))
        self._add("/ringdot/pose", result.t, result.record())
        self._add("/ringdot/bearings", result.t, result.bearings_record())

    def write_image(self, result: FrameResult, image: np.ndarray) -> None:
        self.write(result)
        if not self.images:
            return
        import cv2

        from ringdot.vision.annotate import draw_annotations

        ok, jpeg = cv2.imencode(
            ".jpg",
            draw_annotations(image, result.detections),
            [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality],
        )
        if ok:
            self._add(
                "/camera/annotated", result.t, foxglove.compressed_image(result.t, jpeg.tobytes())
            )

    def close(self) -> None:
        if self._tmp is None:
            return
        tmp, self._tmp = self._tmp, None
        try:
            self._writer.finish()
            self._fh.close()
            commit(tmp, self.path)
        except BaseException:
            self._fh.close()
            discard(tmp)
            raise

    def abort(self) -> None:
        if self._tmp is None:
            return
        self._fh.close()
        discard(self._tmp)
        self._tmp = None
