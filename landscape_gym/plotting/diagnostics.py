"""A slice next to its per-point diagnostics: where episodes terminate, how long they run, how noisy the means are.

Holds:

- :func:`draw_diagnostic`: one statistic of ``landscape.diagnostics``
  (:data:`~landscape_gym.objectives.diagnostics.LABELS`) on the slice's plane, one cell per grid point, with the slice's
  axes, extent, center and best point.
- :func:`diagnostics_figure`: the slice's contours (:func:`~landscape_gym.plotting.contour.draw_contour`) and
  side panels of the chosen statistics on the same plane, each with a colour bar labelled with the quantity
  and its unit, and one marker legend under the figure.

The statistics have no better or worse direction, so they are drawn in a colour map of their own (cividis,
bright is more); the termination fraction always spans [0, 1]. Grey cells have no statistic (NaN: a point not
evaluated, or a spread that one episode cannot measure).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from landscape_gym.common.validation import check_choice, check_number
from landscape_gym.grid.landscape import Landscape
from landscape_gym.objectives.diagnostics import LABELS
from landscape_gym.plotting.contour import ALPHA_LABEL, BETA_LABEL, draw_contour
from landscape_gym.plotting.scales import SCALES
from landscape_gym.plotting.style import (
    center_label,
    colorbar_ticks,
    extent_text,
    fold_offset,
    mark_best,
    mark_center,
    marker_handles,
    new_figure,
    style_axes,
    styled,
    wrap_label,
)

__all__ = ["DIAGNOSTIC_CMAP", "NO_VALUE_COLOR", "diagnostics_figure", "draw_diagnostic"]

DIAGNOSTIC_CMAP = "cividis"
"""Colour map of the statistics (bright is more; no sense of better)."""
NO_VALUE_COLOR = "0.82"
"""Colour of grid cells without a statistic (NaN)."""


def _limits(name: str, data: np.ndarray) -> tuple[float, float]:
    if name == "terminated":
        return 0.0, 1.0
    lo, hi = float(np.min(data)), float(np.max(data))
    if name in ("std", "stderr"):  # spreads from zero
        lo = min(lo, 0.0)
    if hi - lo <= 1e-12 * max(abs(hi), 1.0):  # a constant panel: a unit-wide bar around it
        lo, hi = (0.0, 1.0) if hi == 0 else (hi - 0.5 * abs(hi), hi + 0.5 * abs(hi))
    return lo, hi


def draw_diagnostic(ax: Any, landscape: Landscape, name: str, *, colorbar: bool = True, title: str | None = None,
                    mark: bool = True, center: str | None = None) -> Any:
    """Statistic ``name`` of ``landscape.diagnostics`` in ``ax``, one cell per grid point; returns the mesh.

    Axes, aspect and extent are those of :func:`~landscape_gym.plotting.contour.draw_contour` (α along u, β along
    v, the grid's range); the colour bar names the statistic and its unit
    (:data:`~landscape_gym.objectives.diagnostics.LABELS`). ``mark`` draws the slice's center and best value (of
    ``landscape.values``). ``title`` defaults to the statistic's name; the extent is appended.
    """
    if name not in landscape.diagnostics:
        raise ValueError(f"`name` should be one of the landscape's diagnostics {sorted(landscape.diagnostics)}. "
                         f"Received {name!r}")
    quantity, unit = LABELS.get(name, (name, ""))
    data = landscape.diagnostics[name]
    finite = np.isfinite(data)
    ax.set_facecolor(NO_VALUE_COLOR)
    mesh = None
    if finite.any():
        lo, hi = _limits(name, data[finite])
        a, b = np.meshgrid(landscape.alpha, landscape.beta, indexing="ij")
        mesh = ax.pcolormesh(a, b, np.ma.masked_invalid(data), shading="nearest", cmap=colormaps[DIAGNOSTIC_CMAP],
                             vmin=lo, vmax=hi, rasterized=True)
    else:
        why = "one episode per point:\nno spread to measure" if name in ("std", "stderr") else "no finite values"
        ax.text(0.5, 0.75, why, ha="center", va="center", transform=ax.transAxes, fontsize=8)
    ax.set_xlim(float(landscape.alpha[0]), float(landscape.alpha[-1]))
    ax.set_ylim(float(landscape.beta[0]), float(landscape.beta[-1]))
    if mark:
        mark_center(ax, center_label(landscape, center))
        if np.isfinite(landscape.values).any():
            mark_best(ax, *landscape.best_offset)
    ax.set_xlabel(ALPHA_LABEL)
    ax.set_ylabel(BETA_LABEL)
    ax.set_aspect("equal", adjustable="box")
    style_axes(ax)
    ax.set_title(f"{title or quantity}, {extent_text(landscape.alpha, landscape.beta)}")
    if colorbar:  # an empty panel keeps the room of its bar, so that the panels line up
        cmap = colormaps[DIAGNOSTIC_CMAP]
        cb = ax.figure.colorbar(mesh or ScalarMappable(cmap=cmap), ax=ax, fraction=0.046, pad=0.04)
        cb.ax.set_visible(mesh is not None)
        cb.ax.tick_params(labelsize=8)
        colorbar_ticks(cb, "linear")
        fold_offset(cb.ax.yaxis, wrap_label(f"{quantity} ({unit})" if unit else quantity, width=30))
        cb.ax.yaxis.label.set_size(8)
    return mesh


@styled
def diagnostics_figure(landscape: Landscape, panels: Sequence[str] = ("length", "terminated", "stderr"), *,
                       scale: str = "linear", title: str | None = None, panel: float = 3.3,
                       center: str | None = None) -> Figure:
    """The slice (contours, left) and one side panel per statistic of ``panels``, on the same plane.

    Args:
        landscape: a landscape with ``diagnostics`` (a policy or trajectory landscape).
        panels: names of :data:`~landscape_gym.objectives.diagnostics.POINT_STATISTICS` present in
            ``landscape.diagnostics`` (``"length"``, ``"terminated"``, ``"std"``, ``"stderr"``, ``"steps"``).
        scale: the slice's colour scale (see :func:`~landscape_gym.plotting.contour.draw_contour`).
        title: the figure's title. ``panel``: the width of one panel in inches.
        center: what the slice's center is (default ``landscape.metadata["center"]``).

    Returns a figure; :func:`~landscape_gym.plotting.export.save_figure` writes it at 200 dpi.
    """
    if not landscape.diagnostics:
        raise ValueError("`landscape` has no per-point diagnostics (only policy and trajectory landscapes "
                         "evaluated since they are recorded carry them)")
    if isinstance(panels, str):
        panels = (panels,)
    panels = list(panels)
    allowed = tuple(landscape.diagnostics)
    if not panels:
        raise ValueError(f"`panels` should name at least one of {list(allowed)}. Received []")
    for name in panels:
        check_choice(name, "panels", allowed)
    check_choice(scale, "scale", SCALES)
    panel = check_number(panel, "panel", low=0, low_open=True)
    n = 1 + len(panels)
    fig = new_figure(panel * n + 0.4, panel * 0.78 + (1.0 if title else 0.8))
    ax = fig.add_subplot(1, n, 1)
    draw_contour(ax, landscape, scale=scale, center=center, title=landscape.label)
    nan = False
    for i, name in enumerate(panels):
        draw_diagnostic(fig.add_subplot(1, n, i + 2), landscape, name, center=center)
        nan = nan or bool(np.isnan(landscape.diagnostics[name]).any())
    handles: list[Artist] = [*marker_handles(center_label(landscape, center))]
    if nan:
        handles.append(Patch(facecolor=NO_VALUE_COLOR, edgecolor="0.5", label="no statistic (NaN)"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig
