"""The RBL driver (§7.2): one control flow over the steps, for one frame or many.

Steps 1-5 (triplets, linear estimates, supporters, winner) are a kernel's ``search``; step 6 is
refinement over the winner's supporters, one re-test of every beacon at the refined pose and, if
the supporter set changed, a second refinement; last the heading of eq. 7.33. The same driver
runs over :class:`~ringdot.position.rbl.scalar.ScalarKernels` (one frame in plain floats, with the
adaptive early stop) and :class:`~ringdot.position.rbl.vector.FrameKernels` (F frames of one
beacon set in numpy). Results are in the kernels' normalised coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .options import RblOptions


@dataclass
class Hypotheses:
    """Per frame: the chosen hypothesis (normalised x, y and heading phi) and its supporters."""

    x: np.ndarray  # (F,)
    y: np.ndarray  # (F,)
    phi: np.ndarray  # (F,)
    support: np.ndarray  # (F, N) bool
    valid: np.ndarray  # (F,) a consistent triplet with >= 3 supporters was found
    any_triplet: np.ndarray  # (F,) some triplet was not degenerate
    residual_rms: np.ndarray | None = None  # (F,) after the final heading (eq. 7.33)


class Kernels(Protocol):
    """The numeric steps the driver needs; shapes as in :class:`Hypotheses`."""

    def search(self, triplets: np.ndarray, stop_early: bool) -> Hypotheses:
        """Steps 1-5: linear estimate per triplet, supporters, winner per frame."""
        ...

    def supporters(self, x: np.ndarray, y: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """(F, N) inlier test of eq. 7.26 at the given poses."""
        ...

    def refine(
        self,
        how: str,
        x: np.ndarray,
        y: np.ndarray,
        phi: np.ndarray,
        support: np.ndarray,
        frames: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step 6 for the frames where ``frames`` is True; the others are returned unchanged."""
        ...

    def final_heading(
        self, x: np.ndarray, y: np.ndarray, phi: np.ndarray, support: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Heading of eq. 7.33 (mean of eq. 7.29 at the refined position) and residual RMS."""
        ...


def run_rbl(kernels: Kernels, triplets: np.ndarray, opts: RblOptions, stop_early: bool):
    """Steps 1-6 of §7.2 over ``kernels``; returns the final :class:`Hypotheses`."""
    h = kernels.search(triplets, stop_early)
    x, y, phi, support = h.x, h.y, h.phi, h.support
    if opts.refine != "none":
        x, y, phi = kernels.refine(opts.refine, x, y, phi, support, h.valid)
        if opts.reclassify:
            again = kernels.supporters(x, y, phi)
            changed = h.valid & (again.sum(axis=1) >= 3) & np.any(again != support, axis=1)
            if np.any(changed):
                x, y, phi = kernels.refine(opts.refine, x, y, phi, again, changed)
                support = np.where(changed[:, None], again, support)
    phi, rms = kernels.final_heading(x, y, phi, support)
    return Hypotheses(x, y, phi, support, h.valid, h.any_triplet, rms)
