"""Positioning from beacon bearings: RBL (default), HIAL, Lookup, MEX and PnP references, and
the full-attitude refinement; :func:`locate` is the positioner stage that combines them.

Conventions (details in :mod:`ringdot.position.bearings`): camera frame z up along the optical
axis; azimuth = atan2(ray_y, ray_x) of the tilt-compensated ray, from the camera +x axis,
counter-clockwise seen from above; elevation = angle above the camera's horizontal plane; heading =
rotation of the camera x axis from the world x axis, so world direction = azimuth + heading.
"""

from .attitude import AttitudeOptions, refine_full_attitude
from .backproject import predict_bearings, predict_pixels, predict_rays
from .bearings import pixels_to_bearings, rays_to_bearings, tilt_matrix
from .error_model import AngularErrorModel
from .filter import FilterConfig, PoseFilter, filter_poses
from .hial import locate_hial
from .lookup import locate_lookup
from .mex import locate_mex
from .pnp import locate_pnp
from .pose import Pose
from .positioner import LEVEL_METHODS, REFINEMENTS, locate
from .rbl import locate_least_squares, locate_rbl, locate_rbl_batch

METHODS = {
    "rbl": locate_rbl,
    "hial": locate_hial,
    "lookup": locate_lookup,
    "mex": locate_mex,
    "pnp": locate_pnp,
}

__all__ = [
    "LEVEL_METHODS",
    "METHODS",
    "REFINEMENTS",
    "AngularErrorModel",
    "AttitudeOptions",
    "FilterConfig",
    "Pose",
    "PoseFilter",
    "filter_poses",
    "locate",
    "locate_hial",
    "locate_least_squares",
    "locate_lookup",
    "locate_mex",
    "locate_pnp",
    "locate_rbl",
    "locate_rbl_batch",
    "pixels_to_bearings",
    "predict_bearings",
    "predict_pixels",
    "predict_rays",
    "rays_to_bearings",
    "refine_full_attitude",
    "tilt_matrix",
]
