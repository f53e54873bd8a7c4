"""Monte Carlo studies of the positioning methods (dissertation §7.3.1 and §6.1).

``rbl_study``: 22 m x 22 m area, 12 beacons, 23 x 23 test grid, uniform +-0.4 deg detection error
plus
the beacon-coverage error of a W = 3 cm beacon (eq. 7.2/7.3), 20 noise realisations per point, with
0/1/3/5 outliers (1 outlier: one beacon's angle off by +-[10, 170] deg; K >= 2: the measurements
of K
beacons swapped among them, as with wrong identifications). RBL against MEX (2 cm grid) and plain
least squares.

``hial_study``: 6.5 m x 6 m room, 6 ceiling beacons at 3.04 m, 17 test points at 0.02 m in the
central
3 m x 3 m; an equidistant fisheye camera model turns pixel errors into ray errors. Error sources:
uncompensated tilt 1-5 deg (tilt direction swept round), detection error 1-3 px in a random
direction, reference-position error 1-4 cm in a random 3D direction, and one outlier beacon B7
displaced by +-(50-100) px. HIAL-3..6 (beacons {1,3,4}, {1..4}, {1..5}, {1..6}) against PnP
(OpenCV SQPnP on all beacons), as Tables A.1-A.4 (errors in millimetres).

The beacon layouts of the thesis' figures are not given numerically; the layouts here are ours
(for the RBL study, 8 beacons on one circle as in §7.3.1, the other 4 inside it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ringdot.position.attitude import tangent_bases
from ringdot.position.backproject import bearings_to_rays, predict_bearings
from ringdot.position.error_model import AngularErrorModel
from ringdot.position.hial import locate_hial
from ringdot.position.mex import locate_mex
from ringdot.position.pnp import locate_pnp
from ringdot.position.rbl import locate_least_squares, locate_rbl_batch
from ringdot.position.rotation import rotation_world_from_camera
from ringdot.progress import progress

# --------------------------------------------------------------------------- RBL study (§7.3.1)


def rbl_beacons() -> np.ndarray:
    """12 beacons in the 22 m x 22 m area: 8 on a 7.5 m circle and 4 inside it at 3.3 m (none above
    a grid point). (The thesis' 4 extra beacons are close to the circle; with those the geometry
    left after removing 3-5 outliers is poor at many grid points.)"""
    a8 = np.deg2rad(22.5 + 45.0 * np.arange(8))
    a4 = np.deg2rad(90.0 * np.arange(4) + 10.0)
    pts = [
        np.column_stack([7.5 * np.cos(a8), 7.5 * np.sin(a8)]),
        np.column_stack([3.3 * np.cos(a4), 3.3 * np.sin(a4)]),
    ]
    xy = np.concatenate(pts)
    return np.column_stack([xy, np.full(len(xy), 4.0)])


@dataclass
class RblStudyConfig:
    grid_half: int = 11  # test grid -grid_half..grid_half m, 1 m steps (23 x 23)
    realisations: int = 4  # per test point (the thesis: 20; --realisations 20)
    outliers: tuple[int, ...] = (0, 1, 3, 5)
    delta_alpha_d_deg: float = 0.4
    beacon_width: float = 0.03
    mex_step: float = 0.02
    methods: tuple[str, ...] = ("rbl", "mex", "lsq", "oracle")
    seed: int = 1


def rbl_measurements(
    beacons: np.ndarray,
    cam: np.ndarray,
    heading: float,
    n_outliers: int,
    cfg: RblStudyConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """One noisy azimuth set (eq. 7.3) with ``n_outliers`` outliers."""
    az, _ = predict_bearings(beacons, cam[0], cam[1], 0.0, heading)
    d = np.hypot(beacons[:, 0] - cam[0], beacons[:, 1] - cam[1])
    dad = math.radians(cfg.delta_alpha_d_deg)
    dac = np.arctan2(0.5 * cfg.beacon_width, d)  # eq. 7.2
    az = az + rng.uniform(-dad, dad, len(az)) + rng.uniform(-1.0, 1.0, len(az)) * dac
    if n_outliers == 1:
        k = rng.integers(len(az))
        az[k] += rng.choice([-1.0, 1.0]) * math.radians(rng.uniform(10.0, 170.0))
    elif n_outliers >= 2:
        az = shuffle_outliers(az, n_outliers, rng)[0]
    return (az + np.pi) % (2 * np.pi) - np.pi


def shuffle_outliers(
    measurements: np.ndarray, n_outliers: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """§7.3.1's K >= 2 outliers: the measurements (rows) of K beacons swapped among them, as with
    wrong identifications (a cyclic shift, so each of the K gets another's). Returns the new
    array and the K row indices."""
    out = np.array(measurements, dtype=float, copy=True)
    if n_outliers < 2:
        return out, np.zeros(0, dtype=int)
    sel = rng.choice(len(out), n_outliers, replace=False)
    out[sel] = out[np.roll(sel, 1)]
    return out, np.sort(sel)


def perturb_rays(
    rays: np.ndarray, distance: np.ndarray, model: AngularErrorModel, rng: np.random.Generator
) -> np.ndarray:
    """Unit rays (N, 3) with the error of eq. 7.3 in both directions of each ray's tangent plane:
    uniform +-delta_alpha_d (eq. 7.1) plus uniform +-atan2(W/2, D_i) (eq. 7.2)."""
    r = np.asarray(rays, dtype=float)
    basis = tangent_bases(r)
    bound_c = model.occlusion_bound(np.asarray(distance, dtype=float))
    shift = rng.uniform(-1.0, 1.0, (len(r), 2)) * model.delta_alpha_d
    shift = shift + rng.uniform(-1.0, 1.0, (len(r), 2)) * bound_c[:, None]
    out = r + shift[:, :1] * basis[:, 0] + shift[:, 1:] * basis[:, 1]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@dataclass(frozen=True)
class HallScene:
    """Beacons a camera sees in a warehouse hall, the camera pose and its rays (noise-free)."""

    beacons: np.ndarray  # (N, 3)
    camera: np.ndarray  # (3,)
    heading: float
    tilt: tuple[float, float]
    rays: np.ndarray  # (N, 3) camera frame
    distance: np.ndarray  # (N,) metres


def hall_scene(
    rng: np.random.Generator,
    tilt: float = 0.0,
    spacing: float = 4.0,
    size: tuple[float, float] = (40.0, 28.0),
    reach: float = 15.0,
    camera_height: float = 1.5,
    n_beacons: int | None = None,
) -> HallScene:
    """A beacon grid (``spacing`` m) under a 6-8 m ceiling (one height per scene, +-5 cm per
    fixture); the camera, at a random place and heading, tilted by ``tilt`` radians in a random
    direction, sees the beacons within ``reach`` metres horizontally (or its ``n_beacons``
    nearest)."""
    gx = np.arange(-size[0] / 2, size[0] / 2 + 1e-9, spacing)
    gy = np.arange(-size[1] / 2, size[1] / 2 + 1e-9, spacing)
    ceiling = rng.uniform(6.0, 8.0)
    b = np.array([(x, y, ceiling) for x in gx for y in gy])
    b[:, 2] += rng.uniform(-0.05, 0.05, len(b))
    cam = np.array(
        [
            rng.uniform(-size[0] / 2 + 2, size[0] / 2 - 2),
            rng.uniform(-size[1] / 2 + 2, size[1] / 2 - 2),
            camera_height,
        ]
    )
    horizontal = np.hypot(b[:, 0] - cam[0], b[:, 1] - cam[1])
    if n_beacons is None:
        b = b[horizontal <= reach]
    else:
        b = b[np.argsort(horizontal)[:n_beacons]]
    heading = rng.uniform(-math.pi, math.pi)
    direction = rng.uniform(0.0, 2.0 * math.pi)
    tx, ty = tilt * math.cos(direction), tilt * math.sin(direction)
    w = b - cam
    d = np.linalg.norm(w, axis=1)
    rays = (w / d[:, None]) @ rotation_world_from_camera(heading, tx, ty)  # R^T (P - C) / |P - C|
    return HallScene(b, cam, heading, (tx, ty), rays, d)


def rbl_study(cfg: RblStudyConfig | None = None) -> dict[str, Any]:
    """Run the §7.3.1 study; returns per-outlier-count error arrays (metres) per method."""
    cfg = cfg or RblStudyConfig()
    rng = np.random.default_rng(cfg.seed)
    beacons = rbl_beacons()
    g = np.arange(-cfg.grid_half, cfg.grid_half + 1, dtype=float)
    pts = np.array([(x, y) for y in g for x in g])
    half = float(cfg.grid_half)
    bounds = (-half, half, -half, half)
    rbl_opts = {
        "delta_alpha_d": math.radians(cfg.delta_alpha_d_deg),
        "beacon_width": cfg.beacon_width,
        "exhaustive_up_to": 10**6,  # all C(12,3) = 220 triplets, as in the thesis
    }
    results: dict[str, Any] = {
        "beacons": beacons.tolist(),
        "points": pts.tolist(),
        "errors": {},
        "invalid": {},
    }
    for k in cfg.outliers:
        errs = {m: np.full((len(pts), cfg.realisations), np.nan) for m in cfg.methods}
        for p, cam in enumerate(progress(pts, len(pts), f"RBL study, {k} outliers", "points")):
            heading = rng.uniform(-np.pi, np.pi)
            az = np.array(
                [
                    rbl_measurements(beacons, cam, heading, k, cfg, rng)
                    for _ in range(cfg.realisations)
                ]
            )
            if "rbl" in cfg.methods:
                for r, pose in enumerate(locate_rbl_batch(beacons, az, **rbl_opts)):
                    if pose.valid:
                        errs["rbl"][p, r] = math.hypot(pose.x - cam[0], pose.y - cam[1])
            for r in range(cfg.realisations):
                if "mex" in cfg.methods:
                    pose = locate_mex(beacons, az[r], bounds=bounds, step=cfg.mex_step)
                    errs["mex"][p, r] = math.hypot(pose.x - cam[0], pose.y - cam[1])
                if "oracle" in cfg.methods:
                    # least squares on the truly correct beacons only: the best any outlier
                    # rejection could do with the beacons that are left
                    a0, _ = predict_bearings(beacons, cam[0], cam[1], 0.0, heading)
                    good = np.abs((az[r] - a0 + np.pi) % (2 * np.pi) - np.pi) < math.radians(3.0)
                    pose = locate_least_squares(beacons[good], az[r][good])
                    errs["oracle"][p, r] = (
                        math.hypot(pose.x - cam[0], pose.y - cam[1]) if pose.valid else np.nan
                    )
                if "lsq" in cfg.methods:
                    pose = locate_least_squares(beacons, az[r])
                    errs["lsq"][p, r] = (
                        math.hypot(pose.x - cam[0], pose.y - cam[1]) if pose.valid else np.nan
                    )
        results["errors"][k] = errs
        results["invalid"][k] = {m: int(np.isnan(e).sum()) for m, e in errs.items()}
    return results


def summarize(errors: np.ndarray) -> dict[str, float]:
    """Mean, max and std of the finite errors, and how many were invalid."""
    e = np.asarray(errors, dtype=float).ravel()
    f = e[np.isfinite(e)]
    if f.size == 0:
        return {"mean": math.nan, "max": math.nan, "std": math.nan, "invalid": int(e.size)}
    return {
        "mean": float(f.mean()),
        "max": float(f.max()),
        "std": float(f.std()),
        "invalid": int(e.size - f.size),
    }


def _num(v: float, width: int, decimals: int = 2) -> str:
    """Fixed-point cell, switching to exponent form when the value would not fit (diverged fits)."""
    text = f"{v:{width}.{decimals}f}"
    return text if len(text) <= width else f"{v:{width}.1e}"


def rbl_table(results: dict[str, Any]) -> str:
    """Text table: rows = number of outliers, columns = methods (mean / max / std, cm)."""
    ks = list(results["errors"].keys())
    methods = list(results["errors"][ks[0]].keys())
    head = f"{'outliers':>8} | " + " | ".join(f"{m.upper():^26}" for m in methods)
    sub = f"{'':>8} | " + " | ".join(f"{'mean':>8}{'max':>9}{'std':>9}" for _ in methods)
    lines = ["RBL study (§7.3.1): 2D position error [cm]", head, sub, "-" * len(sub)]
    for k in ks:
        cells = []
        for m in methods:
            s = summarize(results["errors"][k][m])
            cells.append(
                _num(100 * s["mean"], 8) + _num(100 * s["max"], 9) + _num(100 * s["std"], 9)
            )
        lines.append(f"{k:>8} | " + " | ".join(cells))
    return "\n".join(lines)


# --------------------------------------------------------------------------- HIAL study (§6.1)

HIAL_CONFIGS = {
    "HIAL-3": (0, 2, 3),
    "HIAL-4": (0, 1, 2, 3),
    "HIAL-5": (0, 1, 2, 3, 4),
    "HIAL-6": (0, 1, 2, 3, 4, 5),
}


def hial_room() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Beacons B1..B6 (6, 3), the outlier beacon B7 (3,), and the 17 test points (17, 3)."""
    b = np.array(
        [[0.9, 0.8], [3.3, 0.6], [5.6, 0.9], [5.5, 5.2], [3.2, 5.4], [0.8, 5.1]], dtype=float
    )
    beacons = np.column_stack([b, np.full(6, 3.04)])
    b7 = np.array([6.1, 2.9, 3.04])  # by the east wall, >= 1.3 m from every test point
    cx, cy = 3.25, 3.0
    offs = np.array([-1.5, -0.5, 0.5, 1.5])
    pts = [(cx + dx, cy + dy) for dy in offs for dx in offs] + [(cx, cy)]
    points = np.column_stack([np.array(pts), np.full(len(pts), 0.02)])
    return beacons, b7, points


@dataclass
class EquidistantFisheye:
    """r = f theta fisheye, principal point (cx, cy): enough to turn pixel errors into rays."""

    f: float = 300.0
    cx: float = 640.0
    cy: float = 512.0

    def ray_to_pixel(self, rays: np.ndarray) -> np.ndarray:
        r = np.asarray(rays, dtype=float).reshape(-1, 3)
        theta = np.arctan2(np.hypot(r[:, 0], r[:, 1]), r[:, 2])
        phi = np.arctan2(r[:, 1], r[:, 0])
        return np.column_stack(
            [self.cx + self.f * theta * np.cos(phi), self.cy + self.f * theta * np.sin(phi)]
        )

    def pixel_to_ray(self, uv: np.ndarray) -> np.ndarray:
        p = np.asarray(uv, dtype=float).reshape(-1, 2)
        du, dv = p[:, 0] - self.cx, p[:, 1] - self.cy
        theta = np.hypot(du, dv) / self.f
        phi = np.arctan2(dv, du)
        return np.column_stack(
            [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
        )


def _tilt(tilt: float, direction: float) -> np.ndarray:
    """Level frame -> frame of a camera tilted by ``tilt`` towards azimuth ``direction``."""
    axis = np.array([-math.sin(direction), math.cos(direction), 0.0])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + math.sin(tilt) * k + (1 - math.cos(tilt)) * (k @ k)  # Rodrigues
    return rot.T


@dataclass
class HialStudyConfig:
    realisations: int = 10  # per test point and error level (the thesis used 800)
    tilts_deg: tuple[float, ...] = (1, 2, 3, 4, 5)
    tilt_directions: int = 12
    detection_px: tuple[float, ...] = (1, 2, 3)
    reference_cm: tuple[float, ...] = (1, 2, 3, 4)
    outlier_px: tuple[float, float] = (50.0, 100.0)
    eps1: float = 0.02
    eps2: float = 0.06
    seed: int = 2
    studies: tuple[str, ...] = ("tilt", "detection", "reference", "outlier")


def _errors(pose: Any, truth: np.ndarray) -> tuple[float, float]:
    if not pose.valid:
        return math.nan, math.nan
    e2 = math.hypot(pose.x - truth[0], pose.y - truth[1])
    z = pose.z if pose.z is not None else math.nan
    return e2, math.sqrt(e2 * e2 + (z - truth[2]) ** 2)


def hial_study(cfg: HialStudyConfig | None = None) -> dict[str, Any]:
    """Run the §6.1 studies; results[study][level][method] = {"2d": [...], "3d": [...]} (metres)."""
    cfg = cfg or HialStudyConfig()
    rng = np.random.default_rng(cfg.seed)
    cam = EquidistantFisheye()
    beacons, b7, points = hial_room()
    out: dict[str, Any] = {}

    def run_case(b_true, b_used, rays, truth, res, include_pnp):
        az = np.arctan2(rays[:, 1], rays[:, 0])
        el = np.arctan2(rays[:, 2], np.hypot(rays[:, 0], rays[:, 1]))
        n6 = 7 if len(b_true) == 7 else 6
        for name, idx in HIAL_CONFIGS.items():
            sel = list(idx) + ([6] if n6 == 7 else [])
            if n6 == 7 and name == "HIAL-3":
                continue  # the outlier test runs HIAL-4..6 (Table A.4)
            pose = locate_hial(b_used[sel], az[sel], el[sel], eps1=cfg.eps1, eps2=cfg.eps2)
            e2, e3 = _errors(pose, truth)
            res.setdefault(name, {"2d": [], "3d": []})
            res[name]["2d"].append(e2)
            res[name]["3d"].append(e3)
        if include_pnp:
            pose = locate_pnp(b_used, rays=rays)
            e2, e3 = _errors(pose, truth)
            res.setdefault("PnP", {"2d": [], "3d": []})
            res["PnP"]["2d"].append(e2)
            res["PnP"]["3d"].append(e3)

    def rays_for(bset, truth, heading, rot=None):
        az, el = predict_bearings(bset, truth[0], truth[1], truth[2], heading)
        r = bearings_to_rays(az, el)
        return r if rot is None else r @ rot.T

    if "tilt" in cfg.studies:
        out["tilt"] = {}
        for t in cfg.tilts_deg:
            res: dict[str, Any] = {}
            for truth in points:
                for j in range(cfg.tilt_directions):
                    rot = _tilt(math.radians(t), 2 * math.pi * j / cfg.tilt_directions)
                    rays = rays_for(beacons, truth, rng.uniform(-np.pi, np.pi), rot)
                    run_case(beacons, beacons, rays, truth, res, include_pnp=False)
            out["tilt"][t] = res
    if "detection" in cfg.studies:
        out["detection"] = {}
        for npx in cfg.detection_px:
            res = {}
            for truth in points:
                for _ in range(cfg.realisations):
                    uv = cam.ray_to_pixel(rays_for(beacons, truth, rng.uniform(-np.pi, np.pi)))
                    ang = rng.uniform(0, 2 * np.pi, len(uv))
                    uv = uv + npx * np.column_stack([np.cos(ang), np.sin(ang)])
                    run_case(beacons, beacons, cam.pixel_to_ray(uv), truth, res, include_pnp=True)
            out["detection"][npx] = res
    if "reference" in cfg.studies:
        out["reference"] = {}
        for dcm in cfg.reference_cm:
            res = {}
            for truth in points:
                for _ in range(cfg.realisations):
                    v = rng.normal(size=(len(beacons), 3))
                    v /= np.linalg.norm(v, axis=1, keepdims=True)
                    wrong = beacons + 0.01 * dcm * v
                    rays = rays_for(beacons, truth, rng.uniform(-np.pi, np.pi))
                    run_case(beacons, wrong, rays, truth, res, include_pnp=True)
            out["reference"][dcm] = res
    if "outlier" in cfg.studies:
        b_all = np.vstack([beacons, b7])
        res = {}
        lo, hi = cfg.outlier_px
        for truth in points:
            for _ in range(cfg.realisations):
                uv = cam.ray_to_pixel(rays_for(b_all, truth, rng.uniform(-np.pi, np.pi)))
                uv[6] += rng.uniform(lo, hi, 2) * rng.choice([-1.0, 1.0], 2)
                run_case(b_all, b_all, cam.pixel_to_ray(uv), truth, res, include_pnp=True)
        out["outlier"] = {1: res}
    return out


TABLE_TITLES = {
    "tilt": ("Table A.1", "camera tilt [deg]"),
    "detection": ("Table A.2", "detection error [px]"),
    "reference": ("Table A.3", "reference position error [cm]"),
    "outlier": ("Table A.4", "outliers"),
}


def hial_tables(results: dict[str, Any], dims: tuple[str, ...] = ("2d", "3d")) -> str:
    """Text tables like A.1-A.4: per error level and method, mean / max / std in millimetres."""
    blocks = []
    for study, levels in results.items():
        tag, label = TABLE_TITLES[study]
        first = next(iter(levels.values()))
        methods = list(first.keys())
        for dim in dims:
            head = f"{label:>30} | " + " | ".join(f"{m:^22}" for m in methods)
            sub = f"{'':>30} | " + " | ".join(f"{'mean':>7}{'max':>8}{'std':>7}" for _ in methods)
            lines = [f"{tag} ({dim.upper()}): localisation error [mm]", head, sub, "-" * len(sub)]
            for level, res in levels.items():
                cells = []
                for m in methods:
                    s = summarize(res[m][dim])
                    cells.append(
                        f"{1000 * s['mean']:7.1f}{1000 * s['max']:8.1f}{1000 * s['std']:7.1f}"
                    )
                lines.append(f"{level!s:>30} | " + " | ".join(cells))
            blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def summary_json(results: dict[str, Any], kind: str) -> dict[str, Any]:
    """Machine-readable summary (mean/max/std/invalid per level and method)."""
    if kind == "rbl":
        return {
            "study": "rbl",
            "outliers": {
                str(k): {m: summarize(e) for m, e in v.items()}
                for k, v in results["errors"].items()
            },
        }
    return {
        "study": "hial",
        "tables": {
            study: {
                str(level): {m: {d: summarize(v[d]) for d in ("2d", "3d")} for m, v in res.items()}
                for level, res in levels.items()
            }
            for study, levels in results.items()
        },
    }


@dataclass
class HistogramSpec:
    """One histogram panel: error series (metres), shown in ``unit`` (``scale`` per metre) with
    bins of ``bin_width`` up to ``limit`` (larger errors are counted in the last bin)."""

    title: str
    series: dict[str, np.ndarray] = field(default_factory=dict)
    unit: str = "cm"
    scale: float = 100.0
    bin_width: float | None = 1.0  # None: limit / 60
    limit: float | None = 20.0  # None: 1.5x the largest series' 95th percentile


def rbl_histograms(results: dict[str, Any]) -> list[HistogramSpec]:
    """Figure 7.3/7.5 style: robust methods with 1 cm bins, non-robust ones with 20 cm bins."""
    specs = []
    for k, errs in results["errors"].items():
        robust = {m.upper(): e for m, e in errs.items() if m in ("rbl", "oracle")}
        other = {m.upper(): e for m, e in errs.items() if m not in ("rbl", "oracle")}
        specs.append(HistogramSpec(f"{k} outlier(s): RBL", robust))
        if other:
            specs.append(
                HistogramSpec(f"{k} outlier(s): references", other, bin_width=20.0, limit=1000.0)
            )
    return specs


def plot_histograms(specs: list[HistogramSpec], path: str) -> None:
    """Error histograms (empirical PDFs), two panels per row (PNG, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ringdot.position.plot import save_figure_atomic

    cols = 2 if len(specs) > 1 else 1
    rows = (len(specs) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.5 * cols, 2.6 * rows), squeeze=False)
    for ax in axes.ravel()[len(specs) :]:
        ax.set_visible(False)
    for ax, spec in zip(axes.ravel(), specs, strict=False):
        vals = {}
        for name, e in spec.series.items():
            v = np.asarray(e, dtype=float).ravel()
            vals[name] = v[np.isfinite(v)] * spec.scale
        limit = spec.limit
        if limit is None:
            p95 = [np.percentile(v, 95) for v in vals.values() if v.size]
            limit = float(1.5 * max(p95)) if p95 and max(p95) > 0 else 1.0
        width = spec.bin_width if spec.bin_width is not None else limit / 60.0
        bins = np.arange(0.0, limit + width, width)
        for name, v in vals.items():
            v = np.clip(v, 0.0, limit - 1e-9 * limit)
            if v.size:
                ax.hist(v, bins=bins, histtype="step", label=name, density=True)
        ax.set_title(spec.title, fontsize=9)
        ax.set_xlabel(f"error [{spec.unit}] (last bin: larger errors)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure_atomic(fig, path)
    plt.close(fig)
