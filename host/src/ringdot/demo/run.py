"""The demo run: firmware traces -> rendered frames -> localiser -> results.

1. **Firmware**: every beacon of the scenario runs the real firmware core in the native simulator
   ``firmware/build/host/beacon-sim``, one process per beacon with its own factory configuration
   (``--set beacon_id=... coding=rupsook ...``), virtual time, ``--duration``; each writes its LED
   edge trace (SPEC §5).
2. **Render** (in process): ``ringdot.sim.render.Renderer`` integrates those traces over every
   exposure and draws the fisheye frames with noise, the glossy wall's mirror images, the racks and
   the hidden beacon; it also gives the ground truth. Optionally the frames go to a lossless video.
3. **Localise**: :func:`ringdot.localization.run_video` (decode, track, identify, bearings, RBL,
   full-attitude refinement, pose filter) on the rendered frames, the same call ``ringdot run``
   makes on real video. A scenario with an IMU (``field``) is located a second time, from the
   same decoded frames, with the simulated IMU's samples (:mod:`ringdot.sim.imu`, written to
   ``imu.csv``) as ``ringdot run --imu`` would use them.
4. **Commission** (a scenario with a known survey accuracy): the run's own observations calibrate
   the camera and adjust the survey (:mod:`ringdot.calibration`, as ``ringdot calibrate camera``
   and ``ringdot survey refine --survey-std`` do on a recorded drive), and the decoded frames are
   located again with the refined files, without and with the IMU.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ringdot.demo.scenario import Scenario
from ringdot.errors import RingdotError
from ringdot.formats.imu import ImuSamples
from ringdot.formats.trace import read_trace
from ringdot.localization import (
    FrameResult,
    Localizer,
    LocalizerConfig,
    ResultList,
    RunSummary,
    run_video,
)
from ringdot.localization.gravity import GravityEstimator
from ringdot.progress import bar
from ringdot.protocol.trace import EdgeTrace
from ringdot.sim.imu import simulate_imu
from ringdot.sim.render import FrameTruth, Renderer
from ringdot.vision.detector import DetectorConfig
from ringdot.vision.sources import Frame

REPO_ROOT = Path(__file__).resolve().parents[4]
BEACON_SIM_ENV = "RINGDOT_BEACON_SIM"
TRACE_MARGIN_S = 1.0  # traces run this much longer than the video (clock phases, ppm errors)
COMMISSION_MAX_ROUNDS = 4
COMMISSION_CONVERGED_M = 0.002  # no beacon moved more than this in the last round


def beacon_sim_path(build: bool = True) -> Path:
    """The native firmware simulator: ``$RINGDOT_BEACON_SIM`` or ``firmware/build/host/beacon-sim``
    of this checkout, built with make when missing (``build``)."""
    env = os.environ.get(BEACON_SIM_ENV)
    if env:
        path = Path(env)
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise RingdotError(f"{BEACON_SIM_ENV}={env}: not an executable file")
        return path
    path = REPO_ROOT / "firmware" / "build" / "host" / "beacon-sim"
    if not path.exists() and build and shutil.which("make") and (REPO_ROOT / "firmware").is_dir():
        subprocess.run(
            ["make", "-s", "-C", str(REPO_ROOT / "firmware"), str(path)],
            capture_output=True,
            timeout=600,
            check=False,
        )
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise RingdotError(
            f"{path}: beacon-sim is missing (build it with `make -C firmware all`, "
            f"or point {BEACON_SIM_ENV} at it)"
        )
    return path


def beacon_sim_command(
    sim: Path, scenario: Scenario, beacon_id: int, trace: Path, duration_s: float
) -> list[str]:
    """The beacon-sim command line of one beacon: its factory config, virtual time, a trace."""
    cmd = [str(sim), "--trace", str(trace), "--duration", f"{duration_s:.6f}"]
    for key, value in scenario.set_options(beacon_id).items():
        cmd += ["--set", f"{key}={value}"]
    return cmd


def firmware_traces(
    scenario: Scenario, directory: Path, duration_s: float | None = None
) -> dict[int, EdgeTrace]:
    """Run beacon-sim once per beacon (own ID and config via ``--set``) and read the traces back.

    Trace ``directory/beacon-<id>.trace``; the header's id must be the configured one.
    """
    sim = beacon_sim_path()
    directory.mkdir(parents=True, exist_ok=True)
    duration = scenario.duration + TRACE_MARGIN_S if duration_s is None else duration_s
    out: dict[int, EdgeTrace] = {}
    progress = bar(len(scenario.site.beacons), "firmware (beacon-sim)")
    try:
        for b in scenario.site.beacons:
            path = directory / f"beacon-{b.id}.trace"
            cmd = beacon_sim_command(sim, scenario, b.id, path, duration)
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
            if res.returncode != 0 or not path.exists():
                msg = (res.stderr or res.stdout).strip().splitlines()
                raise RingdotError(
                    f"{sim}: beacon {b.id} failed (exit {res.returncode})"
                    + (f": {msg[-1]}" if msg else "")
                )
            trace = read_trace(path)
            got = int(trace.header.get("id", -1))
            if got != b.id:
                raise RingdotError(f"{path}: trace header id={got}, configured {b.id}")
            out[b.id] = trace
            progress.update(1)
    finally:
        progress.close()
    return out


def demo_config(scenario: Scenario) -> LocalizerConfig:
    """Localiser settings of the demo: the stage defaults (as ``ringdot run``), except

    - binarisation level Q = 30 DN (default 40): 24 DN above the black level is still > 10 sigma
      of the blurred read noise, and it keeps the dot-only (Y) frames of the far beacons near the
      horizon above the threshold, so their tracks and decoders do not restart;
    - a fix needs 4 named beacons, so that RBL always has one to spare for outlier rejection
      (with 3 every observation is an inlier, whatever its error);
    and otherwise what ``ringdot run`` does (full-attitude poses, the run's pose filter).
    """
    return LocalizerConfig(detector=DetectorConfig(threshold=30.0), min_beacons=4)


def make_renderer(scenario: Scenario, sources: dict[int, EdgeTrace]) -> Renderer:
    """The scenario's renderer (frames and ground truth) driven by ``sources``."""
    return Renderer(
        scenario.render_site,
        scenario.render_camera,
        scenario.trajectory,
        sources,
        scenario.settings,
        mirrors=list(scenario.mirrors),
        occluders=list(scenario.occluders),
        hidden=list(scenario.hidden),
        duration=scenario.duration,
    )


class RenderedFrames:
    """The renderer's frames as a frame source, keeping what the localiser does not see: the
    ground truth of every frame, the render time, the snapshot image; optionally every frame also
    goes to a video file (``video``: a :class:`ringdot.sim.frame_writer.FrameSink`)."""

    def __init__(self, renderer: Renderer, snapshot_t: float, video=None) -> None:
        self.renderer = renderer
        self.length = len(renderer)
        self.snapshot_t = snapshot_t
        self.video = video
        self.truths: list[FrameTruth] = []
        self.seconds = 0.0
        self.snapshot: tuple[np.ndarray, int] | None = None
        """(image, position in ``truths``) of the first frame at or after ``snapshot_t``."""

    def __iter__(self):
        last_index = None
        for pos in range(self.length):
            a = time.perf_counter()
            image, truth = self.renderer.render(pos)
            self.seconds += time.perf_counter() - a
            dropped = 0 if last_index is None else max(0, truth.frame - last_index - 1)
            last_index = truth.frame
            self.truths.append(truth)
            if self.snapshot is None and truth.t >= self.snapshot_t:
                self.snapshot = (image.copy(), len(self.truths) - 1)
            if self.video is not None:
                self.video.write(image)
            yield Frame(truth.frame, truth.t, image, dropped)


@dataclass
class DemoRun:
    """What a demo run produced, for :mod:`ringdot.demo.report`."""

    scenario: Scenario
    results: list[FrameResult]
    truths: list[FrameTruth]
    summary: RunSummary
    """The localisation run's own summary (counts, identified IDs, identifier events)."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds per stage: ``firmware``, ``render``, ``localize``."""
    snapshot: tuple[np.ndarray, FrameResult, FrameTruth] | None = None
    """(image, result, truth) of the frame chosen for the annotated PNG."""
    video: Path | None = None
    imu: DemoVariant | None = None
    """The same frames localised with the simulated IMU, when the scenario has one."""
    commissioned: Commissioning | None = None
    """The same frames with the camera and site refined from the drive (``survey_std`` set)."""


@dataclass
class DemoVariant:
    """A second localisation of the same decoded frames (the run with the IMU)."""

    name: str
    results: list[FrameResult]
    method: str
    seconds: float
    samples: ImuSamples | None = None


def relocate_with_imu(
    scenario: Scenario, config: LocalizerConfig | None, decoded: list[FrameResult]
) -> DemoVariant:
    """The frames of a run located again by a localiser with the scenario's simulated IMU, as
    ``ringdot run --imu`` would: the IMU changes the naming, the rays' levelling, the pose and
    the filter, not the decoding, so the decoded tracks of the first run are reused."""
    assert scenario.imu is not None
    samples = simulate_imu(
        scenario.trajectory, scenario.imu, t_end=scenario.duration + TRACE_MARGIN_S
    )
    imu = GravityEstimator(samples, vehicle_poses=True)
    loc = Localizer(scenario.site, scenario.camera, config, imu=imu)
    t0 = time.perf_counter()
    results = [loc.locate_detections(r.detections) for r in decoded]
    method = next((r.pose.method for r in results if r.pose.method), "rbl")
    return DemoVariant("imu", results, method, time.perf_counter() - t0, samples)


@dataclass
class Commissioning:
    """The site commissioned from the run's own drive, and the frames located with it."""

    scenario: Scenario  # with the refined camera and site
    calibration: Any  # ringdot.calibration.CameraCalibration
    survey: Any  # ringdot.calibration.SurveyResult
    plain: DemoVariant
    imu: DemoVariant | None
    seconds: float
    rounds: int  # camera calibration / survey adjustment rounds until no beacon moved


def commission(
    scenario: Scenario, config: LocalizerConfig | None, decoded: list[FrameResult]
) -> Commissioning:
    """Camera calibration and a survey network adjustment from the observations of ``decoded``,
    then the decoded frames located again with the refined camera and site (and the IMU)."""
    from ringdot.calibration import (
        SurveyOptions,
        calibrate_camera,
        from_results,
        refine_survey,
    )

    assert scenario.survey_std is not None
    t0 = time.perf_counter()
    obs = from_results(decoded, scenario.site, what=f"demo scenario {scenario.name}")
    survey_options = SurveyOptions(survey_std=scenario.survey_std)
    # The lens and the beacons pull on each other: calibrate against the latest site, adjust the
    # survey (always with the original survey as its prior) with the latest camera, until no
    # beacon moves any more.
    site, rounds, cal, survey = scenario.site, 0, None, None
    while rounds < COMMISSION_MAX_ROUNDS:
        rounds += 1
        cal = calibrate_camera(obs, site, scenario.camera)
        survey = refine_survey(obs, scenario.site, cal.camera, survey_options)
        moved = max(
            float(
                np.linalg.norm(np.subtract(survey.site.by_id[i].position, site.by_id[i].position))
            )
            for i in scenario.site.ids
        )
        site = survey.site
        if moved < COMMISSION_CONVERGED_M:
            break
    assert cal is not None and survey is not None
    refined = replace(scenario, site=site, camera=cal.camera)
    loc = Localizer(refined.site, refined.camera, config)
    t1 = time.perf_counter()
    results = [loc.locate_detections(r.detections) for r in decoded]
    method = next((r.pose.method for r in results if r.pose.method), "rbl")
    plain = DemoVariant("commissioned", results, method, time.perf_counter() - t1)
    imu = relocate_with_imu(refined, config, decoded) if refined.imu is not None else None
    return Commissioning(refined, cal, survey, plain, imu, time.perf_counter() - t0, rounds)


def snapshot_time(scenario: Scenario) -> float:
    """When the annotated frame is taken: in the middle of the hidden interval (the hidden beacon,
    the mirror images and the racks' shadows all show), else mid-run."""
    if scenario.hidden:
        h = scenario.hidden[0]
        return 0.5 * (h.t_start + h.t_end)
    return 0.5 * scenario.duration


def run_demo(
    scenario: Scenario,
    workdir: Path,
    config: LocalizerConfig | None = None,
    video: Path | None = None,
) -> DemoRun:
    """Firmware traces into ``workdir/traces``, then render and localise every frame (and locate
    the decoded frames again with the simulated IMU, when the scenario has one)."""
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    sources = firmware_traces(scenario, workdir / "traces")
    seconds["firmware"] = time.perf_counter() - t0

    renderer = make_renderer(scenario, sources)
    writer = None
    if video is not None:
        from ringdot.sim.frame_writer import FrameSink

        writer = FrameSink(video, scenario.camera.width, scenario.camera.height, renderer.fps, 8)
    frames = RenderedFrames(renderer, snapshot_time(scenario), writer)
    results = ResultList()
    try:
        summary = run_video(
            frames,
            scenario.site,
            scenario.camera,
            config,
            sinks=[results],
            name=f"demo scenario {scenario.name}",
            progress="render + localise",
        )
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    written = writer.close() if writer is not None else None
    seconds["render"] = frames.seconds
    seconds["localize"] = summary.localize_seconds
    imu_run = None
    if scenario.imu is not None:
        imu_run = relocate_with_imu(scenario, config, list(results))
        seconds["localize_imu"] = imu_run.seconds
    commissioned = None
    if scenario.survey_std is not None:
        commissioned = commission(scenario, config, list(results))
        seconds["commission"] = commissioned.seconds
    snapshot = None
    if frames.snapshot is not None:
        image, k = frames.snapshot
        snapshot = (image, results[k], frames.truths[k])
    return DemoRun(
        scenario=scenario,
        results=list(results),
        truths=frames.truths,
        summary=summary,
        seconds=seconds,
        snapshot=snapshot,
        video=written,
        imu=imu_run,
        commissioned=commissioned,
    )
