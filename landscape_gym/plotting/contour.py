"""Slices drawn as filled contours: one panel, a contour + surface figure, and grids of panels.

Holds:

- :func:`draw_contour`: one slice into a given axes: filled contours on a linear, log or symlog colour scale,
  the colour bar labelled with the quantity, its sense and its scale, the axes labelled, the extent in the title,
  the center (named for what it is) and the best grid point marked.
- :func:`landscape_figure`: contour (left) and 3D surface (right) of one slice, with a marker legend.
- :func:`slice_figure`: one slice of a run: :func:`landscape_figure`, or the contours alone (what TensorBoard's
  image card, about 330 px wide, shows legibly; the TensorBoard writer draws its images so).
- :func:`landscape_grid_figure`: rows x columns of panels (Fig. 2, 5–10, 20–22 style), optionally sharing
  colours (``share_color=``: by row, by column, over every panel, or a :class:`ColorMapping` per panel), with an
  optional bottom row of Hessian heatmaps and one marker legend.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from landscape_gym.common.deprecation import warn_deprecated
from landscape_gym.common.validation import check_bool, check_choice, check_int, check_number, check_pair
from landscape_gym.grid.landscape import Landscape, check_landscape
from landscape_gym.plotting import style
from landscape_gym.plotting.hessian import draw_hessian
from landscape_gym.plotting.scales import SCALES, ColorMapping
from landscape_gym.plotting.style import (
    center_label,
    cmap_name,
    colorbar_ticks,
    extent_text,
    fold_offset,
    mark_best,
    mark_center,
    mark_other,
    marker_handles,
    new_figure,
    style_axes,
    styled,
    value_label,
    wrap_label,
)

__all__ = ["SHARE_COLOR", "draw_contour", "landscape_figure", "landscape_grid_figure", "slice_figure"]

SHARE_COLOR: tuple[Any, ...] = (False, True, "row", "column")
"""The named ways of ``share_color`` of :func:`landscape_grid_figure`: none, every panel, per row, per column
(besides a grid of :class:`ColorMapping`, one per panel)."""

ALPHA_LABEL = r"$\alpha$ (along $\mathbf{u}$)"
BETA_LABEL = r"$\beta$ (along $\mathbf{v}$)"


def _scale_of(scale: str, log: bool | None) -> str:
    if log is not None:  # the 0.1 spelling, deprecated: log=True is scale="log"
        warn_deprecated("`log=` of the contour figures", '`scale="log"` (or "linear", "symlog", "auto")',
                        skip_files=(__file__, style.__file__))
        return "log" if log else scale
    return check_choice(scale, "scale", SCALES)


def draw_contour(ax: Any, landscape: Landscape, *, levels: int = 20, scale: str = "linear", log: bool | None = None,
                 colorbar: bool = True, title: str | None = None, mark: bool = True,
                 color_limits: tuple[float, float] | None = None, mapping: ColorMapping | None = None,
                 center: str | None = None, show_extent: bool = True) -> Any:
    """Filled contours of ``landscape`` in ``ax``; returns the contour set (None when no value is finite).

    Args:
        scale: ``"linear"``, ``"log"`` (the gap to the best value on a log scale: a valley whose walls climb by
            decades), ``"symlog"`` or ``"auto"`` (log where the gaps span more than two decades);
            ``log=True`` (deprecated, goes in 0.3) is ``scale="log"``.
        color_limits: ``(lo, hi)`` in the units shown (gaps for ``"log"``): slices drawn with the same limits
            share their colours; values outside take the colour of the nearest limit.
        mapping: a :class:`ColorMapping` built over several slices (overrides ``scale``/``color_limits``).
        center: what the center is (a key of :data:`~landscape_gym.plotting.style.CENTER_LABELS` or a text);
            when None, ``landscape.metadata["center"]``.
        show_extent: add the slice's extent ("±0.5") to the title.
    """
    if mapping is None:
        mapping = ColorMapping.over([landscape], _scale_of(scale, log), levels=levels, color_limits=color_limits)
    name = center_label(landscape, center)
    a, b = np.meshgrid(landscape.alpha, landscape.beta, indexing="ij")
    cs = None
    if np.isfinite(landscape.values).any():
        shown = np.ma.masked_invalid(mapping.shown(landscape))
        cmap = colormaps[cmap_name(landscape.sense)]
        cs = ax.contourf(a, b, shown, levels=mapping.levels, norm=mapping.norm, cmap=cmap, extend=mapping.extend)
        ax.contour(a, b, shown, levels=mapping.levels, norm=mapping.norm, colors="k", linewidths=0.25, alpha=0.35)
    else:
        ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
    if mark:
        mark_center(ax, name)
        if cs is not None:
            mark_best(ax, *landscape.best_offset)
    ax.set_xlabel(ALPHA_LABEL)
    ax.set_ylabel(BETA_LABEL)
    ax.set_aspect("equal", adjustable="box")
    style_axes(ax)
    parts = [p for p in (title, extent_text(landscape.alpha, landscape.beta) if show_extent else None) if p]
    if parts:
        ax.set_title(", ".join(parts))
    if colorbar and cs is not None:
        cb = ax.figure.colorbar(cs, ax=ax, fraction=0.046, pad=0.04)
        cb.ax.tick_params(labelsize=8)
        colorbar_ticks(cb, mapping.scale)
        fold_offset(cb.ax.yaxis, wrap_label(value_label(landscape.label, landscape.sense, mapping.scale)))
        cb.ax.yaxis.label.set_size(8)
    return cs


@styled
def landscape_figure(landscape: Landscape, title: str | None = None, *, scale: str = "linear",
                     log: bool | None = None, size: tuple[float, float] = (10.0, 4.4), dpi: int = 100,
                     color_limits: tuple[float, float] | None = None, center: str | None = None) -> Figure:
    """Contour (left) and 3D surface (right) of one slice, with a legend of the markers.

    ``color_limits=(lo, hi)`` fixes the colour scale of both panels and the height axis of the surface (widened
    to the slice's own range when a value lies outside), so figures of different slices with the same limits
    can be compared colour for colour (:class:`~landscape_gym.plotting.color_scale.RunColorLimits` gives such limits
    for a run). Default: the slice's own range. The surface's height is in the colour scale's units (log10 of the
    gap with ``scale="log"``).
    """
    check_landscape(landscape)
    for name, text in (("title", title), ("center", center)):
        if text is not None and not isinstance(text, str):
            raise TypeError(f"`{name}` should be None or a str. Received {text!r}")
    log = None if log is None else check_bool(log, "log")
    size = check_pair(size, "size", lambda v, n: check_number(v, n, low=0, low_open=True))
    dpi = check_int(dpi, "dpi", low=1)
    mapping = ColorMapping.over([landscape], _scale_of(scale, log), color_limits=color_limits)
    fig = new_figure(*size, dpi=dpi)
    ax = fig.add_subplot(1, 2, 1)
    draw_contour(ax, landscape, mapping=mapping, center=center)
    ax.legend(handles=marker_handles(center_label(landscape, center)), loc="upper right", framealpha=0.75,
              fontsize=8)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    a, b = np.meshgrid(landscape.alpha, landscape.beta, indexing="ij")
    shown = mapping.shown(landscape)
    finite = np.isfinite(shown)
    if finite.any():
        fill = np.where(finite, shown, np.nanmin(shown) if landscape.sense == "max" else np.nanmax(shown))
        colors = colormaps[cmap_name(landscape.sense)](mapping.norm(fill))
        z = np.log10(shown) if mapping.scale == "log" else shown
        ax3.plot_surface(a, b, np.where(finite, z, np.nan), facecolors=colors, rstride=1, cstride=1, linewidth=0,
                         antialiased=False, shade=False)
        lo, hi = mapping.levels[0], mapping.levels[-1]
        zlo, zhi = (np.log10(lo), np.log10(hi)) if mapping.scale == "log" else (lo, hi)
        ax3.set_zlim(min(zlo, float(np.nanmin(z))), max(zhi, float(np.nanmax(z))))
        zlabel = (f"log$_{{10}}$ gap to best {landscape.label}" if mapping.scale == "log" else landscape.label)
        ax3.set_zlabel(zlabel, fontsize=8)
    ax3.set_xlabel(r"$\alpha$", fontsize=8)
    ax3.set_ylabel(r"$\beta$", fontsize=8)
    ax3.tick_params(labelsize=8)
    ax3.xaxis.set_major_locator(MaxNLocator(4))
    ax3.yaxis.set_major_locator(MaxNLocator(4))
    ax3.view_init(elev=35, azim=-60)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


@styled
def slice_figure(landscape: Landscape, title: str | None = None, *, surface: bool = True, scale: str = "linear",
                 size: tuple[float, float] | None = None, dpi: int = 100,
                 color_limits: tuple[float, float] | None = None) -> Figure:
    """One slice as a figure: :func:`landscape_figure` (contours and 3D surface, default 8 x 3.6 in), or with
    ``surface=False`` the contours alone with the marker legend (default 8.4 x 6.4 in: at 100 dpi 840 px wide,
    what TensorBoard's image cards show when enlarged and its Images tab at its own size).

    ``title`` may hold several lines (``\\n``); with ``surface=False`` each is wrapped to the figure's width, so
    none is clipped, and the extent is not repeated above the axes (say it in the title, as the TensorBoard
    writer does). ``scale`` and ``color_limits`` as in :func:`draw_contour`; the center is named from
    ``landscape.metadata["center"]``.
    """
    if surface:
        return landscape_figure(landscape, title, scale=scale, size=size or (8.0, 3.6), dpi=dpi,
                                color_limits=color_limits)
    width, height = size or (8.4, 6.4)
    fig = new_figure(width, height, dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    draw_contour(ax, landscape, scale=scale, color_limits=color_limits, show_extent=not title)
    ax.legend(handles=marker_handles(center_label(landscape)), loc="upper right", framealpha=0.75, fontsize=9)
    if title:
        fig.suptitle(fit_lines(title, width, fontsize=10), fontsize=10, x=0.02, ha="left")
    fig.tight_layout()
    return fig


def fit_lines(text: str, width_in: float, fontsize: float = 10) -> str:
    """``text`` with each line wrapped to ``width_in`` inches at ``fontsize`` points (about 0.55 em a character,
    a little margin kept), so a figure's title is never cut at its edges.

    Example:
        >>> fit_lines("a " * 40, 2.0).count("\\n") > 0
        True
    """
    chars = max(10, int((width_in - 0.3) * 72 / (0.55 * fontsize)))
    return "\n".join(textwrap.fill(line, chars) or line for line in str(text).split("\n"))


def _share_groups(landscapes: Sequence[Sequence[Landscape | None]], share: Any) -> dict[tuple[int, int], Any]:
    """Which panels share a mapping: a key per panel (None: its own)."""
    keys = {}
    for i, row in enumerate(landscapes):
        for j, _ in enumerate(row):
            keys[i, j] = {True: "all", "row": ("row", i), "column": ("column", j)}.get(share)
    return keys


_SHARE_COLOR_TEXT = (f"one of {list(SHARE_COLOR)} or a grid of ColorMapping, one per panel (rows x columns of "
                     "`landscapes`; None: the panel's own scale)")


def _is_grid(value: Any) -> bool:
    return not isinstance(value, str) and isinstance(value, Sequence | np.ndarray)


def _mapping_grid(landscapes: Sequence[Sequence[Landscape | None]], share_color: Any
                  ) -> dict[tuple[int, int], ColorMapping | None]:
    """``share_color`` given as a grid: each drawn panel's entry (those of empty panels are not read and may be
    left out)."""
    cols = max(len(r) for r in landscapes)
    if len(share_color) != len(landscapes):
        raise ValueError(f"`share_color` as a grid should have one row per row of `landscapes` ({len(landscapes)}). "
                         f"Received {len(share_color)} rows")
    out: dict[tuple[int, int], ColorMapping | None] = {}
    for i, row in enumerate(landscapes):
        entries = share_color[i]
        if not _is_grid(entries) or len(entries) > cols:
            raise ValueError(f"`share_color` row {i} should hold one entry per panel ({cols} columns). "
                             f"Received {entries!r}")
        for j, ls in enumerate(row):
            if ls is not None and j >= len(entries):
                raise ValueError(f"`share_color` has no entry for panel ({i}, {j}): give a ColorMapping or None")
            given = entries[j] if ls is not None else None
            if given is not None and not isinstance(given, ColorMapping):
                raise ValueError(f"`share_color` should be {_SHARE_COLOR_TEXT}. Received {type(given).__name__} "
                                 f"for panel ({i}, {j})")
            out[i, j] = given
    return out


def _legend(fig: Figure, panels: list[Landscape], center: str | None, other: bool) -> None:
    """One marker legend under the grid: the center's name (every name when the panels' centers differ)."""
    names = list(dict.fromkeys(center_label(ls, center) for ls in panels))
    name = names[0] if len(names) == 1 else "slice center: " + " or ".join(names)
    fig.legend(handles=marker_handles(name, other=other), loc="lower center", ncol=3, frameon=False)


def _share_color(share_color: Any, mappings: Any) -> Any:
    """``share_color``, or the grid of the deprecated ``mappings`` (refused together with a ``share_color``)."""
    if mappings is None:
        return share_color
    if share_color is not False:
        raise ValueError("landscape_grid_figure() got `mappings` (deprecated: `share_color` as a grid of ColorMapping) "
                         "and `share_color`: give `share_color` only")
    warn_deprecated("`mappings=` of landscape_grid_figure()", "`share_color=` (a grid of ColorMapping, one per panel)",
                    since="0.3", skip_files=(__file__, style.__file__))
    return mappings


def _panel_mappings(landscapes: Sequence[Sequence[Landscape | None]], share_color: Any, scales: Sequence[str],
                    levels: int) -> dict[tuple[int, int], ColorMapping | None]:
    """Each panel's colour mapping: its entry of ``share_color`` when that is a grid, else the one its
    ``share_color`` group shares (built over the group's slices on the row's scale), else None (the panel's own)."""
    if _is_grid(share_color):
        return _mapping_grid(landscapes, share_color)
    if share_color not in SHARE_COLOR:
        raise ValueError(f"`share_color` should be {_SHARE_COLOR_TEXT}. Received {share_color!r}")
    keys = _share_groups(landscapes, share_color)
    groups: dict[Any, list[Landscape]] = {}
    for (i, j), key in keys.items():
        member = landscapes[i][j]
        if key is not None and member is not None:
            groups.setdefault((key, scales[i]), []).append(member)
    shared = {k: ColorMapping.over(v, k[1], levels=levels) for k, v in groups.items()}
    return {(i, j): None if key is None else shared.get((key, scales[i])) for (i, j), key in keys.items()}


def _hessian_row(fig: Figure, hessians: Sequence[np.ndarray | None], hessian_titles: Sequence[str] | None,
                 rows: int, cols: int) -> None:
    """The bottom row of a grid figure: one symlog Hessian heatmap per column (None: an empty panel)."""
    for j, h in enumerate(hessians):
        ax = fig.add_subplot(rows + 1, cols, rows * cols + j + 1)
        if h is None:
            ax.axis("off")
            continue
        draw_hessian(ax, h, title=None if hessian_titles is None else hessian_titles[j])


@styled
def landscape_grid_figure(landscapes: Sequence[Sequence[Landscape | None]], *,
                          row_labels: Sequence[str] | None = None, col_labels: Sequence[str] | None = None,
                          titles: Sequence[Sequence[str | None]] | None = None,
                          hessians: Sequence[np.ndarray | None] | None = None,
                          hessian_titles: Sequence[str] | None = None, title: str | None = None,
                          scale: str | Sequence[str] = "linear", log: bool | None = None, panel: float = 2.7,
                          share_color: bool | str | Sequence[Sequence[ColorMapping | None]] = False,
                          center: str | None = None, levels: int = 20,
                          mappings: Sequence[Sequence[ColorMapping | None]] | None = None,
                          marks: Sequence[Sequence[Sequence[Sequence[float]]]] | None = None) -> Figure:
    """A grid of contour panels; ``hessians`` adds a bottom row of symlog heatmaps, one per column.

    Args:
        landscapes: rows of slices (None: an empty panel).
        row_labels, col_labels: text left of each row and above each column; ``titles`` per panel (below the
            column label), each followed by the panel's extent.
        scale: one scale for all panels or one per row (see :func:`draw_contour`).
        share_color: ``True`` (one colour scale over every panel), ``"row"``, ``"column"`` or ``False`` (each
            panel its own): panels that share a scale compare colour for colour. Shared panels must have one sense.
            Or a grid of :class:`ColorMapping`, one per panel (rows x columns of ``landscapes``; None: the panel's
            own scale; an empty panel's entry may be left out), so that panels of different figures or chosen
            groups of panels share colours (build one mapping over the slices of a group).
        mappings: deprecated (since 0.3, goes in 0.4): ``share_color`` as a grid of :class:`ColorMapping`.
        marks: per panel, points ``(α, β, ...)`` of other local optima, drawn as small white dots.
        center: what the centers are (default: each slice's ``metadata["center"]``); one marker legend is drawn
            under the grid.
    """
    share_color = _share_color(share_color, mappings)
    rows, cols = len(landscapes), max(len(r) for r in landscapes)
    scales = [scale] * rows if isinstance(scale, str) else list(scale)
    if len(scales) != rows:
        raise ValueError(f"`scale` should be one scale or one per row ({rows}). Received {scale!r}")
    scales = [_scale_of(s, log) for s in scales]
    panel_mappings = _panel_mappings(landscapes, share_color, scales, levels)
    extra = 1 if hessians is not None else 0
    # At least 6.5 in wide: the title and the marker legend of one- or two-column grids fit.
    fig = new_figure(max(panel * cols + 0.9, 6.5), panel * (rows + extra) + 1.1)
    drawn, other = [], False
    for i, row in enumerate(landscapes):
        for j, ls in enumerate(row):
            ax = fig.add_subplot(rows + extra, cols, i * cols + j + 1)
            if ls is None:
                ax.axis("off")
                continue
            drawn.append(ls)
            head = [col_labels[j]] if i == 0 and col_labels is not None else []
            panel_title = titles[i][j] if titles is not None else None
            head += [panel_title] if panel_title else []
            draw_contour(ax, ls, levels=levels, scale=scales[i], center=center, mapping=panel_mappings[i, j],
                         title="\n".join(head) or None)
            points = list(marks[i][j]) if marks is not None else []
            for point in points:
                mark_other(ax, float(point[0]), float(point[1]))
            other = other or len(points) > 0
            if row_labels is not None and all(p is None for p in row[:j]):  # the row's first drawn panel
                ax.set_ylabel(f"{row_labels[i]}\n{ax.get_ylabel()}")
    _hessian_row(fig, hessians or [], hessian_titles, rows, cols)
    if title:
        fig.suptitle(title)
    if drawn:
        _legend(fig, drawn, center, other)
    fig.tight_layout(rect=(0, 0.05 if drawn else 0, 1, 1))
    return fig
