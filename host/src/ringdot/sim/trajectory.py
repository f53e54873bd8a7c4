"""Camera trajectories: poses over time, interpolation, and a path builder (the CSV file is read and
written by :mod:`ringdot.formats.trajectory`).

Pose convention (shared with the renderer and the positioning code): the camera looks up (+z of the
camera frame along world +z when untilted); ``heading`` is the angle from world +x to the camera's
+x axis (image column direction), counter-clockwise about world +z, radians. ``tilt_x`` and
``tilt_y`` rotate the camera about its own x then y axis after the heading::

    R_world_from_camera = Rz(heading) @ Rx(tilt_x) @ Ry(tilt_y)

Times in seconds, positions in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ringdot.position.rotation import rotation_world_from_camera  # the one definition


@dataclass(frozen=True)
class Pose:
    """Camera pose at one instant."""

    t: float
    position: np.ndarray  # (3,)
    heading: float
    tilt: tuple[float, float] | None = None

    @property
    def rotation(self) -> np.ndarray:
        """R_world_from_camera."""
        tx, ty = self.tilt if self.tilt is not None else (0.0, 0.0)
        return rotation_world_from_camera(self.heading, tx, ty)

    @property
    def gravity_in_camera(self) -> np.ndarray:
        """Unit gravity direction (world -z) in the camera frame (what level_rays expects)."""
        return self.rotation.T @ np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Pose samples; between samples position, heading (unwrapped) and tilt are linear."""

    t: np.ndarray  # (N,) strictly increasing
    xyz: np.ndarray  # (N, 3)
    heading: np.ndarray  # (N,)
    tilt: np.ndarray | None = None  # (N, 2)

    def __post_init__(self) -> None:
        if self.t.ndim != 1 or len(self.t) < 1:
            raise ValueError("trajectory: need at least one sample")
        if np.any(np.diff(self.t) <= 0):
            raise ValueError("trajectory: times must be strictly increasing")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @staticmethod
    def static(
        x: float, y: float, z: float, heading: float = 0.0, duration: float = 1.0
    ) -> Trajectory:
        """A camera standing still for ``duration`` seconds."""
        return Trajectory(
            t=np.array([0.0, float(duration)]),
            xyz=np.array([[x, y, z], [x, y, z]], dtype=float),
            heading=np.array([heading, heading], dtype=float),
        )

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Interpolated (xyz (M,3), heading (M,), tilt (M,2) or None); clamped outside the span."""
        times = np.asarray(times, dtype=float)
        if len(self.t) == 1:
            m = len(times)
            tilt = None if self.tilt is None else np.repeat(self.tilt, m, axis=0)
            return np.repeat(self.xyz, m, axis=0), np.repeat(self.heading, m), tilt
        xyz = np.stack([np.interp(times, self.t, self.xyz[:, k]) for k in range(3)], axis=1)
        heading = np.interp(times, self.t, np.unwrap(self.heading))
        tilt = None
        if self.tilt is not None:
            tilt = np.stack([np.interp(times, self.t, self.tilt[:, k]) for k in range(2)], axis=1)
        return xyz, heading, tilt

    def pose_at(self, t: float) -> Pose:
        xyz, heading, tilt = self.sample(np.array([t]))
        return Pose(
            t=float(t),
            position=xyz[0],
            heading=float(heading[0]),
            tilt=None if tilt is None else (float(tilt[0, 0]), float(tilt[0, 1])),
        )


class PathBuilder:
    """Piecewise path for tests and the demo: straights at a speed, arcs or turns in place, stops.

    >>> b = PathBuilder(0, 0, z=0.5).straight(4.0, speed=1.0).turn(math.pi / 2, radius=1.0)
    >>> traj = b.stop(1.0).build()

    The camera's heading follows the direction of travel (offset ``heading_offset``).
    """

    def __init__(
        self,
        x: float,
        y: float,
        z: float = 0.0,
        direction: float = 0.0,
        heading_offset: float = 0.0,
        dt: float = 0.01,
    ) -> None:
        self._x, self._y, self._z = float(x), float(y), float(z)
        self._dir = float(direction)
        self._offset = float(heading_offset)
        self._dt = float(dt)
        self._t = 0.0
        self._rows: list[tuple[float, float, float, float, float]] = [
            (0.0, self._x, self._y, self._z, self._dir + self._offset)
        ]
        self._speed = 1.0

    def _emit(self, duration: float, step) -> None:
        n = max(1, int(math.ceil(duration / self._dt - 1e-9)))
        t0, x0, y0, d0 = self._t, self._x, self._y, self._dir
        for i in range(1, n + 1):
            s = duration * i / n
            x, y, d = step(x0, y0, d0, s)
            self._rows.append((t0 + s, x, y, self._z, d + self._offset))
        self._t = t0 + duration
        self._x, self._y, self._dir = (
            self._rows[-1][1],
            self._rows[-1][2],
            self._rows[-1][4] - self._offset,
        )

    def straight(self, length: float, speed: float | None = None) -> PathBuilder:
        """Move ``length`` metres along the current direction at ``speed`` m/s."""
        if speed is not None:
            self._speed = float(speed)
        if length <= 0 or self._speed <= 0:
            raise ValueError("straight: length and speed must be positive")
        v = self._speed
        self._emit(
            length / v, lambda x, y, d, s: (x + v * s * math.cos(d), y + v * s * math.sin(d), d)
        )
        return self

    def turn(
        self, angle: float, radius: float = 0.0, speed: float | None = None, rate: float = 1.0
    ) -> PathBuilder:
        """Turn by ``angle`` rad (positive = left): on an arc of ``radius`` m at the current speed,
        or in place at ``rate`` rad/s when ``radius`` is 0."""
        if speed is not None:
            self._speed = float(speed)
        if angle == 0:
            return self
        if radius <= 0:
            if rate <= 0:
                raise ValueError("turn: rate must be positive")
            w = math.copysign(rate, angle)
            self._emit(abs(angle) / rate, lambda x, y, d, s: (x, y, d + w * s))
            return self
        w = math.copysign(self._speed / radius, angle)
        sign = math.copysign(1.0, angle)

        def arc(x: float, y: float, d: float, s: float) -> tuple[float, float, float]:
            # centre of the turning circle is to the left (angle > 0) or right of the direction
            cx, cy = x - sign * radius * math.sin(d), y + sign * radius * math.cos(d)
            d_new = d + w * s
            return cx + sign * radius * math.sin(d_new), cy - sign * radius * math.cos(d_new), d_new

        self._emit(abs(angle) * radius / self._speed, arc)
        return self

    def stop(self, duration: float) -> PathBuilder:
        """Stand still for ``duration`` seconds."""
        if duration <= 0:
            raise ValueError("stop: duration must be positive")
        self._emit(duration, lambda x, y, d, s: (x, y, d))
        return self

    def build(self) -> Trajectory:
        data = np.array(self._rows)
        return Trajectory(t=data[:, 0].copy(), xyz=data[:, 1:4].copy(), heading=data[:, 4].copy())
