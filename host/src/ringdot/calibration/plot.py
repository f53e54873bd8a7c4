"""Plots of a calibration: reprojection residuals before and after, on the image and as a
histogram; for survey refinement, the moved beacons."""

from __future__ import annotations

import os

import numpy as np

from ringdot.fileio import save_figure


def plot_camera_calibration(cal, path: str | os.PathLike) -> None:
    """Residual vectors (x50) over the image before/after, and the residual histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cam = cal.initial
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    for ax, res, title in (
        (axes[0], cal.residual_before, f"input camera: RMS {cal.rms_before:.2f} px"),
        (axes[1], cal.residual_after, f"refined: RMS {cal.rms_after:.2f} px"),
    ):
        ax.quiver(
            cal.uv[:, 0], cal.uv[:, 1], res[:, 0], -res[:, 1], np.hypot(res[:, 0], res[:, 1]),
            angles="xy", scale_units="xy", scale=1 / 50.0, width=0.003, cmap="viridis",
        )  # fmt: skip
        ax.set_xlim(0, cam.width)
        ax.set_ylim(cam.height, 0)
        ax.set_aspect("equal")
        ax.set_title(title + " (vectors x50)")
        ax.set_xlabel("u [px]")
        ax.set_ylabel("v [px]")
    nb = np.hypot(*cal.residual_before.T)
    na = np.hypot(*cal.residual_after.T)
    top = float(np.percentile(np.concatenate([nb, na]), 99)) or 1.0
    bins = np.linspace(0, top, 40)
    axes[2].hist(nb, bins, alpha=0.6, label="input camera")
    axes[2].hist(na, bins, alpha=0.6, label="refined")
    axes[2].set_xlabel("reprojection error [px]")
    axes[2].set_ylabel("observations")
    axes[2].legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def plot_survey(result, path: str | os.PathLike) -> None:
    """Beacons seen from above: fixed ones, and each refined one from its site position to the
    estimate, with its 2-sigma ellipse."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    fig, ax = plt.subplots(figsize=(8, 7))
    fixed = np.array([result.site.by_id[i].position for i in result.fixed]).reshape(-1, 3)
    ax.plot(fixed[:, 0], fixed[:, 1], "x", color="k", label="fixed beacons")
    if len(result.path):
        ax.plot(result.path[:, 0], result.path[:, 1], "-", color="tab:blue", lw=0.8, label="drive")
    for b in result.beacons:
        old, new = b.site_position, b.position
        if old is not None:
            ax.annotate("", new[:2], old[:2], arrowprops={"arrowstyle": "->", "color": "tab:red"})
            ax.plot(*old[:2], "o", mfc="none", color="tab:red")
        ax.plot(*new[:2], "o", color="tab:green")
        vals, vecs = np.linalg.eigh(b.covariance[:2, :2])
        angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
        w, h = 4 * np.sqrt(np.maximum(vals[::-1], 0))
        ax.add_patch(Ellipse(new[:2], w, h, angle=angle, fill=False, color="tab:green"))
        ax.annotate(f"{b.id}: {b.shift * 100:.1f} cm" if old is not None else f"{b.id} (new)",
                    new[:2], xytext=(6, 6), textcoords="offset points", fontsize=8)  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("survey refinement: site position -> estimate (2-sigma ellipse)")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
