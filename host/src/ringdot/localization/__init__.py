"""Frames -> poses: the localisation pipeline of ``ringdot run`` (and of the demo).

- :mod:`.localizer`: :class:`Localizer` (detector, tracker, identifier, naming, rays, the
  positioner: RBL or another method then the full-attitude pose, pose filter),
  :class:`LocalizerConfig`, :class:`FrameResult`, :data:`RUN_FILTER`;
- :mod:`.gravity`: :class:`GravityEstimator`, gravity per frame from IMU samples (``--imu``);
- :mod:`.naming`: beacon IDs on tracks: decoded IDs and the back-projection rule;
- :mod:`.run`: :func:`run_video` over a frame source, returning a :class:`RunSummary`;
- :mod:`.sinks`: the :class:`PoseSink` and :class:`ImageSink` protocols and the atomic poses /
  bearings / detections file sinks;
- live sinks, one module each: :mod:`.stream` (poses JSONL streamed to stdout or a growing file),
  :mod:`.mqtt_sink` (poses to an MQTT broker), :mod:`.mcap_sink` (an MCAP recording with the
  Foxglove schemas of :mod:`.foxglove`), :mod:`.annotate_sink` (annotated video);
- :mod:`.evaluation`: pose errors and identification against ground truth;
- :mod:`.plot`: the map of a run (matplotlib imported when drawing).

Nothing here imports the simulator (:mod:`ringdot.sim`) or the demo.
"""

from ringdot.localization.evaluation import (
    IdentificationTally,
    error_stats,
    identification,
    pose_errors,
    truth_table,
)
from ringdot.localization.gravity import GravityEstimator
from ringdot.localization.localizer import RUN_FILTER, FrameResult, Localizer, LocalizerConfig
from ringdot.localization.plot import MapPlotSink, plot_map
from ringdot.localization.run import RunSummary, run_video
from ringdot.localization.sinks import (
    DetectionsFileSink,
    ImageSink,
    JsonlFileSink,
    PoseSink,
    ResultList,
    bearings_file,
    open_sinks,
    poses_file,
)

__all__ = [
    "RUN_FILTER",
    "GravityEstimator",
    "DetectionsFileSink",
    "FrameResult",
    "IdentificationTally",
    "ImageSink",
    "JsonlFileSink",
    "Localizer",
    "LocalizerConfig",
    "MapPlotSink",
    "PoseSink",
    "ResultList",
    "RunSummary",
    "bearings_file",
    "error_stats",
    "identification",
    "open_sinks",
    "plot_map",
    "pose_errors",
    "poses_file",
    "run_video",
    "truth_table",
]
