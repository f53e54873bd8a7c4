"""Plots of the positioning tools are saved through the package's one atomic writer."""

from ringdot.fileio import save_figure as save_figure_atomic

__all__ = ["save_figure_atomic"]
