"""Figures of landscapes, in one style: contours and surfaces, Hessian heatmaps, curves, TensorBoard data.

Modules:

- :mod:`~landscape_gym.plotting.style`: the one figure style (200-dpi files, 8-pt ticks, mathtext, colour maps
  where bright is better, the center and best-point markers and their legend, colour-bar labels with the
  quantity and its sense, axis offsets folded into labels).
- :mod:`~landscape_gym.plotting.scales`: values to colours, linear, log (of the gap to the best value) or
  symlog, over one slice or shared by many (:class:`ColorMapping`, the one colour-scale type).
- :mod:`~landscape_gym.plotting.color_scale`: colour limits, the ``(lo, hi)`` mappings are built with; a run's
  limits over time (:class:`RunColorLimits`, ``color_limits=`` of the training hooks).
- :mod:`~landscape_gym.plotting.contour`: :func:`draw_contour`, :func:`landscape_figure` (contour + 3D
  surface), :func:`slice_figure` (a run's slice; the contours alone for TensorBoard),
  :func:`landscape_grid_figure` (Fig. 2, 5–10, 20–22 style grids; ``share_color=`` shares colours by row, by
  column, over every panel, or per panel as a grid of :class:`ColorMapping`).
- :mod:`~landscape_gym.plotting.hessian`: :func:`draw_hessian` / :func:`hessian_figure` (symlog heatmaps).
- :mod:`~landscape_gym.plotting.curves`: :func:`kappa_curve_figure`, :func:`curve_figure`, :func:`band_figure`.
- :mod:`~landscape_gym.plotting.export`: :func:`save_figure` (PNG, atomically), :func:`figure_to_array`
  (TensorBoard images), :func:`mesh_data` (TensorBoard's mesh viewer).

Figures are built with ``matplotlib.figure.Figure`` on the Agg canvas, never pyplot, so they work headless, in
worker threads and inside training callbacks.

``ColorScale``, the earlier name of :class:`RunColorLimits`, is a deprecated alias (since 0.3, goes in 0.4).
"""

from __future__ import annotations

from landscape_gym.common.deprecation import renamed_attributes
from landscape_gym.plotting.color_scale import RunColorLimits
from landscape_gym.plotting.contour import (
    SHARE_COLOR,
    draw_contour,
    landscape_figure,
    landscape_grid_figure,
    slice_figure,
)
from landscape_gym.plotting.curves import Band, band_figure, curve_figure, kappa_curve_figure
from landscape_gym.plotting.diagnostics import diagnostics_figure, draw_diagnostic
from landscape_gym.plotting.export import figure_to_array, mesh_data, save_figure
from landscape_gym.plotting.hessian import draw_hessian, hessian_figure
from landscape_gym.plotting.lines import line_figure
from landscape_gym.plotting.path import draw_path, path_figure, path_image
from landscape_gym.plotting.scales import SCALES, ColorMapping, choose_scale
from landscape_gym.plotting.style import (
    CENTER_LABELS,
    SAVE_DPI,
    SCREEN_DPI,
    center_label,
    new_figure,
    style_context,
    styled,
    value_label,
)

__all__ = [
    "CENTER_LABELS",
    "SAVE_DPI",
    "SCALES",
    "SCREEN_DPI",
    "SHARE_COLOR",
    "Band",
    "ColorMapping",
    "RunColorLimits",
    "band_figure",
    "center_label",
    "choose_scale",
    "curve_figure",
    "diagnostics_figure",
    "draw_contour",
    "draw_diagnostic",
    "draw_hessian",
    "draw_path",
    "figure_to_array",
    "hessian_figure",
    "kappa_curve_figure",
    "landscape_figure",
    "landscape_grid_figure",
    "line_figure",
    "mesh_data",
    "new_figure",
    "path_figure",
    "path_image",
    "save_figure",
    "slice_figure",
    "style_context",
    "styled",
    "value_label",
]


__getattr__ = renamed_attributes(
    __name__, {"ColorScale": (RunColorLimits, "landscape_gym.plotting.RunColorLimits (the same class)")}, since="0.3")
