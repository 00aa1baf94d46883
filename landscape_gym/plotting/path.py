"""An optimizer's path drawn on its slice, each snapshot where it projects and coloured by how far off it lies.

A slice shows two of ``d`` dimensions, so a path drawn on it can look short and close to the center while most
of its length lies off the plane. Here every snapshot is drawn at its exact least-squares projection
(:class:`~landscape_gym.analysis.optimizer_path.PathProjection`) and filled by its off-plane distance, on a grey scale
from white (on the plane) to black (as far off as the farthest snapshot is from the center), with a labelled colour
bar; the full figure adds a panel of the distances against the snapshot index.

Holds:

- :class:`ProjectedPath`: what the figures read of a :class:`~landscape_gym.analysis.optimizer_path.PathProjection`.
- :func:`draw_path`: the path into an axes that holds a slice's contours (line, snapshots, start and end).
- :func:`path_figure`: the slice's contours with the path (left) and the distances per snapshot (right), one
  legend of every marker, the share of the path's variance the plane holds in the title.
- :func:`path_image`: the contours with the path alone, as an RGB array for TensorBoard (440 px wide).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from landscape_gym.grid.landscape import Landscape
from landscape_gym.plotting.contour import draw_contour
from landscape_gym.plotting.export import figure_to_array
from landscape_gym.plotting.style import (
    center_label,
    extent_text,
    fold_offset,
    marker_handles,
    new_figure,
    style_axes,
    styled,
)

__all__ = ["DISTANCE_LABEL", "ProjectedPath", "draw_path", "path_figure", "path_image", "plane_text"]

DISTANCE_LABEL = r"off-plane distance $\|x - (c + \alpha u + \beta v)\|$"
"""Label of the off-plane distance (colour bar and distance axis)."""
DISTANCE_CMAP = "Greys"
"""White on the plane, black as far off as the farthest snapshot is from the center (no hue of viridis)."""


class ProjectedPath(Protocol):
    """What the figures read of a :class:`landscape_gym.analysis.optimizer_path.PathProjection` (the plotting layer
    reads plain data and imports no analysis module)."""

    # Read-only (properties): a frozen dataclass such as PathProjection satisfies the protocol.
    @property
    def alpha(self) -> np.ndarray: ...

    @property
    def beta(self) -> np.ndarray: ...

    @property
    def distance(self) -> np.ndarray: ...

    @property
    def displacement(self) -> np.ndarray: ...

    @property
    def plane(self) -> Any: ...

    @property
    def captured_variance(self) -> float: ...

    @property
    def explained_variance(self) -> tuple[float, float] | None: ...

    @property
    def index(self) -> np.ndarray: ...

    @property
    def reach(self) -> float: ...

    @property
    def off_plane_ratio(self) -> float: ...


_FIELDS = ("alpha", "beta", "distance", "displacement", "plane", "captured_variance", "explained_variance", "index",
           "reach", "off_plane_ratio")

_LINE: dict[str, Any] = {"color": "white", "linewidth": 1.6, "zorder": 3}
_LINE_EDGE: dict[str, Any] = {"color": "black", "linewidth": 2.8, "zorder": 3}
_START: dict[str, Any] = {
    "marker": "^", "color": "white", "markeredgecolor": "black", "markersize": 9, "linestyle": "none", "zorder": 5,
    "markeredgewidth": 1.2,
}
_END: dict[str, Any] = {
    "marker": "s", "color": "white", "markeredgecolor": "black", "markersize": 10, "linestyle": "none", "zorder": 4,
    "markeredgewidth": 1.2,
}


def _check(landscape: Landscape, projection: ProjectedPath) -> None:
    """Refuse a projection onto another plane than the slice's (its points would be drawn in the wrong place)."""
    if not isinstance(landscape, Landscape):
        raise ValueError(f"`landscape` should be a landscape_gym Landscape. Received {type(landscape).__name__}")
    if not all(hasattr(projection, name) for name in _FIELDS):
        raise ValueError("`projection` should be a PathProjection "
                         "(landscape_gym.analysis.optimizer_path.project_path). "
                         f"Received {type(projection).__name__}")
    a, b = landscape.plane, projection.plane
    same = a.dim == b.dim and all(np.allclose(getattr(a, k), getattr(b, k), rtol=1e-9, atol=1e-12)
                                  for k in ("center", "u", "v"))
    if not same:
        raise ValueError("`projection` should be onto the slice's plane (the same center, u and v as "
                         "`landscape.plane`); project the path with project_path(path, landscape.plane)")


def _distance_top(projection: ProjectedPath) -> float:
    """The path's reach (its farthest snapshot from the center): no off-plane distance exceeds it (1 if 0)."""
    top = projection.reach
    return top if top > 0 else 1.0


def _distance_norm(projection: ProjectedPath) -> Normalize:
    """0 to :func:`_distance_top`."""
    return Normalize(0.0, _distance_top(projection))


def plane_text(projection: ProjectedPath) -> str:
    """What the plane holds of the path, for titles: the plane's kind, the share of the path's variance in its span
    (per component for a PCA plane) and the largest off-plane distance as a share of the path's reach.

    >>> from landscape_gym.grid.planes import Plane
    >>> from landscape_gym.analysis.optimizer_path import project_path
    >>> p = Plane(center=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([0, 1.0, 0]), kind="random")
    >>> print(plane_text(project_path(np.array([[2.0, 0, 0], [0, 1.0, 1.0], [0, 0, 0]]), p)))
    random plane: 83.3% of the path's variance
    off the plane by at most 50% of the path's reach
    """
    kind = "PCA" if projection.plane.kind == "pca" else projection.plane.kind
    text = f"{kind} plane: {100 * projection.captured_variance:.3g}% of the path's variance"
    if projection.explained_variance is not None:
        e1, e2 = projection.explained_variance
        text += f" (PC1 {100 * e1:.3g}%, PC2 {100 * e2:.3g}%)"
    share = 100 * projection.off_plane_ratio
    percent = f"{share:.0f}" if share >= 10 else f"{share:.2g}"  # "100", never "1e+02"
    return text + f"\noff the plane by at most {percent}% of the path's reach"


def _path_handles(center: str) -> list[Line2D]:
    """Legend handles: the slice's markers, the path, its start and its end."""
    snap = Line2D([], [], marker="o", markerfacecolor="0.6", markeredgecolor="black", label="snapshot",
                  **{k: v for k, v in _LINE.items() if k != "zorder"})
    return [*marker_handles(center), snap, Line2D([], [], label="start (first snapshot)", **_START),
            Line2D([], [], label="end (last snapshot)", **_END)]


def draw_path(ax: Any, projection: ProjectedPath, *, colorbar: bool = True, marker_size: float = 22.0) -> Any:
    """The path on ``ax`` (which holds the slice's contours): a line through the snapshots in order, each
    snapshot at its projection ``(α, β)`` and filled by its off-plane distance (white 0, black the path's reach),
    the start a triangle, the end a square. With ``colorbar`` a horizontal colour bar of the distance is added
    under the axes. Returns the snapshots' scatter collection.
    """
    a, b = projection.alpha, projection.beta
    ax.plot(a, b, **_LINE_EDGE)
    ax.plot(a, b, **_LINE)
    dots = ax.scatter(a, b, c=projection.distance, cmap=colormaps[DISTANCE_CMAP], norm=_distance_norm(projection),
                      s=marker_size, edgecolors="black", linewidths=0.6, zorder=4)
    ax.plot(a[0], b[0], **_START)
    ax.plot(a[-1], b[-1], **_END)
    if colorbar:
        cb = ax.figure.colorbar(dots, ax=ax, orientation="horizontal", location="bottom", fraction=0.05, pad=0.2,
                                aspect=30)
        cb.ax.tick_params(labelsize=8)
        cb.locator = MaxNLocator(nbins=5)
        cb.update_ticks()
        fold_offset(cb.ax.xaxis, DISTANCE_LABEL)
        cb.ax.xaxis.label.set_size(8)
    return dots


def _distance_panel(ax: Any, projection: ProjectedPath, step_label: str) -> None:
    """Off-plane distance and distance from the center per snapshot (the second is the first's upper bound)."""
    x = projection.index
    ax.plot(x, projection.displacement, color="0.45", linestyle="--", linewidth=1.2,
            label=r"from the center $\|x - c\|$")
    ax.plot(x, projection.distance, color="black", marker="o", markersize=3, linewidth=1.2,
            label=r"off the plane $\|x - (c + \alpha u + \beta v)\|$")
    ax.set_ylim(bottom=0.0, top=1.08 * _distance_top(projection))
    ax.set_xlabel(step_label)
    style_axes(ax)
    fold_offset(ax.yaxis, "distance in parameter space")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title("each snapshot's distances")


@styled
def path_figure(landscape: Landscape, projection: ProjectedPath, title: str | None = None, *,
                scale: str = "auto", levels: int = 20, step_label: str = "snapshot",
                size: tuple[float, float] = (10.0, 5.0), dpi: int = 100, center: str | None = None) -> Figure:
    """The slice's contours with the path drawn on them (left) and each snapshot's distances (right).

    Args:
        landscape: the slice (evaluated on ``projection.plane``, e.g. over
            :func:`~landscape_gym.analysis.optimizer_path.path_extent`'s half-widths so that it holds the path).
        projection: the path on that plane (:func:`~landscape_gym.analysis.optimizer_path.project_path`).
        title: the figure's title; the panel's title says what the plane holds of the path (:func:`plane_text`).
        scale, levels, center: as in :func:`~landscape_gym.plotting.contour.draw_contour` (``"auto"``: log where
            the values span decades).
        step_label: the distance panel's x label (``"generation"``, ``"training step"``), of ``projection.steps``.

    Returns:
        A figure of two panels and one legend of every marker under them; save it with ``save_figure``.
    """
    _check(landscape, projection)
    fig = new_figure(*size, dpi=dpi)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.2, 1.0))
    ax = fig.add_subplot(grid[0, 0])
    draw_contour(ax, landscape, scale=scale, levels=levels, center=center,
                 title=f"{plane_text(projection)}\nslice {extent_text(landscape.alpha, landscape.beta)}",
                 show_extent=False)
    draw_path(ax, projection)
    _distance_panel(fig.add_subplot(grid[0, 1]), projection, step_label)
    fig.legend(handles=_path_handles(center_label(landscape, center)), loc="lower center", ncol=5, frameon=False,
               fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


@styled
def _image_figure(landscape: Landscape, projection: ProjectedPath, title: str | None, scale: str,
                  size: tuple[float, float], dpi: int) -> Figure:
    _check(landscape, projection)
    fig = new_figure(*size, dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    lines = plane_text(projection).split("\n")
    head = "\n".join(t for t in (title, lines[0].split(" (PC")[0], lines[1]) if t)
    draw_contour(ax, landscape, scale=scale, title=head, show_extent=False)
    draw_path(ax, projection, marker_size=14.0)
    handles = _path_handles(center_label(landscape))
    fig.legend(handles=[handles[0], handles[3], handles[4]], loc="lower center", ncol=3, frameon=False, fontsize=7)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def path_image(landscape: Landscape, projection: ProjectedPath, title: str | None = None, *,
               scale: str = "auto", size: tuple[float, float] = (4.4, 4.4), dpi: int = 100) -> np.ndarray:
    """The contours with the path alone as an RGB ``uint8`` array (H, W, 3) for TensorBoard's image card.

    440 px wide at the defaults; the snapshots' fill shows their off-plane distance on its own colour bar (white
    on the plane), the title the share of the path's variance the plane holds and how far off it the path lies.
    """
    return figure_to_array(_image_figure(landscape, projection, title, scale, size, dpi))
