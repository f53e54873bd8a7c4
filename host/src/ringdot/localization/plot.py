"""Map of a localisation run: beacons, the true path and the estimated poses coloured by their 2D
error (plain without ground truth). matplotlib is imported only when a map is drawn.

:func:`plot_map` writes the PNG atomically; :class:`MapPlotSink` is the same as a run's sink (it
keeps the pose records and draws the map when the run ends). Scene details that only a scenario
knows (walls, racks, mirror images) come in through ``draw_scene``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ringdot.fileio import atomic_output, commit, discard, temp_beside
from ringdot.localization.evaluation import TruthPoses
from ringdot.localization.localizer import FrameResult
from ringdot.site import Site


def render_map(
    site: Site,
    records: Sequence[Mapping[str, Any]],
    truth: TruthPoses | None = None,
    *,
    title: str = "",
    draw_scene: Callable[[Any], None] | None = None,
    highlight_ids: set[int] | frozenset[int] = frozenset(),
    beacon_notes: Mapping[int, str] | None = None,
) -> Any:
    """The map as a matplotlib figure (the caller closes it).

    ``draw_scene(ax)`` draws under the beacons; ``highlight_ids`` are drawn red (e.g. a beacon that
    is hidden for a while); ``beacon_notes`` adds text to a beacon's label.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 7.2))
    if draw_scene is not None:
        draw_scene(ax)
    pos = site.positions()
    colors = ["tab:red" if b.id in highlight_ids else "k" for b in site.beacons]
    ax.scatter(pos[:, 0], pos[:, 1], marker="^", c=colors, s=60, label="beacons", zorder=3)
    for b in site.beacons:
        label = f"{b.id}\n{b.position[2]:.1f} m"
        if beacon_notes and b.id in beacon_notes:
            label += f" ({beacon_notes[b.id]})"
        ax.annotate(label, b.position[:2], xytext=(5, 4), textcoords="offset points", fontsize=7)
    if truth:
        tt = np.array([truth[f] for f in sorted(truth)])
        ax.plot(tt[:, 0], tt[:, 1], "-", color="k", lw=1.2, label="true path", zorder=2)
        ax.plot(*tt[0, :2], "o", color="tab:green", ms=7, zorder=5, label="start")
        ax.plot(*tt[-1, :2], "s", color="tab:red", ms=6, zorder=5, label="end")
    est = [(r["frame"], r["x"], r["y"]) for r in records if r.get("x") is not None and r.get("y")]
    if est:
        e = np.array(est, dtype=float)
        if truth:
            err = np.array(
                [
                    math.hypot(x - truth[int(f)][0], y - truth[int(f)][1])
                    if int(f) in truth
                    else np.nan
                    for f, x, y in est
                ]
            )
            finite = err[np.isfinite(err)]
            top = max(1.0, 100 * float(np.percentile(finite, 99))) if len(finite) else 1.0
            sc = ax.scatter(
                e[:, 1],
                e[:, 2],
                c=100 * err,
                cmap="viridis",
                vmin=0.0,
                vmax=top,
                s=6,
                zorder=4,
                label="estimate",
            )
            cb = fig.colorbar(sc, ax=ax, shrink=0.6, location="bottom", pad=0.08, extend="max")
            cb.set_label("2D error [cm] (colour scale to the 99th percentile)")
        else:
            ax.plot(e[:, 1], e[:, 2], ".", ms=3, color="tab:blue", label="estimate", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.8)
    fig.tight_layout()
    return fig


def _save_png(fig: Any, tmp: Path) -> None:
    import matplotlib.pyplot as plt

    try:
        fig.savefig(str(tmp), dpi=110, format="png")
    finally:
        plt.close(fig)


def plot_map(
    path: str | Path,
    site: Site,
    records: Sequence[Mapping[str, Any]],
    truth: TruthPoses | None = None,
    **options: Any,
) -> None:
    """Write :func:`render_map` (same options) to a PNG atomically."""
    fig = render_map(site, records, truth, **options)
    with atomic_output(path, ".png") as tmp:
        _save_png(fig, tmp)


class MapPlotSink:
    """A run's map PNG: collects the pose records, draws when the run ends (:func:`render_map`)."""

    def __init__(
        self, path: str | Path, site: Site, truth: TruthPoses | None = None, **options: Any
    ) -> None:
        self.path = Path(path)
        self.site = site
        self.truth = truth
        self.options = options
        self.records: list[dict[str, Any]] = []
        self._tmp: Path | None = temp_beside(self.path, ".png")  # fails now, not after the run

    def write(self, result: FrameResult) -> None:
        self.records.append(result.record())

    def close(self) -> None:
        if self._tmp is None:
            return
        tmp, self._tmp = self._tmp, None
        try:
            _save_png(render_map(self.site, self.records, self.truth, **self.options), tmp)
            commit(tmp, self.path)
        except BaseException:
            discard(tmp)
            raise

    def abort(self) -> None:
        if self._tmp is not None:
            discard(self._tmp)
            self._tmp = None
