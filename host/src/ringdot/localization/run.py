"""A whole run: frames from a source -> :class:`Localizer` -> sinks, and a :class:`RunSummary`.

::

    summary = run_video(open_source(video="v.mkv"), site, camera, sinks=[poses_file("p.jsonl")])

Every frame's result goes to the sinks as soon as it is computed (:mod:`.sinks`), so the run itself
keeps nothing but counts; a caller that wants the results passes a
:class:`~ringdot.localization.sinks.ResultList`. Sinks that are
:class:`~ringdot.localization.sinks.ImageSink` s also get the frame's image. A run in which no frame
got a pose says why in :attr:`RunSummary.no_pose_reason` (:mod:`.diagnosis`).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringdot.analysis.spb_drift import SpbDriftMonitor
from ringdot.camera.model import CameraModel
from ringdot.errors import RingdotError
from ringdot.localization.diagnosis import RunEvidence, no_pose_reason
from ringdot.localization.evaluation import (
    IdentificationTally,
    TruthFrame,
    TruthPoses,
    error_stats,
    pose_errors,
)
from ringdot.localization.gravity import GravityEstimator
from ringdot.localization.localizer import FrameResult, Localizer, LocalizerConfig
from ringdot.localization.sinks import ImageSink, PoseSink
from ringdot.localization.spb_drift import drift_monitor
from ringdot.progress import bar
from ringdot.site import Site
from ringdot.vision.sources import Frame


@dataclass
class RunSummary:
    """What a run did: counts, identified beacons, timings and, given ground truth, its errors."""

    frames: int
    frames_located: int
    """Frames with a valid output pose."""
    method: str
    beacons: int
    identified_ids: list[int]
    """Beacon IDs the identifier confirmed during the run."""
    dropped_frames: int
    observations: int
    """Named beacons handed to the position solver, summed over the frames."""
    outliers_rejected: int
    """Of those, rejected by single-frame RBL as outliers."""
    backprojected_observations: int
    """Observations named by back-projection rather than by a decoded ID."""
    first_fix_s: float | None
    seconds: float
    """Wall-clock time of the whole run (reading frames, localising, sinks)."""
    localize_seconds: float
    """Of which in :meth:`Localizer.process`."""
    interrupted: bool = False
    """Stopped by Ctrl-C (``keep_on_interrupt``); the counts cover the frames before it."""
    identifier_events: dict[str, Any] = field(default_factory=dict)
    errors: dict[str, Any] | None = None
    """:func:`~ringdot.localization.evaluation.error_stats` against the ground-truth poses."""
    identification: dict[str, Any] | None = None
    """:class:`~ringdot.localization.evaluation.IdentificationTally` against truth beacon views."""
    no_pose_reason: str | None = None
    """When no frame got a pose: the check that failed (:mod:`.diagnosis`)."""
    spb: dict[str, Any] | None = None
    """The SPB drift monitor's summary (:mod:`.spb_drift`): per RUPSOOK beacon its measured SPB,
    trend and band status, and the warnings."""

    @property
    def identified(self) -> int:
        return len(self.identified_ids)

    @property
    def wrong_ids(self) -> int | None:
        """Tracks that showed an ID not their own (None without truth beacon views)."""
        return None if self.identification is None else int(self.identification["wrong_ids"])

    @property
    def fps(self) -> float | None:
        return self.frames / self.seconds if self.seconds > 0 else None

    def to_json(self) -> dict[str, Any]:
        """The summary of ``ringdot run --json``."""
        out: dict[str, Any] = {
            "frames": self.frames,
            "poses": self.frames_located,
            "method": self.method,
            "beacons": self.beacons,
            "identified": self.identified,
            "identified_ids": list(self.identified_ids),
            "dropped_frames": self.dropped_frames,
            "observations": self.observations,
            "outliers_rejected": self.outliers_rejected,
            "backprojected_observations": self.backprojected_observations,
            "first_fix_s": self.first_fix_s,
            "fps": self.fps,
            "interrupted": self.interrupted,
        }
        if self.errors is not None:
            out.update(self.errors)  # "poses" becomes the poses matched to a truth frame
        if self.no_pose_reason is not None:
            out["no_pose_reason"] = self.no_pose_reason
        if self.identification is not None:
            out["wrong_ids"] = self.wrong_ids
            out["wrong_id_frames"] = self.identification["wrong_id_frames"]
        if self.spb is not None:
            out["spb"] = self.spb
        return out


class _Tally:
    """Running counts of a run (what :class:`RunSummary` reports)."""

    def __init__(
        self,
        truth: TruthPoses | None,
        truth_frames: Mapping[int, TruthFrame] | None,
        beacon_ids: Sequence[int],
        camera_size: tuple[int, int],
    ) -> None:
        self.frames = 0
        self.located = 0
        self.method: str | None = None
        self.observations = 0
        self.rejected = 0
        self.backprojected = 0
        self.first_fix: float | None = None
        self.truth = truth
        self.e2d: list[float] = []
        self.eh: list[float] = []
        self.truth_frames = truth_frames
        self.ident = IdentificationTally(beacon_ids) if truth_frames is not None else None
        self.evidence = RunEvidence()
        self.camera_size = camera_size
        self.spb: SpbDriftMonitor | None = None

    def look(self, image: np.ndarray, res: FrameResult) -> None:
        """What :func:`no_pose_reason` needs, while no frame has been located."""
        ev = self.evidence
        if ev.image_size is None:
            ev.image_size = (int(image.shape[1]), int(image.shape[0]))
            if ev.image_size != self.camera_size:
                sys.stderr.write(
                    f"ringdot: warning: the frames are {ev.image_size[0]}x{ev.image_size[1]} "
                    f"pixels, the camera model is for {self.camera_size[0]}x{self.camera_size[1]}\n"
                )
        if self.located:
            return
        ev.peak_level = max(ev.peak_level, float(image.max()))
        if any(r.visible for r in res.detections.tracks):
            ev.frames_with_blobs += 1
        ev.most_named = max(ev.most_named, len(res.ids))

    def add(self, res: FrameResult) -> None:
        self.frames += 1
        if self.spb is not None:
            self.spb.add_frame(
                res.t,
                ((r.id, r.spb) for r in res.detections.tracks if r.id is not None and r.spb),
            )
        self.observations += len(res.ids)
        self.backprojected += len(res.backprojected)
        if res.raw.valid:
            self.rejected += len(res.raw.outliers)
        if res.pose.method and self.method is None:
            self.method = res.pose.method
        rec = res.record()
        if rec.get("x") is not None:
            self.located += 1
            if self.first_fix is None:
                self.first_fix = res.t
        if self.truth is not None:
            _, e2d, eh = pose_errors([rec], self.truth)
            self.e2d.extend(e2d.tolist())
            self.eh.extend(eh.tolist())
        if self.ident is not None and self.truth_frames is not None:
            tf = self.truth_frames.get(res.frame)
            if tf is not None:
                self.ident.add(res, tf)


def run_video(
    source: Iterable[Frame],
    site: Site,
    camera: CameraModel,
    config: LocalizerConfig | None = None,
    *,
    sinks: Sequence[PoseSink] = (),
    truth: TruthPoses | None = None,
    truth_frames: Mapping[int, TruthFrame] | None = None,
    max_frames: int | None = None,
    imu: GravityEstimator | None = None,
    keep_on_interrupt: bool = False,
    name: str = "source",
    progress: str | None = "decode + locate",
) -> RunSummary:
    """Localise every frame of ``source`` (a :class:`~ringdot.vision.sources.FrameSource` or any
    iterable of :class:`~ringdot.vision.sources.Frame`), hand each result to ``sinks``.

    ``truth`` (frame -> true x, y, heading) adds the pose errors to the summary, ``truth_frames``
    (frame -> beacon views) the identification check (wrong IDs). ``imu`` gives each frame its
    gravity (:mod:`ringdot.localization.gravity`). ``keep_on_interrupt``: Ctrl-C
    ends the run normally (a live camera is stopped that way) instead of raising. The source is
    closed at the end (if it has ``close``). A run without a single frame raises
    ``RingdotError("<name>: no frames could be read")`` and aborts the sinks.
    """
    localizer = Localizer(site, camera, config, imu=imu)
    image_sinks = [s for s in sinks if isinstance(s, ImageSink)]
    pose_sinks = [s for s in sinks if not isinstance(s, ImageSink)]
    tally = _Tally(truth, truth_frames, site.ids, (camera.width, camera.height))
    tally.spb = drift_monitor(site, camera)
    total = getattr(source, "length", None)
    if max_frames is not None:
        total = min(total, max_frames) if total else max_frames
    bar_ = bar(total, desc=progress, unit="frames") if progress else None
    interrupted = False
    localize_s = 0.0
    start = time.perf_counter()
    try:
        try:
            for frame in source:
                t0 = time.perf_counter()
                res = localizer.process(frame.index, frame.t, frame.image, frame.dropped_before)
                localize_s += time.perf_counter() - t0
                tally.add(res)
                tally.look(frame.image, res)
                for sink in pose_sinks:
                    sink.write(res)
                for image_sink in image_sinks:
                    image_sink.write_image(res, frame.image)
                if bar_ is not None:
                    bar_.update(1)
                if max_frames is not None and tally.frames >= max_frames:
                    break
        except KeyboardInterrupt:
            if not keep_on_interrupt:
                raise
            interrupted = True  # keep what was measured
        finally:
            if bar_ is not None:
                bar_.close()
            close = getattr(source, "close", None)
            if close is not None:
                close()
        if tally.frames == 0:
            raise RingdotError(f"{name}: no frames could be read")
        for sink in sinks:
            sink.close()
    except BaseException:
        for sink in sinks:
            sink.abort()
        raise
    seconds = time.perf_counter() - start
    vision = localizer.summary()
    reason = None
    if tally.located == 0:
        cfg = localizer.config
        reason = no_pose_reason(
            tally.evidence,
            (camera.width, camera.height),
            cfg.detector.threshold
            if cfg.detector.threshold is not None
            else (localizer.pipeline.detector.last_threshold or 0.0),
            len(vision["identified"]),
            cfg.min_beacons,
            getattr(source, "fps", None),
            site.protocol.fps_nominal,
        )
    return RunSummary(
        frames=tally.frames,
        frames_located=tally.located,
        method=tally.method or "rbl",
        beacons=len(site.beacons),
        identified_ids=sorted(int(i) for i in vision["identified"]),
        dropped_frames=int(vision["dropped"]),
        observations=tally.observations,
        outliers_rejected=tally.rejected,
        backprojected_observations=tally.backprojected,
        first_fix_s=tally.first_fix,
        seconds=seconds,
        localize_seconds=localize_s,
        interrupted=interrupted,
        identifier_events=dict(vision.get("events", {})),
        errors=None
        if truth is None
        else error_stats(np.array(tally.e2d), np.array(tally.eh), tally.frames),
        identification=None if tally.ident is None else tally.ident.to_json(),
        no_pose_reason=reason,
        spb=None if tally.spb is None else tally.spb.summary(),
    )
