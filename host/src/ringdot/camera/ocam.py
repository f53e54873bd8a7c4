"""Scaramuzza's omnidirectional model as calibrated by the OCamCalib toolbox.

OCamCalib works in its own frame: x along the image *row*, y along the *column*, and the optical
axis toward -z (the direct polynomial's constant term is negative). A pixel (row, col) is first
un-skewed with the affine matrix A = [[c, d], [e, 1]]::

    [row - row0, col - col0] = A @ [x', y']

then its radius r = |(x', y')| gives the ray (x', y', pol(r)) with pol(r) = a0 + a1 r + a2 r^2 + ...
The inverse ("world2cam") maps the ray's elevation theta = atan2(z, |(x, y)|) to a radius with a
second polynomial rho = invpol(theta) fitted by the toolbox.

Our camera frame has +x toward increasing column, +y toward increasing row and +z along the optical
axis, so (x, y, z)_ours = (y, x, -z)_ocam (a proper rotation: two sign flips of orientation).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ringdot.camera.model import CameraModel, as_points, normalize_rays, off_axis_angle
from ringdot.errors import FormatError
from ringdot.formats._text import iter_lines

_TABLE_SIZE = 4096
_NEWTON_STEPS = 6


def _polyval_ascending(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_i coeffs[i] * x**i (Horner)."""
    out = np.zeros_like(x, dtype=float)
    for a in coeffs[::-1]:
        out = out * x + a
    return out


@dataclass(frozen=True)
class OcamModel(CameraModel):
    """OCamCalib (Scaramuzza) fisheye / catadioptric model.

    ``pol`` and ``invpol`` hold ascending coefficients; ``invpol`` may be empty, then ray -> pixel
    solves the direct polynomial exactly (Newton from a monotonic table). ``center_row`` and
    ``center_col`` are 0-based.
    """

    pol: tuple[float, ...] = ()
    invpol: tuple[float, ...] = ()
    center_row: float = 0.0
    center_col: float = 0.0
    c: float = 1.0
    d: float = 0.0
    e: float = 0.0
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if len(self.pol) < 1:
            raise ValueError("ocam: pol needs at least one coefficient")
        if self.c - self.d * self.e == 0:
            raise ValueError("ocam: affine matrix [[c, d], [e, 1]] is singular")

    # ------------------------------------------------------------------ derived geometry
    @cached_property
    def _pol(self) -> np.ndarray:
        return np.asarray(self.pol, dtype=float)

    @cached_property
    def _invpol(self) -> np.ndarray:
        return np.asarray(self.invpol, dtype=float)

    @cached_property
    def _dpol(self) -> np.ndarray:
        p = self._pol
        return p[1:] * np.arange(1, len(p)) if len(p) > 1 else np.zeros(1)

    def _incidence(self, r: np.ndarray) -> np.ndarray:
        """Off-axis angle of the ray at radius r (the optical axis is -z in OCamCalib's frame)."""
        return np.arctan2(r, -_polyval_ascending(self._pol, r))

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """Monotonic (radius, incidence) table from 0 to the valid radius."""
        corners = np.array(
            [
                [0.0, 0.0],
                [0.0, self.width - 1.0],
                [self.height - 1.0, 0.0],
                [self.height - 1.0, self.width - 1.0],
            ]
        )
        xy = self._unskew(corners[:, 0] - self.center_row, corners[:, 1] - self.center_col)
        r_corner = float(np.max(np.hypot(*xy)))
        r = np.linspace(0.0, r_corner, _TABLE_SIZE)
        psi = self._incidence(r)
        rising = np.diff(psi) > 0
        stop = len(r) if rising.all() else int(np.argmin(rising)) + 1
        if stop < 2:
            raise ValueError("ocam: the direct polynomial gives no usable field of view")
        return r[:stop], psi[:stop]

    @property
    def valid_radius(self) -> float:
        """Largest un-skewed image radius (pixels) the model maps (monotonic, to the corners)."""
        return float(self._table[0][-1])

    @property
    def max_angle(self) -> float:
        return float(self._table[1][-1])

    def _unskew(self, drow: np.ndarray, dcol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solve [drow, dcol] = [[c, d], [e, 1]] @ [x', y'] for (x', y')."""
        det = self.c - self.d * self.e
        return (drow - self.d * dcol) / det, (-self.e * drow + self.c * dcol) / det

    # ------------------------------------------------------------------ projections
    def pixel_to_ray(self, uv: np.ndarray) -> np.ndarray:
        uv = as_points(uv, 2, "uv")
        xo, yo = self._unskew(uv[:, 1] - self.center_row, uv[:, 0] - self.center_col)
        r = np.hypot(xo, yo)
        zo = _polyval_ascending(self._pol, r)
        rays = normalize_rays(np.stack([yo, xo, -zo], axis=1))
        rays[r > self.valid_radius * (1 + 1e-9)] = np.nan
        return rays

    def ray_to_pixel(self, rays: np.ndarray) -> np.ndarray:
        rays = as_points(rays, 3, "rays")
        if len(self._invpol) == 0:
            return self.ray_to_pixel_exact(rays)
        # OCamCalib frame: (x, y, z)_ocam = (y, x, -z)_ours
        xo, yo, zo = rays[:, 1], rays[:, 0], -rays[:, 2]
        norm = np.hypot(xo, yo)
        theta = np.arctan2(zo, norm)  # elevation over the image plane, -pi/2 on the optical axis
        rho = _polyval_ascending(self._invpol, theta)
        return self._finish(rays, xo, yo, norm, rho)

    def ray_to_pixel_exact(self, rays: np.ndarray) -> np.ndarray:
        """Ray -> pixel by solving the direct polynomial (ignores ``invpol``)."""
        rays = as_points(rays, 3, "rays")
        xo, yo = rays[:, 1], rays[:, 0]
        norm = np.hypot(xo, yo)
        psi = off_axis_angle(rays)
        return self._finish(rays, xo, yo, norm, self._radius_for_angle(psi))

    def _radius_for_angle(self, psi: np.ndarray) -> np.ndarray:
        """Root r of pol(r) sin(psi) + r cos(psi) = 0 (ray at off-axis angle psi), by Newton."""
        r_tab, psi_tab = self._table
        r = np.interp(psi, psi_tab, r_tab)
        s, c = np.sin(psi), np.cos(psi)
        for _ in range(_NEWTON_STEPS):
            f = _polyval_ascending(self._pol, r) * s + r * c
            df = _polyval_ascending(self._dpol, r) * s + c
            with np.errstate(invalid="ignore", divide="ignore"):
                step = np.where(df != 0, f / df, 0.0)
            r = np.clip(r - step, 0.0, r_tab[-1])
        return r

    def _finish(
        self, rays: np.ndarray, xo: np.ndarray, yo: np.ndarray, norm: np.ndarray, rho: np.ndarray
    ) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(norm > 0, rho / np.where(norm > 0, norm, 1.0), 0.0)
        x, y = xo * scale, yo * scale
        row = self.c * x + self.d * y + self.center_row
        col = self.e * x + y + self.center_col
        uv = np.stack([col, row], axis=1)
        outside = ~(off_axis_angle(rays) <= self.max_angle * (1 + 1e-12))
        uv[outside | ~np.isfinite(rays).all(axis=1)] = np.nan
        return uv

    def to_dict(self) -> dict:
        d = {
            "model": "ocam",
            "pol": [float(v) for v in self.pol],
            "invpol": [float(v) for v in self.invpol],
            "center": [float(self.center_row), float(self.center_col)],
            "affine": [float(self.c), float(self.d), float(self.e)],
        }
        d.update(self._timing_dict())
        return d


# ---------------------------------------------------------------------- calib_results.txt
def read_calib_results(path: str, **timing: float) -> OcamModel:
    """Parse an OCamCalib ``calib_results.txt``.

    Data (lines starting with ``#`` and blank lines ignored), in order: direct polynomial (count
    then ascending coefficients), inverse polynomial (count then coefficients; the whole section
    may be missing or have count 0), centre ``row col`` (0-based), affine ``c d e``, image
    ``height width``.
    """
    tokens: list[tuple[str, int]] = []
    # bounded strict lines (ringdot.formats._text): /dev/zero or a binary file fails at its line
    for lineno, line in iter_lines(path, max_line=64 * 1024):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        tokens.extend((tok, lineno) for tok in s.split())
    return _parse_ocam_tokens(path, tokens, **timing)


def _parse_ocam_tokens(path: str, tokens: list[tuple[str, int]], **timing: float) -> OcamModel:
    pos = 0

    def where() -> int | str:
        return tokens[pos][1] if pos < len(tokens) else "end"

    def number(what: str) -> float:
        nonlocal pos
        if pos >= len(tokens):
            raise FormatError(path, "end", f"{what} (file ends early)")
        tok, line = tokens[pos]
        try:
            val = float(tok)
        except ValueError:
            raise FormatError(path, line, f"{what} as a number, got {tok!r}") from None
        if not np.isfinite(val):
            raise FormatError(path, line, f"{what} as a finite number, got {tok!r}")
        pos += 1
        return val

    def count(what: str) -> int:
        line = where()
        val = number(what)
        if val != int(val) or val < 0 or val > 64:
            raise FormatError(path, line, f"{what} as an integer 0..64, got {val:g}")
        return int(val)

    n_pol = count("number of direct polynomial coefficients")
    if n_pol < 1:
        raise FormatError(path, tokens[0][1], "at least one direct polynomial coefficient")
    pol = [number(f"pol coefficient {i}") for i in range(n_pol)]
    remaining = len(tokens) - pos
    invpol: list[float] = []
    if (
        remaining != 7
    ):  # 7 = centre (2) + affine (3) + size (2): otherwise an invpol section follows
        n_inv = count("number of inverse polynomial coefficients")
        invpol = [number(f"invpol coefficient {i}") for i in range(n_inv)]
    row0 = number("centre row")
    col0 = number("centre column")
    c = number("affine c")
    d = number("affine d")
    e = number("affine e")
    h_line = where()
    height = number("image height")
    width = number("image width")
    if pos != len(tokens):
        raise FormatError(path, where(), "nothing after the image height and width")
    for val, what in ((height, "height"), (width, "width")):
        if val != int(val) or val < 1:
            raise FormatError(path, h_line, f"image {what} as a positive integer, got {val:g}")
    if pol[0] >= 0:
        raise FormatError(
            path, tokens[1][1], "a negative constant pol coefficient (optical axis toward -z)"
        )
    if c - d * e == 0:
        raise FormatError(path, "affine", "a non-singular affine matrix [[c, d], [e, 1]]")
    try:
        return OcamModel(
            int(width),
            int(height),
            pol=tuple(pol),
            invpol=tuple(invpol),
            center_row=row0,
            center_col=col0,
            c=c,
            d=d,
            e=e,
            source=str(path),
            **timing,
        )
    except ValueError as exc:
        raise FormatError(path, None, str(exc)) from None
