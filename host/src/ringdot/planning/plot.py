"""The planner's map: expected 2D error over the floor, bad zones, beacons and suggestions."""

from __future__ import annotations

import os

import numpy as np

from ringdot.fileio import save_figure

from .plan import COLLINEAR, POOR, TOO_FEW, Plan

_ZONE_COLOURS = {TOO_FEW: "tab:red", COLLINEAR: "tab:purple", POOR: "tab:orange"}
_ZONE_LABELS = {TOO_FEW: "< 3 beacons", COLLINEAR: "collinear", POOR: "poor geometry"}


def plot_plan(plan: Plan, path: str | os.PathLike) -> None:
    """Write the plan as a PNG (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(9, 9 * len(plan.ys) / max(len(plan.xs), 1) * 0.8 + 1.5))
    step = plan.config.grid_step
    extent = (
        plan.xs[0] - step / 2,
        plan.xs[-1] + step / 2,
        plan.ys[0] - step / 2,
        plan.ys[-1] + step / 2,
    )
    err = plan.grid(plan.coverage.accuracy.error_2d) * 100.0
    shown = np.where(np.isfinite(err), err, np.nan)
    top = max(
        plan.config.max_error * 100.0, float(np.nanmax(shown)) if np.isfinite(shown).any() else 1
    )
    im = ax.imshow(
        shown,
        origin="lower",
        extent=extent,
        cmap="viridis",
        vmin=0,
        vmax=min(top, 3 * plan.config.max_error * 100),
    )
    fig.colorbar(im, ax=ax, label="expected 2D RMS error [cm]", shrink=0.8)
    status = plan.coverage.status
    for code, colour in _ZONE_COLOURS.items():
        rows = np.flatnonzero(status == code)
        if rows.size:
            ax.plot(
                plan.cells[rows, 0],
                plan.cells[rows, 1],
                "s",
                ms=2,
                color=colour,
                alpha=0.6,
                label=f"{_ZONE_LABELS[code]} ({rows.size} cells)",
            )
    for box in plan.obstacles:
        ax.add_patch(
            Rectangle(box.lo[:2], *(box.hi[:2] - box.lo[:2]), fill=False, hatch="//", color="grey")
        )
    ax.plot(plan.beacons[:, 0], plan.beacons[:, 1], "x", color="k", ms=7, label="beacons")
    if plan.suggestions:
        s = np.array([sg.position for sg in plan.suggestions])
        ax.plot(s[:, 0], s[:, 1], "*", color="tab:green", ms=14, mec="k", label="suggested")
        for k, sg in enumerate(plan.suggestions):
            ax.annotate(f"+{k + 1}", sg.position[:2], xytext=(5, 5), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    cov, after = plan.coverage.summary(plan.cell_area), plan.after.summary(plan.cell_area)
    ax.set_title(
        f"bad area {cov['bad_area_m2']:.1f} m² -> {after['bad_area_m2']:.1f} m² with"
        f" {len(plan.suggestions)} suggested beacon(s)"
    )
    ax.legend(loc="best", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
