"""FFmpeg's and OpenCV's own log output off.

Both libraries print from C straight to stderr (``[matroska @ 0x...] File ended prematurely``,
``[WARN:0@0.1] global cap.cpp ...``), which would break the rule that a failing command prints one
line; ringdot reports what matters itself (a source that cannot be opened, a video that stops
early). Both read their level from the environment when they start, so :func:`quiet_video_logs`
must run before OpenCV first opens a video: ``ringdot.cli.main`` calls it before any command, and
:mod:`ringdot.vision.sources` when it is imported (for library use). A level the user set wins.
"""

from __future__ import annotations

import os

QUIET_VIDEO_LOGS = {
    "OPENCV_FFMPEG_LOGLEVEL": "-8",
    "OPENCV_LOG_LEVEL": "SILENT",
}  # -8: AV_LOG_QUIET


def quiet_video_logs() -> None:
    for key, value in QUIET_VIDEO_LOGS.items():
        os.environ.setdefault(key, value)
