"""The embedded default scenario of ``ringdot demo``: one bay of a warehouse.

::

    y [m]
    20 +------------------------------------------------------------+
       |  310          347             402             466          |
       |        ======= rack B (5 m) =======                        |
       |  150             199              236             271      |
       |        ======= rack A (5 m) =======          ^   <-- AGV   |
       |   23          57 (hidden a while)  88        |      121    |
       |    start -->  -------------------------------'             |
     0 +============================================================+  glossy wall (mirror)
       0                                                           30  x [m]

- Bay 30 m x 20 m; 12 RUPSOOK ring/dot beacons (9-bit IDs, long header, 30 fps design) hang from
  a pitched roof at 6.0-9.0 m. The fixtures are high-bay lamps: a 0.20 m dot inside a
  0.30-0.45 m ring. The far ones are seen 15-20 deg above the camera's horizon.
- Two pallet racks (5 m high, 15 m long) between the aisles block the low views of some beacons
  while the AGV drives; the south wall (y = 0) is glossy cladding that mirrors every beacon at a
  third of its brightness: outlier blobs that carry real IDs, bright and large along the first
  straight; beacon 57 is hidden for a while (a crane load parked under it) while its mirror image
  stays in view, so only RBL's outlier rejection keeps the image out of the pose.
- The AGV carries the camera 0.4 m above the floor, looking up, level. Path: 17.5 m east at
  1 m/s, a left turn (r 1.6 m), 3 m north, a left turn into the middle aisle, a 3 s stop at a
  station, then 8 m west: 36.5 s.
- Camera: equidistant 185 deg fisheye, 1280 x 1024 px (image circle 1024 px), 30 fps, 100 us
  global-shutter exposure, 8-bit, read noise 2.5 DN, shot noise, black level 6 DN, 50 us frame
  jitter, beacon clocks with random phases and 20 ppm rms frequency error.

``--short`` keeps everything but the duration (the first 9 s of the same path; the hidden interval
is scaled into it), so the test and CI run the same code path on fewer frames.

:func:`field_warehouse` is the same bay as a vehicle meets it (the ``field`` scenario of
``ringdot demo``):

- the AGV waits 2 s, then drives the same route with real accelerations (0.8 m/s^2 up,
  1 m/s^2 braking), at 2 m/s on the long straights and 1 m/s in the turns, and its body
  pitches and rolls with the accelerations, the turns and the floor joints, up to +-1.5 deg
  (:mod:`ringdot.demo.vehicle`);
- the lens' principal point is 2 px away from the calibration the localiser is given;
- the site survey is off by up to +-2 cm per axis and beacon;
- more read noise (4 DN), 2 % of the frames dropped;
- besides the glossy wall, the rack faces along the middle aisle (sheet metal) mirror the beacons
  where the line of sight meets them;
- a simulated IMU on the camera (200 Hz, noise, bias, 5 ms lag; :mod:`ringdot.sim.imu`) for the
  run with an IMU;
- the survey's accuracy is known (``survey_std``), so the demo also commissions the site from the
  drive: ``ringdot calibrate camera`` and ``ringdot survey refine --survey-std``, then the same
  frames again with the refined camera and site.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ringdot.camera import equidistant
from ringdot.camera.model import CameraModel
from ringdot.demo.vehicle import drive
from ringdot.formats.site import site_from_dict
from ringdot.protocol import Timing, default_timing
from ringdot.sim.imu import ImuNoise
from ringdot.sim.scene import Hidden, Mirror, Occluder, RenderSettings
from ringdot.sim.trajectory import PathBuilder, Trajectory
from ringdot.site import Site

FPS = 30.0
BITS = 9
HEADER = "long"
CODING = "rupsook"
LED_KEYS = "ring_dot"

BAY = (0.0, 0.0, 30.0, 20.0)  # x0, y0, x1, y1 (m)
GLOSSY_WALL_Y = 0.0
CAMERA_HEIGHT = 0.4
FIXTURE = {"dot_diameter": 0.20, "ring_inner": 0.30, "ring_outer": 0.45}

# id, (x, y, z): a 4 x 3 layout under a pitched roof (ridge along y = 10 m), staggered pendants.
BEACONS: tuple[tuple[int, tuple[float, float, float]], ...] = (
    (23, (3.5, 2.5, 6.2)),
    (57, (11.0, 3.0, 6.8)),
    (88, (18.5, 2.5, 7.4)),
    (121, (26.0, 3.0, 6.5)),
    (150, (4.0, 10.0, 8.6)),
    (199, (11.5, 11.0, 9.0)),
    (236, (19.0, 10.5, 8.8)),
    (271, (26.5, 10.0, 8.2)),
    (310, (3.5, 17.5, 6.6)),
    (347, (11.0, 17.0, 7.2)),
    (402, (18.5, 17.5, 6.0)),
    (466, (26.0, 17.0, 7.8)),
)

# Pallet racks: x0, y0, x1, y1 (footprint) and top height (m); they block views that pass through
# their top face.
RACKS: tuple[tuple[float, float, float, float, float], ...] = (
    (6.0, 6.0, 21.0, 7.2, 5.0),
    (6.0, 12.8, 21.0, 14.0, 5.0),
)

HIDDEN_ID = 57
HIDDEN_FRACTION = (0.40, 0.60)  # of the run's duration
SHORT_DURATION = 9.0
MIRROR_REFLECTANCE = 0.35

# field scenario
FIELD_SPEEDS = (2.0, 1.0, 1.0, 1.0, 2.0)  # m/s limits of the five legs of agv_path()
FIELD_PRINCIPAL_POINT_ERROR_PX = (1.6, -1.2)  # true minus calibrated (2 px)
FIELD_SURVEY_ERROR_M = 0.02  # uniform +-, per axis
FIELD_READ_NOISE = 4.0
FIELD_DROP_PROB = 0.02
FIELD_SHORT_DURATION = 8.0
FIELD_START_PAUSE = 2.0  # s at rest before the AGV sets off (it waits for its first fix)
RACK_FACE_REFLECTANCE = 0.25
# the rack faces along the middle aisle (sheet metal) reflect where the line of sight meets them:
# (y of the face, normal y direction, x0, x1, top)
RACK_FACES = (
    (7.2, 1.0, 6.0, 21.0, 5.0),  # rack A, north face
    (12.8, -1.0, 6.0, 21.0, 5.0),  # rack B, south face
)


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything the demo renders and evaluates; built by :func:`warehouse`."""

    name: str
    site: Site
    camera: CameraModel
    trajectory: Trajectory
    duration: float
    timing: Timing
    settings: RenderSettings
    mirrors: tuple[Mirror, ...] = ()
    occluders: tuple[Occluder, ...] = ()
    hidden: tuple[Hidden, ...] = ()
    bay: tuple[float, float, float, float] = BAY
    racks: tuple[tuple[float, float, float, float, float], ...] = ()
    glossy_wall_y: float | None = None
    """The mirror wall's line y = const (for the map)."""
    notes: dict = field(default_factory=dict)
    true_site: Site | None = None
    """Where the beacons really are (rendered); None: as surveyed in ``site``."""
    true_camera: CameraModel | None = None
    """The lens as it really is (rendered); None: as calibrated in ``camera``."""
    imu: ImuNoise | None = None
    """The simulated IMU of the run with an IMU; None: the scenario has no IMU."""
    survey_std: float | None = None
    """Std per axis (m) of the survey the site came from; set: the demo also commissions the
    site from the run's own drive (camera calibration, survey network adjustment)."""

    @property
    def render_site(self) -> Site:
        return self.true_site if self.true_site is not None else self.site

    @property
    def render_camera(self) -> CameraModel:
        return self.true_camera if self.true_camera is not None else self.camera

    @property
    def frames(self) -> int:
        """Nominal number of frames (before jitter and drops)."""
        return int(math.floor(self.duration * self.camera.fps + 1e-9))

    def set_options(self, beacon_id: int) -> dict[str, str]:
        """The factory configuration of one beacon as ``beacon-sim --set`` key/value pairs."""
        b = self.site.by_id[beacon_id]
        return {
            "beacon_id": str(b.id),
            "bits": str(self.site.protocol.bits),
            "coding": self.site.coding_of(b.id),
            "header": self.site.protocol.header,
            "led_keys": b.led_keys or self.site.protocol.led_keys or LED_KEYS,
            "symbol_period": str(self.timing.symbol_period_q16),
            "carrier_n": str(self.timing.carrier_n),
            "hf_half_period": str(self.timing.hf_half_period),
            "fps_nominal": f"{self.site.protocol.fps_nominal:.2f}",
            "modbus_address": str(self.site.ids.index(b.id) + 1),
        }


def _bay_site(beacons: Iterable[tuple[int, Sequence[float]]], source: str) -> Site:
    """The bay's site file content with these beacon positions (Modbus addresses in order)."""
    return site_from_dict(
        {
            "protocol": {
                "coding": CODING,
                "bits": BITS,
                "header": HEADER,
                "fps_nominal": FPS,
                "led_keys": LED_KEYS,
            },
            "geometry": dict(FIXTURE),
            "beacons": [
                {"id": bid, "position": [float(v) for v in pos], "address": k + 1}
                for k, (bid, pos) in enumerate(beacons)
            ],
        },
        source=source,
    )


def warehouse_site() -> Site:
    """The bay's site file content (what a site survey would give)."""
    return _bay_site(BEACONS, "<demo warehouse>")


def agv_path() -> Trajectory:
    """The AGV's route: straights at 1 m/s, two left turns, a stop; 36.5 s."""
    return (
        PathBuilder(4.5, 3.8, z=CAMERA_HEIGHT, direction=0.0, dt=0.02)
        .straight(17.5, speed=1.0)
        .turn(math.pi / 2, radius=1.6)
        .straight(3.0)
        .turn(math.pi / 2, radius=1.6)
        .stop(3.0)
        .straight(8.0, speed=1.0)
        .build()
    )


def demo_camera() -> CameraModel:
    """Upward 185 deg equidistant fisheye, 1280 x 1024, 30 fps, 100 us exposure."""
    return equidistant(1280, 1024, 185.0, fps=FPS, exposure_s=100e-6)


def sensor_settings(seed: int) -> RenderSettings:
    """Sensor noise and timing imperfections (8-bit, read + shot noise, jitter, clock errors)."""
    return RenderSettings(
        gain=220.0,
        black_level=6.0,
        read_noise=2.5,
        shot_noise=0.6,
        bit_depth=8,
        blur_sigma=0.5,
        supersample=2,
        jitter_s=50e-6,
        clock_ppm=20.0,
        seed=int(seed),
    )


def warehouse(short: bool = False, seed: int = 0) -> Scenario:
    """The default demo scenario; ``short`` keeps everything but runs only the first 9 s."""
    site = warehouse_site()
    path = agv_path()
    duration = SHORT_DURATION if short else float(path.t[-1])
    h0, h1 = (f * duration for f in HIDDEN_FRACTION)
    mirror = Mirror(
        point=np.array([0.0, GLOSSY_WALL_Y, 0.0]),
        normal=np.array([0.0, 1.0, 0.0]),
        reflectance=MIRROR_REFLECTANCE,
    )
    occluders = tuple(Occluder.horizontal(x0, y0, x1, y1, z) for x0, y0, x1, y1, z in RACKS)
    return Scenario(
        name="warehouse-short" if short else "warehouse",
        site=site,
        camera=demo_camera(),
        trajectory=path,
        duration=duration,
        timing=default_timing(CODING, FPS, BITS, HEADER),
        settings=sensor_settings(seed),
        mirrors=(mirror,),
        occluders=occluders,
        hidden=(Hidden(HIDDEN_ID, h0, h1),),
        racks=RACKS,
        glossy_wall_y=GLOSSY_WALL_Y,
        notes={"hidden": {"id": HIDDEN_ID, "t_start": h0, "t_end": h1}, "seed": int(seed)},
    )


def surveyed_site(site: Site, error_m: float, seed: int) -> Site:
    """``site`` with every beacon position off by a uniform +-``error_m`` per axis."""
    rng = np.random.default_rng([seed, 7])
    off = [(b.id, np.asarray(b.position) + rng.uniform(-1, 1, 3) * error_m) for b in site.beacons]
    return _bay_site(off, "<demo warehouse, surveyed>")


def field_path() -> Trajectory:
    """The AGV route of :func:`agv_path` driven with accelerations, 2 m/s straights, pitch and
    roll (:func:`ringdot.demo.vehicle.drive`)."""
    geometry = (
        PathBuilder(4.5, 3.8, z=CAMERA_HEIGHT, direction=0.0, dt=0.02)
        .straight(17.5, speed=1.0)
        .turn(math.pi / 2, radius=1.6)
        .straight(3.0)
        .turn(math.pi / 2, radius=1.6)
        .straight(8.0)
        .build()
    )
    arc = 1.6 * math.pi / 2
    legs = list(zip((17.5, arc, 3.0, arc, 8.0), FIELD_SPEEDS, strict=True))
    return drive(geometry, legs, stops={3: 3.0}, start_pause=FIELD_START_PAUSE)


def field_warehouse(short: bool = False, seed: int = 0) -> Scenario:
    """The ``field`` scenario (module doc): the warehouse as a vehicle meets it."""
    base = warehouse(short=False, seed=seed)
    path = field_path()
    duration = FIELD_SHORT_DURATION if short else float(path.t[-1])
    h0, h1 = (f * duration for f in HIDDEN_FRACTION)
    calibrated = base.camera
    du, dv = FIELD_PRINCIPAL_POINT_ERROR_PX
    true_camera = replace(calibrated, cx=calibrated.cx + du, cy=calibrated.cy + dv)
    faces = tuple(
        Mirror(
            point=np.array([0.0, y, 0.0]),
            normal=np.array([0.0, ny, 0.0]),
            reflectance=RACK_FACE_REFLECTANCE,
            bounds=(np.array([x0, y - 0.01, 0.0]), np.array([x1, y + 0.01, z])),
        )
        for y, ny, x0, x1, z in RACK_FACES
    )
    settings = replace(
        base.settings, read_noise=FIELD_READ_NOISE, drop_prob=FIELD_DROP_PROB, seed=int(seed)
    )
    return replace(
        base,
        name="field-short" if short else "field",
        site=surveyed_site(base.site, FIELD_SURVEY_ERROR_M, seed),
        true_site=base.site,
        true_camera=true_camera,
        trajectory=path,
        duration=duration,
        settings=settings,
        mirrors=base.mirrors + faces,
        hidden=(Hidden(HIDDEN_ID, h0, h1),),
        notes={
            "hidden": {"id": HIDDEN_ID, "t_start": h0, "t_end": h1},
            "seed": int(seed),
            "principal_point_error_px": list(FIELD_PRINCIPAL_POINT_ERROR_PX),
            "survey_error_m": FIELD_SURVEY_ERROR_M,
            "max_tilt_deg": float(np.degrees(np.max(np.abs(path.tilt)))),
            "max_speed_m_s": max(FIELD_SPEEDS),
        },
        imu=ImuNoise(seed=int(seed)),
        survey_std=FIELD_SURVEY_ERROR_M / math.sqrt(3.0),  # uniform +-e: std e / sqrt(3)
    )


SCENARIOS = {"ideal": warehouse, "field": field_warehouse}
"""The scenarios ``ringdot demo`` runs, by name."""
