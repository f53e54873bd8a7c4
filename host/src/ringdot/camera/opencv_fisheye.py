"""Import of OpenCV ``cv2.fisheye`` calibrations (FileStorage YAML/XML with K and D).

OpenCV's fisheye distortion is the Kannala-Brandt polynomial, so the calibration maps directly onto
:class:`KannalaBrandtModel`; only our projection (atan2, valid past 90 degrees) differs.
"""

from __future__ import annotations

import re

import cv2
import numpy as np

from ringdot.camera.kannala_brandt import KannalaBrandtModel
from ringdot.errors import FormatError

_K_NAMES = ("K", "camera_matrix", "cameraMatrix", "intrinsics")
_D_NAMES = ("D", "distortion_coefficients", "dist_coeffs", "distCoeffs")


def _node(fs: cv2.FileStorage, names: tuple[str, ...]) -> tuple[str, cv2.FileNode | None]:
    for name in names:
        node = fs.getNode(name)
        if not node.empty():
            return name, node
    return names[0], None


def _scalar(fs: cv2.FileStorage, names: tuple[str, ...]) -> float | None:
    _, node = _node(fs, names)
    if node is None:
        return None
    if node.isSeq() or node.isMap():
        return None
    return float(node.real())


def read_opencv_fisheye(
    path: str, width: int | None = None, height: int | None = None, **timing: float
) -> KannalaBrandtModel:
    """Read K (3x3) and D (4 coefficients) from an OpenCV FileStorage file.

    The image size comes from ``width``/``height`` arguments, else from ``image_width`` /
    ``image_height`` (or ``width``/``height``, or a 2-element ``image_size`` = [width, height]).
    """
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        # malformed YAML makes some OpenCV builds raise SystemError wrapping cv2.error
        cause = exc.__cause__ or exc
        text = (str(cause).strip().splitlines() or [type(cause).__name__])[-1]
        at = re.search(r"\((\d+)\): (.*?)'?$", text)  # OpenCV names "file(line): problem"
        where, problem = (int(at.group(1)), at.group(2)) if at else (None, text)
        raise FormatError(path, where, f"expected an OpenCV FileStorage file ({problem})") from None
    if not fs.isOpened():
        raise FormatError(path, None, "an OpenCV FileStorage file that can be opened")
    try:
        k_name, k_node = _node(fs, _K_NAMES)
        d_name, d_node = _node(fs, _D_NAMES)
        if k_node is None:
            raise FormatError(path, k_name, "a 3x3 camera matrix K")
        if d_node is None:
            raise FormatError(path, d_name, "fisheye distortion D with 4 coefficients")
        K = k_node.mat()
        D = d_node.mat()
        if K is None or K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise FormatError(path, k_name, "a 3x3 camera matrix of finite numbers")
        if D is None or D.size != 4 or not np.all(np.isfinite(D)):
            raise FormatError(path, d_name, "exactly 4 fisheye coefficients k1..k4")
        if width is None or height is None:
            w = _scalar(fs, ("image_width", "width"))
            h = _scalar(fs, ("image_height", "height"))
            _, size_node = _node(fs, ("image_size", "imageSize"))
            if (w is None or h is None) and size_node is not None:
                size = size_node.mat()
                if size is None and size_node.isSeq() and size_node.size() == 2:
                    size = np.array([size_node.at(0).real(), size_node.at(1).real()])
                if size is not None and np.size(size) == 2:
                    w, h = (float(v) for v in np.ravel(size))
            width = width if width is not None else (int(w) if w is not None else None)
            height = height if height is not None else (int(h) if h is not None else None)
        if width is None or height is None or width < 1 or height < 1:
            raise FormatError(
                path, "image_width", "image_width and image_height (or width/height in camera.yaml)"
            )
    finally:
        fs.release()
    fx, fy = float(K[0, 0]), float(K[1, 1])
    if not (fx > 0 and fy > 0):
        raise FormatError(path, k_name, "positive focal lengths K[0,0] and K[1,1]")
    k1, k2, k3, k4 = (float(v) for v in np.ravel(D))
    try:
        return KannalaBrandtModel(
            int(width),
            int(height),
            fx=fx,
            fy=fy,
            cx=float(K[0, 2]),
            cy=float(K[1, 2]),
            k1=k1,
            k2=k2,
            k3=k3,
            k4=k4,
            alpha=float(K[0, 1]) / fx,
            **timing,
        )
    except ValueError as exc:
        raise FormatError(path, None, str(exc)) from None


def write_opencv_fisheye(path: str, K: np.ndarray, D: np.ndarray, width: int, height: int) -> None:
    """Write K, D and the image size as OpenCV FileStorage YAML (for tests and tools)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", int(width))
    fs.write("image_height", int(height))
    fs.write("K", np.asarray(K, dtype=float))
    fs.write("D", np.asarray(D, dtype=float).reshape(4, 1))
    fs.release()
