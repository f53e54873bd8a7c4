"""Camera models: pixel <-> unit bearing ray, for fisheye lenses beyond 180 degrees.

``load(path)`` reads ``camera.yaml`` (docs/formats.md), an OCamCalib ``calib_results.txt`` or an
OpenCV ``cv2.fisheye`` FileStorage file. ``level_rays`` removes camera tilt using a gravity vector.
"""

from ringdot.camera.kannala_brandt import KannalaBrandtModel, equidistant
from ringdot.camera.loader import camera_from_dict, load
from ringdot.camera.model import CameraModel, off_axis_angle
from ringdot.camera.ocam import OcamModel, read_calib_results
from ringdot.camera.opencv_fisheye import read_opencv_fisheye, write_opencv_fisheye
from ringdot.camera.tilt import level_rays, tilt_rotation

__all__ = [
    "CameraModel",
    "KannalaBrandtModel",
    "OcamModel",
    "camera_from_dict",
    "equidistant",
    "level_rays",
    "load",
    "off_axis_angle",
    "read_calib_results",
    "read_opencv_fisheye",
    "tilt_rotation",
    "write_opencv_fisheye",
]
