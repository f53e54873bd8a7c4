"""Image pre-processing and blob detection (dissertation §1.4, Figure 1.8).

The pre-processor of §1.4 is: Gaussian filter -> binarisation at level Q -> dilations -> erosions
(either morphological step may be bypassed, which turns "dilate, dilate, erode" into a close or an
open). Blobs are the 8-connected components of the binary image (OpenCV
``connectedComponentsWithStats``), each described by its area, centroid, bounding box and the mean /
peak / summed raw intensity over its pixels.

Two implementations with identical results:

- :func:`full_frame_blobs` runs the steps on the whole frame. It is the reference.
- :class:`Detector` runs them only in padded regions around bright pixels, so the cost follows the
  lit area rather than the frame size. Why this is exact: every filter here is local. The blurred
  value of a pixel is a convex combination of raw pixels at most ``r_g = ksize_g // 2`` away
  (Chebyshev distance), so a pixel can only pass the threshold ``blur > Q`` if a raw pixel ``> Q``
  lies within ``r_g``; each dilation grows the mask by at most ``r_d``, erosions only shrink it.
  Hence every foreground pixel of the final mask lies within ``G = r_g + n_dilate * r_d`` of a raw
  pixel ``> Q``, and its value depends only on raw pixels within ``R = r_g + (n_dilate + n_erode) *
  r_d``. Candidate rectangles of raw pixels ``> Q`` (found with a row scan and a column scan,
  O(frame) but with vectorised ``max`` only) are grown by ``G`` into "core" boxes; boxes that touch
  (8-connectivity needs a gap of at least one pixel) are merged until none touch; each core box is
  processed in a window grown by ``R + 1`` (clamped to the image, whose true border then gets the
  same border handling as the full frame). Inside the core box and one pixel around it, all values
  equal the full-frame values, so the components lying inside the core box are exactly the
  full-frame components. Windows away from the image border are laid side by side in one strip so
  that each filter runs once per frame; a core's values depend only on its own window, so the
  neighbours in the strip change nothing.

Centroids: ``u, v`` are the geometric centroid (mean column, mean row of the component's pixels, the
value ``connectedComponentsWithStats`` reports and the one the dissertation uses); ``u_w, v_w`` are
the raw-intensity weighted centroid over the same pixels (equal to the geometric one when all pixels
are equally bright). Pixel coordinates: u = column, v = row, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ringdot.errors import RingdotError


@dataclass(frozen=True)
class DetectorConfig:
    """Pre-processor settings (Figure 1.8). A kernel size of 0 bypasses that step."""

    threshold: float | None = None
    """Q: a blurred pixel is foreground when its value is strictly greater than Q (LSB of the raw
    image). None: adapted to each frame's noise floor, Q = floor + max(``noise_k``·σ,
    ``min_contrast``) (:func:`adaptive_threshold`), so that small, dim beacons a few tens of LSB
    above a dark background are found without letting read noise through.
    """
    noise_k: float = 6.0
    """Adaptive Q: standard deviations of the raw noise above the floor (the blur lowers the noise
    about threefold, so 6 σ raw is ≈ 18 σ of the blurred image: no noise pixel passes)."""
    min_contrast: float = 8.0
    """Adaptive Q: at least this many LSB above the floor (quantisation-limited, noise-free
    frames)."""
    gauss_ksize: int = 5
    """Gaussian kernel size k_n (odd), 0 = no filter."""
    gauss_sigma: float = 0.0
    """Gaussian sigma; 0 lets OpenCV derive it from the kernel size."""
    morph_ksize: int = 3
    """Square structuring element of the dilations/erosions (odd), 0 = no morphology."""
    dilations: int = 2
    erosions: int = 1
    min_area: int = 1
    """Components with fewer pixels are dropped (same rule in both implementations)."""
    full_frame_pixels: int = 20000
    """The ROI detector switches to the full-frame path when more raw pixels than this pass Q (a
    bright scene): its cost grows with the lit area and the number of lit places, the full-frame
    path's does not."""
    full_frame_boxes: int = 150
    """… or when more than this many cells of a 16 px grid hold a pixel above Q (read noise, hot
    pixels, hundreds of beacons: each stray pixel would be a window of its own)."""
    full_frame_fraction: float = 0.25
    """… or when the merged windows cover more than this fraction of the frame."""

    def __post_init__(self) -> None:
        for name in ("gauss_ksize", "morph_ksize"):
            k = getattr(self, name)
            if k < 0 or (k > 0 and k % 2 == 0):
                raise RingdotError(
                    f"detector {name}: expected 0 or an odd positive integer, got {k}"
                )
        if self.dilations < 0 or self.erosions < 0:
            raise RingdotError("detector dilations/erosions: expected non-negative counts")
        if self.min_area < 1:
            raise RingdotError("detector min_area: expected >= 1")
        if self.threshold is not None and not math.isfinite(self.threshold):
            raise RingdotError("detector threshold: expected a finite number or None (adaptive)")
        if not (self.noise_k >= 0 and self.min_contrast >= 0):
            raise RingdotError("detector noise_k/min_contrast: expected non-negative numbers")

    @property
    def grow_radius(self) -> int:
        """G: how far a final foreground pixel can lie from a raw pixel above Q."""
        r_d = self.morph_ksize // 2
        return self.gauss_ksize // 2 + self.dilations * r_d

    @property
    def dependency_radius(self) -> int:
        """R: how far away raw pixels influence one final mask pixel."""
        r_d = self.morph_ksize // 2
        return self.gauss_ksize // 2 + (self.dilations + self.erosions) * r_d


@dataclass
class Blob:
    """One connected component of the pre-processed mask."""

    u: float
    """Geometric centroid, column (px)."""
    v: float
    """Geometric centroid, row (px)."""
    area: int
    """Number of mask pixels."""
    intensity_sum: float
    """Sum of the raw image over the mask pixels (LSB)."""
    intensity_mean: float
    intensity_peak: float
    u_w: float
    """Raw-intensity weighted centroid, column (px); equals ``u`` when the sum is 0."""
    v_w: float
    bbox: tuple[int, int, int, int]
    """x, y, width, height (px)."""


def _sort_key(b: Blob) -> tuple:
    return (b.bbox[1], b.bbox[0], b.v, b.u)


class _Preprocessor:
    """The filter chain of Figure 1.8, applied to an image (or an image window)."""

    def __init__(self, cfg: DetectorConfig) -> None:
        self.cfg = cfg
        self.kernel = (
            cv2.getStructuringElement(cv2.MORPH_RECT, (cfg.morph_ksize, cfg.morph_ksize))
            if cfg.morph_ksize > 0
            else None
        )

    def mask(self, img: np.ndarray, q: float) -> np.ndarray:
        cfg = self.cfg
        x = img
        if cfg.gauss_ksize > 0:
            x = cv2.GaussianBlur(x, (cfg.gauss_ksize, cfg.gauss_ksize), cfg.gauss_sigma)
        m = cv2.compare(x, q, cv2.CMP_GT)
        if self.kernel is not None:
            if cfg.dilations:
                m = cv2.dilate(m, self.kernel, iterations=cfg.dilations)
            if cfg.erosions:
                m = cv2.erode(m, self.kernel, iterations=cfg.erosions)
        return m


def _check_image(image: np.ndarray) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.ndim not in (2, 3):
        raise RingdotError("detector: expected a 2-D grayscale image array")
    if image.ndim == 3:
        if image.shape[2] == 1:
            image = image[:, :, 0]
        else:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.dtype not in (np.uint8, np.uint16):
        raise RingdotError(f"detector: expected a uint8 or uint16 image, got {image.dtype}")
    return image


def label(mask: np.ndarray):
    """8-connected components with stats, Grana's block-based labelling (BBDT), the fastest of
    OpenCV's algorithms; the same labels as the default one."""
    return cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_GRANA)


def _components(
    mask: np.ndarray,
    raw: np.ndarray,
    x0: int,
    y0: int,
    keep: tuple[int, int, int, int] | None,
    min_area: int,
) -> list[Blob]:
    """Blobs of ``mask`` (a window at offset x0, y0 of the frame). ``keep`` = (x_lo, y_lo, x_hi,
    y_hi)
    in window coordinates, inclusive: only components whose bounding box lies inside it are
    returned."""
    n, labels, stats, cents = label(mask)
    out: list[Blob] = []
    for k in range(1, n):
        bx, by, bw, bh, area = (int(s) for s in stats[k])
        if area < min_area:
            continue
        if keep is not None and (
            bx < keep[0] or by < keep[1] or bx + bw - 1 > keep[2] or by + bh - 1 > keep[3]
        ):
            continue
        sel = labels[by : by + bh, bx : bx + bw] == k
        sub = raw[by : by + bh, bx : bx + bw]
        m = cv2.moments(np.where(sel, sub, 0).astype(sub.dtype, copy=False))
        total = float(m["m00"])
        peak = float(cv2.minMaxLoc(sub, mask=sel.view(np.uint8))[1])
        if total > 0:
            uw = m["m10"] / total + bx + x0
            vw = m["m01"] / total + by + y0
        else:
            uw, vw = float(cents[k][0]) + x0, float(cents[k][1]) + y0
        out.append(
            Blob(
                u=float(cents[k][0]) + x0,
                v=float(cents[k][1]) + y0,
                area=area,
                intensity_sum=total,
                intensity_mean=total / area,
                intensity_peak=peak,
                u_w=uw,
                v_w=vw,
                bbox=(bx + x0, by + y0, bw, bh),
            )
        )
    return out


def noise_floor(raw: np.ndarray) -> tuple[float, float]:
    """(floor, σ) of a frame: median and MAD-based standard deviation of every 8th pixel of every
    8th row (beacons cover a tiny part of the frame, so both describe the background)."""
    sub = raw[::8, ::8].astype(np.float32).ravel()
    floor = float(np.median(sub))
    sigma = 1.4826 * float(np.median(np.abs(sub - floor)))
    return floor, sigma


def adaptive_threshold(
    raw: np.ndarray, cfg: DetectorConfig, floor_sigma: tuple[float, float] | None = None
) -> float:
    """Q of a frame: the configured one, or floor + max(noise_k·σ, min_contrast)."""
    if cfg.threshold is not None:
        return float(cfg.threshold)
    floor, sigma = noise_floor(raw) if floor_sigma is None else floor_sigma
    return floor + max(cfg.noise_k * sigma, cfg.min_contrast)


def full_frame_blobs(image: np.ndarray, config: DetectorConfig | None = None) -> list[Blob]:
    """Reference detector: the whole pre-processing chain and labelling on the full frame."""
    cfg = config or DetectorConfig()
    raw = _check_image(image)
    mask = _Preprocessor(cfg).mask(raw, adaptive_threshold(raw, cfg))
    blobs = _components(mask, raw, 0, 0, None, cfg.min_area)
    blobs.sort(key=_sort_key)
    return blobs


def candidate_boxes(points: np.ndarray, cell: int = 16) -> list[tuple[int, int, int, int]]:
    """Rectangles (x_lo, y_lo, x_hi, y_hi inclusive) that together contain every lit pixel: the
    lit pixels (``points`` (N, 2) x, y) grouped by the cell of a ``cell``-pixel grid they fall in,
    one box per cell around its pixels. O(N log N) in the lit pixels, not in the frame."""
    if points.size == 0:
        return []
    x, y = points[:, 0].astype(np.int64), points[:, 1].astype(np.int64)
    key = (y // cell) * ((int(x.max()) // cell) + 1) + x // cell
    order = np.argsort(key, kind="stable")
    key, x, y = key[order], x[order], y[order]
    starts = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
    x0, x1 = np.minimum.reduceat(x, starts), np.maximum.reduceat(x, starts)
    y0, y1 = np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts)
    return list(zip(x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist(), strict=True))


def _touching_groups(cur: list[tuple[int, int, int, int]]) -> list[int]:
    """Union-find root of every box after joining all pairs that overlap or touch (gap < 1 pixel,
    8-connectivity): a sweep over x with the boxes sorted by left edge keeps only the boxes whose
    x range still reaches the sweep line, so the cost is O(n log n + touching pairs)."""
    parent = list(range(len(cur)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    order = sorted(range(len(cur)), key=lambda i: cur[i][0])
    active: list[int] = []
    for i in order:
        x0, y0, _, y1 = cur[i]
        keep = []
        for j in active:
            o = cur[j]
            if o[2] + 1 < x0:  # ends left of the sweep line: it can touch no later box
                continue
            keep.append(j)
            if o[1] <= y1 + 1 and y0 <= o[3] + 1:
                ri, rj = find(i), find(j)
                if ri != rj:
                    parent[ri] = rj
        keep.append(i)
        active = keep
    return [find(i) for i in range(len(cur))]


def merge_boxes(
    boxes: list[tuple[int, int, int, int]], grow: int, width: int, height: int
) -> list[tuple[int, int, int, int]]:
    """Grow boxes by ``grow`` (clamped to the image) and merge any two that overlap or touch (gap <
    1 pixel), repeating until no two touch (a merged box can reach a third one). Sort and sweep,
    O(n log n) per round."""
    cur = [
        (max(0, a - grow), max(0, b - grow), min(width - 1, c + grow), min(height - 1, d + grow))
        for a, b, c, d in boxes
    ]
    while len(cur) > 1:
        roots = _touching_groups(cur)
        merged: dict[int, tuple[int, int, int, int]] = {}
        for r, box in zip(roots, cur, strict=True):
            o = merged.get(r)
            merged[r] = (
                box
                if o is None
                else (min(o[0], box[0]), min(o[1], box[1]), max(o[2], box[2]), max(o[3], box[3]))
            )
        if len(merged) == len(cur):
            break
        cur = list(merged.values())
    return sorted(cur)


class Detector:
    """Blob detector restricted to regions around bright pixels; results equal
    :func:`full_frame_blobs`.
    """

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()
        self._pre = _Preprocessor(self.config)
        self.last_windows: list[tuple[int, int, int, int]] = []
        """Windows (x, y, w, h) processed for the last frame (for inspection and annotation)."""
        self.last_full_frame = False
        """The last frame went through the full-frame path (``full_frame_*`` limits)."""
        self.last_threshold: float | None = None
        """Q used for the last frame (the adaptive one when ``threshold`` is None)."""
        self.last_floor = 0.0
        """Background floor (median) of the last frame."""
        self.last_sigma = 0.0
        """Pixel noise σ (MAD) of the last frame."""

    def detect(self, image: np.ndarray) -> list[Blob]:
        cfg = self.config
        raw = _check_image(image)
        h, w = raw.shape
        self.last_windows = []
        self.last_full_frame = True
        self.last_floor, self.last_sigma = noise_floor(raw)
        q = self.last_threshold = adaptive_threshold(raw, cfg, (self.last_floor, self.last_sigma))
        # worst case bounded: too many lit pixels or boxes, or windows covering much of the frame,
        # cost more in windows than on the whole frame
        lit = cv2.compare(raw, q, cv2.CMP_GT)
        if cv2.countNonZero(lit) > cfg.full_frame_pixels:
            return self._full_frame(raw, q)
        points = cv2.findNonZero(lit)
        boxes = candidate_boxes(
            np.zeros((0, 2), np.int32) if points is None else points.reshape(-1, 2)
        )
        # about one box per blob, one per stray pixel (read noise, hot pixels)
        if len(boxes) > cfg.full_frame_boxes:
            return self._full_frame(raw, q)
        cores = merge_boxes(boxes, cfg.grow_radius, w, h)
        pad = cfg.dependency_radius + 1
        area = sum(
            (min(w - 1, x1 + pad) - max(0, x0 - pad) + 1)
            * (min(h - 1, y1 + pad) - max(0, y0 - pad) + 1)
            for x0, y0, x1, y1 in cores
        )
        if area > cfg.full_frame_fraction * w * h:
            return self._full_frame(raw, q)
        self.last_full_frame = False
        blobs: list[Blob] = []
        packed: list[tuple[tuple[int, int, int, int], tuple[int, int, int, int]]] = []
        for cx0, cy0, cx1, cy1 in cores:
            wx0, wy0 = max(0, cx0 - pad), max(0, cy0 - pad)
            wx1, wy1 = min(w - 1, cx1 + pad), min(h - 1, cy1 + pad)
            self.last_windows.append((wx0, wy0, wx1 - wx0 + 1, wy1 - wy0 + 1))
            keep = (cx0 - wx0, cy0 - wy0, cx1 - wx0, cy1 - wy0)
            if wx0 == cx0 - pad and wy0 == cy0 - pad and wx1 == cx1 + pad and wy1 == cy1 + pad:
                packed.append(((wx0, wy0, wx1, wy1), keep))
                continue
            # A window clamped by the image border keeps the image's own border
            # handling: processed alone.
            window = np.ascontiguousarray(raw[wy0 : wy1 + 1, wx0 : wx1 + 1])
            blobs.extend(
                _components(self._pre.mask(window, q), window, wx0, wy0, keep, cfg.min_area)
            )
        if packed:
            blobs.extend(self._packed_blobs(raw, packed, q))
        blobs.sort(key=_sort_key)
        return blobs

    def _full_frame(self, raw: np.ndarray, q: float) -> list[Blob]:
        self.last_windows = [(0, 0, raw.shape[1], raw.shape[0])]
        blobs = _components(self._pre.mask(raw, q), raw, 0, 0, None, self.config.min_area)
        blobs.sort(key=_sort_key)
        return blobs

    def _packed_blobs(
        self,
        raw: np.ndarray,
        packed: list[tuple[tuple[int, int, int, int], tuple[int, int, int, int]]],
        q: float,
    ) -> list[Blob]:
        """Windows away from the image border, placed side by side in one strip and processed with
        one
        call per filter. Exact for the same reason as a single window: a core's values depend only
        on raw pixels of its own window (``R + 1`` margin), whatever lies next to the window in the
        strip."""
        widths = [x1 - x0 + 1 for (x0, _, x1, _), _ in packed]
        heights = [y1 - y0 + 1 for (_, y0, _, y1), _ in packed]
        offs = np.concatenate(([0], np.cumsum(widths)))
        strip = np.zeros((max(heights), int(offs[-1])), dtype=raw.dtype)
        for j, ((x0, y0, x1, y1), _) in enumerate(packed):
            strip[: heights[j], offs[j] : offs[j + 1]] = raw[y0 : y1 + 1, x0 : x1 + 1]
        mask = self._pre.mask(strip, q)
        n, labels, stats, cents = label(mask)
        if n <= 1:
            return []
        sw = strip.shape[1]
        lab = labels.ravel()
        idx = np.flatnonzero(lab)
        lk = lab[idx]
        vals = strip.ravel()[idx].astype(np.float64)
        xs = (idx % sw).astype(np.float64)
        ys = (idx // sw).astype(np.float64)
        s0 = np.bincount(lk, weights=vals, minlength=n)
        sx = np.bincount(lk, weights=vals * xs, minlength=n)
        sy = np.bincount(lk, weights=vals * ys, minlength=n)
        peak = np.zeros(n)
        np.maximum.at(peak, lk, vals)
        # Which window each component starts in, and whether it lies inside that window's core.
        bx, by, bw, bh, area = (stats[:, i] for i in range(5))
        win = np.searchsorted(offs, bx, side="right") - 1
        keeps = np.array([k for _, k in packed])
        kx0 = keeps[win, 0] + offs[win]
        kx1 = keeps[win, 2] + offs[win]
        inside = (
            (bx >= kx0)
            & (bx + bw - 1 <= kx1)
            & (by >= keeps[win, 1])
            & (by + bh - 1 <= keeps[win, 3])
        )
        inside &= area >= self.config.min_area
        inside[0] = False
        out = []
        for k in np.flatnonzero(inside).tolist():
            j = int(win[k])
            (x0, y0, _, _), _ = packed[j]
            dx, dy = x0 - int(offs[j]), y0
            total = float(s0[k])
            cu, cv = float(cents[k][0]) + dx, float(cents[k][1]) + dy
            a = int(area[k])
            out.append(
                Blob(
                    u=cu,
                    v=cv,
                    area=a,
                    intensity_sum=total,
                    intensity_mean=total / a,
                    intensity_peak=float(peak[k]),
                    u_w=float(sx[k]) / total + dx if total > 0 else cu,
                    v_w=float(sy[k]) / total + dy if total > 0 else cv,
                    bbox=(int(bx[k]) + dx, int(by[k]) + dy, int(bw[k]), int(bh[k])),
                )
            )
        return out

    __call__ = detect
