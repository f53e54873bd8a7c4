"""Full-attitude refinement: position, heading and camera tilt together from the inlier rays.

The level methods (RBL, HIAL, Lookup) assume the camera looks straight up or that a gravity
reading has levelled the rays; a vehicle that pitches by 1 degree under a 7 m ceiling then moves
every bearing's apparent origin by about 12 cm, an error RANSAC cannot see. This step starts from
a level pose and its inliers and solves for (x, y, z, heading, tilt_x, tilt_y) with
``scipy.optimize.least_squares`` and a robust loss:

* each observation is a unit ray u_i in the camera frame (rays may be more than 90 degrees off
  axis: nothing divides by the optical-axis component); its residual is the 2-vector of the
  predicted direction v_i = R^T (P_i - C) / |P_i - C| on the tangent plane of u_i, in units of the
  angular error model's standard deviation at the beacon's distance (eq. 7.1-7.3);
* optional priors: the camera height (metres, with its std) and gravity (a direction in the camera
  frame, with an angular std).

Tilt is not observable from 3 rays without gravity (P3P has several solutions), nor when the
beacons are on one line (rotation about it); there, or whenever the estimated tilt std exceeds a
limit, the result is the level pose, labelled ``"level-fallback: <reason>"``. The covariance is
(J^T J)^-1 of the whitened residuals at the solution, scaled by the a-posteriori variance factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .angles import wrap
from .error_model import AngularErrorModel
from .pose import Pose
from .rotation import rotation_world_from_camera, tilt_from_up, up_in_camera

SOLUTION = "full-attitude"
# parameter vector: x, y, z, heading, tilt_x, tilt_y; the reported covariance drops z
_REPORTED = [0, 1, 3, 4, 5]


@dataclass(frozen=True)
class AttitudeOptions:
    """Tuning of :func:`refine_full_attitude`."""

    error_model: AngularErrorModel = AngularErrorModel()
    loss: str = "soft_l1"  # scipy least_squares loss; residuals are in error-model sigmas
    loss_scale: float = 3.0  # sigmas where the robust loss starts to flatten
    gravity_std: float = math.radians(0.5)  # angular std of a gravity reading (IMU at rest)
    height_std: float = 0.05  # metres, std of a height prior
    # worse: tilt not observable -> level fallback. Vehicles tilt by 1-2 deg; a tilt known to
    # worse than half of that moves the position by as much as the tilt it corrects (4 beacons)
    max_tilt_std: float = math.radians(0.5)
    max_tilt: float = math.radians(20.0)  # a larger estimate is a failed fit -> level fallback
    # False ("full-attitude" asked for explicitly): keep the joint solution unless the tilt is
    # not determined at all (std above singular_tilt_std: collinear beacons)
    check_observable: bool = True
    singular_tilt_std: float = math.radians(10.0)
    reclassify: bool = True  # re-test every ray at the solution and solve again if needed


def _skew(k: int) -> np.ndarray:
    e = np.zeros(3)
    e[k] = 1.0
    return np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])


_KX, _KY, _KZ = _skew(0), _skew(1), _skew(2)


def tangent_bases(rays: np.ndarray) -> np.ndarray:
    """(N, 2, 3): two unit vectors orthogonal to each unit ray and to each other."""
    u = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    helper = np.where(np.abs(u[:, [2]]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(u, e1)
    return np.stack([e1, e2], axis=1)


@dataclass
class _State:
    p: np.ndarray
    rz: np.ndarray
    rx: np.ndarray
    ry: np.ndarray
    rot: np.ndarray  # R_world_from_camera
    s: np.ndarray  # (N, 3) unit world directions camera -> beacon
    d: np.ndarray  # (N,) distances
    v: np.ndarray  # (N, 3) predicted rays in the camera frame
    sig: np.ndarray  # (N,) error-model std
    r: np.ndarray  # (N, 2) whitened tangent-plane residuals


class _Problem:
    """Whitened residuals and their Jacobian for the parameters (x, y, z, heading, tx, ty)."""

    def __init__(
        self,
        xyz: np.ndarray,
        rays: np.ndarray,
        opts: AttitudeOptions,
        up: np.ndarray | None,
        height: float | None,
        height_std: float,
    ) -> None:
        self.xyz, self.basis, self.opts = xyz, tangent_bases(rays), opts
        self.up = up
        self.up_basis = None if up is None else tangent_bases(up[None, :])[0]
        self.height, self.height_std = height, height_std
        self._last: _State | None = None

    def _state(self, p: np.ndarray) -> _State:
        """Everything residuals and Jacobian share at ``p`` (least_squares asks for both at the
        same point: computed once)."""
        if self._last is not None and np.array_equal(self._last.p, p):
            return self._last
        rz = rotation_world_from_camera(p[3])
        rx = rotation_world_from_camera(0.0, p[4])
        ry = rotation_world_from_camera(0.0, 0.0, p[5])
        rot = rz @ rx @ ry
        w = self.xyz - p[:3]
        d = np.sqrt(np.einsum("nj,nj->n", w, w))
        s = w / d[:, None]
        v = s @ rot  # rows: R^T s_i
        sig = self.opts.error_model.std(d)
        r = np.einsum("nkj,nj->nk", self.basis, v) / sig[:, None]
        self._last = _State(p.copy(), rz, rx, ry, rot, s, d, v, sig, r)
        return self._last

    def residuals(self, p: np.ndarray) -> np.ndarray:
        st = self._state(p)
        out = [st.r.ravel()]
        if self.up is not None:
            out.append(self.up_basis @ st.rot[2, :] / self.opts.gravity_std)  # R^T e_z
        if self.height is not None:
            out.append(np.array([(p[2] - self.height) / self.height_std]))
        return np.concatenate(out)

    def jacobian(self, p: np.ndarray) -> np.ndarray:
        st = self._state(p)
        rz, rx, ry, rot, s, d, v, sig = st.rz, st.rx, st.ry, st.rot, st.s, st.d, st.v, st.sig
        m = len(s)
        dv = np.empty((m, 3, 6))
        # d v / d C = -R^T (I - s s^T) / d
        proj = np.eye(3)[None] - s[:, :, None] * s[:, None, :]
        dv[:, :, :3] = -np.einsum("ji,njk->nik", rot, proj) / d[:, None, None]
        # rotation derivatives: v = Ry^T Rx^T Rz^T s, d(R^T)/dangle = -K R^T for each factor
        a = s @ rz  # Rz^T s
        b = a @ rx  # Rx^T Rz^T s
        dv[:, :, 3] = -(_KZ @ a.T).T @ rx @ ry  # Ry^T Rx^T (-K_z) Rz^T s
        dv[:, :, 4] = -(_KX @ b.T).T @ ry
        dv[:, :, 5] = -(_KY @ v.T).T
        jac = np.einsum("nkj,njp->nkp", self.basis, dv) / sig[:, None, None]
        # the weight depends on the distance too (eq. 7.2): d(1/sigma)/dC = -sigma'/sigma^2 dd/dC
        # with dd/dC = -s
        half_w = 0.5 * self.opts.error_model.beacon_width
        c = self.opts.error_model.occlusion_bound(d)
        dsig = c * (-half_w / (d * d + half_w * half_w)) / (3.0 * sig)
        jac[:, :, :3] += (st.r * (dsig / sig)[:, None])[:, :, None] * s[:, None, :]
        rows = [jac.reshape(2 * m, 6)]
        if self.up is not None:
            # n = R^T e_z: the rotation derivatives of v with s replaced by e_z
            ez = np.array([0.0, 0.0, 1.0])
            az_ = rz.T @ ez
            bz = rx.T @ az_
            dn = np.zeros((3, 6))
            dn[:, 3] = -ry.T @ rx.T @ (_KZ @ az_)
            dn[:, 4] = -ry.T @ (_KX @ bz)
            dn[:, 5] = -_KY @ (ry.T @ bz)
            rows.append(self.up_basis @ dn / self.opts.gravity_std)
        if self.height is not None:
            h = np.zeros((1, 6))
            h[0, 2] = 1.0 / self.height_std
            rows.append(h)
        return np.vstack(rows)

    def angle_errors(self, p: np.ndarray, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Angles (radians) between predicted and observed rays, and the beacon distances."""
        st = self._state(p)
        v, d = st.v, st.d
        u = rays / np.linalg.norm(rays, axis=1, keepdims=True)
        return np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.sum(u * v, axis=1)), d


def refine_full_attitude(
    beacons_xyz: Any,
    rays: Any,
    level: Pose,
    gravity: Any = None,
    height_prior: float | None = None,
    options: AttitudeOptions | None = None,
) -> Pose:
    """Joint pose from ``rays`` (N, 3, camera frame) of beacons ``beacons_xyz`` (N, 3), starting
    from the ``level`` pose (its inliers index the same rows). Returns the full-attitude pose or
    the level pose with ``solution = "level-fallback: <reason>"``; never raises on bad geometry.
    """
    from scipy.optimize import least_squares

    opts = options or AttitudeOptions()
    if not level.valid:
        return level
    xyz = np.asarray(beacons_xyz, dtype=float).reshape(-1, 3)
    r = np.asarray(rays, dtype=float).reshape(-1, 3)
    if xyz.shape != r.shape:
        raise ValueError(f"beacons_xyz {xyz.shape} and rays {r.shape} must both be (N, 3)")
    n = len(xyz)
    usable = np.all(np.isfinite(r), axis=1) & (np.linalg.norm(r, axis=1) > 0)
    usable &= np.all(np.isfinite(xyz), axis=1)
    rows = np.array([i for i in np.asarray(level.inliers, dtype=int) if usable[i]], dtype=int)
    up = None if gravity is None else up_in_camera(gravity)

    def fallback(reason: str) -> Pose:
        return replace(level, solution=f"level-fallback: {reason}")

    if rows.size < 3 or (up is None and rows.size < 4):
        return fallback(f"{rows.size} inlier rays without gravity do not determine the tilt")
    z0 = level.z if level.z is not None and math.isfinite(level.z) else height_prior
    if z0 is None:
        z0 = float(np.median(xyz[rows, 2])) - 3.0  # below the beacons; refined by the rays
    if up is not None:
        tilt0 = tilt_from_up(up)
    else:
        tilt0 = level.tilt if level.tilt is not None else (0.0, 0.0)
    p = np.array([level.x, level.y, z0, level.heading, *tilt0], dtype=float)
    if not np.all(np.isfinite(p)):
        return fallback("the level pose gives no finite start")
    res = None
    for _ in range(2 if opts.reclassify else 1):
        prob = _Problem(xyz[rows], r[rows], opts, up, height_prior, opts.height_std)
        try:
            res = least_squares(
                prob.residuals,
                p,
                jac=prob.jacobian,
                loss=opts.loss,
                f_scale=opts.loss_scale,
                method="trf",
                x_scale="jac",
            )
        except ValueError:  # residuals not finite at the start: camera at a beacon
            return fallback("the joint fit has no finite start (camera at a beacon)")
        p = res.x
        if not opts.reclassify:
            break
        # re-test every usable ray with the inlier tolerance of eq. 7.25 on the ray angle
        cand = np.flatnonzero(usable)
        err, dist = _Problem(xyz[cand], r[cand], opts, None, None, 1.0).angle_errors(p, r[cand])
        again = cand[err <= opts.error_model.tolerance(dist)]
        if again.size < 3 or np.array_equal(again, rows):
            break
        rows = again
    assert res is not None
    if not (res.success and np.all(np.isfinite(p))):
        return fallback("the joint fit did not converge")
    tilt_mag = math.hypot(p[4], p[5])
    if tilt_mag > opts.max_tilt:
        return fallback(f"tilt estimate {math.degrees(tilt_mag):.1f} deg is implausible")
    cov = _covariance(res.jac, res.fun, 6)
    if cov is None:
        return fallback("tilt not observable (singular information matrix)")
    tilt_std = math.sqrt(max(float(np.max(np.linalg.eigvalsh(cov[4:, 4:]))), 0.0))
    limit = opts.max_tilt_std if opts.check_observable else opts.singular_tilt_std
    if not tilt_std <= limit:
        return fallback(f"tilt not observable (std {math.degrees(tilt_std):.2g} deg)")
    prob = _Problem(xyz[rows], r[rows], opts, None, None, 1.0)
    err, _ = prob.angle_errors(p, r[rows])
    inl = rows
    out = np.setdiff1d(np.arange(n), inl)
    return Pose(
        x=float(p[0]),
        y=float(p[1]),
        z=float(p[2]),
        heading=float(wrap(p[3])),
        inliers=inl,
        outliers=out,
        residual_rms=float(np.sqrt(np.mean(err * err))),
        valid=True,
        method=level.method,
        solution=SOLUTION,
        tilt=(float(p[4]), float(p[5])),
        covariance=cov[np.ix_(_REPORTED, _REPORTED)],
    )


def _covariance(jac: np.ndarray, fun: np.ndarray, n_params: int) -> np.ndarray | None:
    """s^2 (J^T J)^-1 for whitened residuals, s^2 = sum r^2 / redundancy when there is some."""
    info = jac.T @ jac
    try:
        cov = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) < 0):
        return None
    redundancy = len(fun) - n_params
    if redundancy > 0:
        cov = cov * float(fun @ fun) / redundancy
    return cov
