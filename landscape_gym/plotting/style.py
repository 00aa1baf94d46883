"""The one figure style of the project: sizes, resolution, colour maps, markers and labels.

Every figure the project draws (the pendulum study, Fig. 11, the MuJoCo aggregates, the callback's TensorBoard
images, a run's final landscape) is built through this module, so that they read alike and stay legible in a
paper, on a slide and in TensorBoard's image card.

Holds:

- :data:`SAVE_DPI` (PNG files, 200 dpi), :data:`SCREEN_DPI` (TensorBoard images and previews);
  :data:`RC`, the matplotlib settings (8-pt ticks, 9-pt labels, mathtext), applied by :func:`styled` and
  :func:`new_figure`.
- :func:`new_figure`: a headless ``Figure`` on the Agg canvas (never pyplot: it works in worker threads and
  inside training callbacks).
- :data:`CENTER_LABELS` and :func:`center_label`: what the slice's center is (``"optimum found"``, ``"current
  policy"``, ``"CMA-ES mean"``, ...), read from ``landscape.metadata["center"]``.
- :func:`mark_center` / :func:`mark_best` and :func:`marker_handles`: the two markers of a slice and their legend.
- :func:`value_label`: a colour bar's text, the quantity and its sense.
- :func:`fold_offset`: an axis's offset or power of ten moved from the corner of the axes (where it lands on
  titles) into its label.
- :func:`extent_text`: a slice's extent for panel titles (``"±0.5"``).
- :func:`style_axes`: tick sizes and at most ``nbins`` ticks per axis (no overlapping tick labels).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, TypeVar

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import LogLocator, MaxNLocator, ScalarFormatter

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = [
    "CENTER_LABELS",
    "CMAP",
    "RC",
    "SAVE_DPI",
    "SCREEN_DPI",
    "center_label",
    "cmap_name",
    "colorbar_ticks",
    "extent_text",
    "fold_offset",
    "mark_best",
    "mark_center",
    "mark_other",
    "marker_handles",
    "new_figure",
    "style_axes",
    "style_context",
    "styled",
    "value_label",
    "wrap_label",
]

SAVE_DPI = 200
"""Resolution of saved PNG files (print quality at the figure's size in inches)."""
SCREEN_DPI = 100
"""Resolution of TensorBoard images and in-memory previews: at 100 dpi an 8 x 3.6 in figure is 800 px wide,
TensorBoard's image card shows it at its own size."""

CMAP = "viridis"
"""Perceptually uniform and readable in grey scale; bright is always better (reversed for costs)."""

RC: dict[RcKeyType, Any] = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 10,
    "axes.formatter.use_mathtext": True,
    "axes.formatter.limits": (-3, 4),
    "mathtext.fontset": "dejavusans",
    "axes.grid.which": "major",
    "savefig.dpi": SAVE_DPI,
    "figure.dpi": SCREEN_DPI,
    "image.cmap": CMAP,
}
"""matplotlib settings of every figure (applied while the figure is built: :func:`styled`)."""

CENTER_LABELS: dict[str, str] = {
    "optimum": "optimum found",
    "policy": "current policy",
    "cmaes_mean": "CMA-ES mean",
    "best": "best found",
    "origin": "origin",
    "center": "slice center",
}
"""Names of a slice's center, by the key set in ``landscape.metadata["center"]``."""

F = TypeVar("F", bound=Callable[..., Any])


def styled(fn: F) -> F:
    """Decorator: build the figure with :data:`RC` in effect (artists read rcParams when they are made)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with mpl.rc_context(RC):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def style_context() -> Iterator[None]:
    """``with style_context():`` for code that draws into its own figures with this module's helpers."""
    with mpl.rc_context(RC):
        yield


def new_figure(width: float, height: float, dpi: int = SCREEN_DPI) -> Figure:
    """A ``Figure`` of ``width`` x ``height`` inches on the Agg canvas (save it with ``save_figure``).

    Build the figure inside :func:`styled` or :func:`style_context` so that its artists get :data:`RC`.
    """
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def cmap_name(sense: str) -> str:
    """Bright is better: viridis for returns (``"max"``), reversed for costs (``"min"``)."""
    return CMAP if sense == "max" else CMAP + "_r"


def value_label(quantity: str, sense: str, scale: str = "linear") -> str:
    """A colour bar's text: the quantity, which way is better, and the scale when it is not linear.

    >>> value_label("trajectory cost", "min", "log")
    'trajectory cost − best (log scale; lower is better)'
    >>> value_label("mean return", "max")
    'mean return (higher is better)'
    """
    better = "lower is better" if sense == "min" else "higher is better"
    if scale == "log":
        gap = f"{quantity} − best" if sense == "min" else f"best − {quantity}"
        return f"{gap} (log scale; lower is better)"
    if scale == "symlog":
        return f"{quantity} (symlog scale; {better})"
    return f"{quantity} ({better})"


def center_label(landscape: Any, center: str | None = None) -> str:
    """What the slice's center is: ``center`` when given, else ``landscape.metadata["center"]`` (a key of
    :data:`CENTER_LABELS` or a text), else "slice center"."""
    key = center or getattr(landscape, "metadata", {}).get("center") or "center"
    return CENTER_LABELS.get(str(key), str(key))


_CENTER_STYLE: dict[str, Any] = {
    "marker": "*", "color": "white", "markeredgecolor": "black", "markersize": 12, "linestyle": "none", "zorder": 5,
}
_BEST_STYLE: dict[str, Any] = {
    "marker": "o", "color": "red", "markeredgecolor": "white", "markersize": 5, "linestyle": "none", "zorder": 6,
    "fillstyle": "none", "markeredgewidth": 1.6,
}


def mark_center(ax: Any, label: str, x: float = 0.0, y: float = 0.0) -> Any:
    """The center marker (a white star) at ``(x, y)``."""
    return ax.plot(x, y, label=label, **_CENTER_STYLE)[0]


def mark_best(ax: Any, x: float, y: float, label: str = "best on slice") -> Any:
    """The best grid point (a red ring, drawn over the star so that neither hides the other)."""
    style = dict(_BEST_STYLE, color="red", markeredgecolor="red")
    return ax.plot(x, y, label=label, **style)[0]


_OTHER_STYLE: dict[str, Any] = {
    "marker": "o", "color": "white", "markeredgecolor": "black", "markersize": 5, "linestyle": "none", "zorder": 6,
    "markeredgewidth": 1.0,
}
OTHER_OPTIMUM = "other local optimum"
"""Legend text of :func:`mark_other`."""


def mark_other(ax: Any, x: float, y: float) -> Any:
    """Another local optimum of the slice (a small white dot)."""
    return ax.plot(x, y, **_OTHER_STYLE)[0]


def marker_handles(center: str, best: bool = True, other: bool = False) -> list[Line2D]:
    """Legend handles of the center marker (named ``center``), with ``best`` the best-point marker and with
    ``other`` the marker of other local optima."""
    handles = [Line2D([], [], label=center, **_CENTER_STYLE)]
    if best:
        best_style: dict[str, Any] = dict(_BEST_STYLE, markeredgecolor="red")
        handles.append(Line2D([], [], label="best on slice", **best_style))
    if other:
        handles.append(Line2D([], [], label=OTHER_OPTIMUM, **_OTHER_STYLE))
    return handles


def fold_offset(axis: Any, label: str) -> str:
    """Set ``axis``'s label to ``label`` with the axis's offset/power of ten folded in, and hide the offset text.

    matplotlib writes a shared offset ("1e−22", "+1.0e3") at the end of an axis, where it collides with titles;
    here it becomes part of the label: ``"cost (×10⁴)"`` or ``"cost − 1000"``. Works for colour-bar axes
    (``cb.ax.yaxis``) and plain axes. Returns the label set.
    """
    fmt = axis.get_major_formatter()
    text = ""
    if isinstance(fmt, ScalarFormatter):
        fmt.set_locs(axis.get_majorticklocs())
        text = fmt.get_offset()
    axis.offsetText.set_visible(False)
    axis.offsetText.set_text("")
    full = f"{label} [{text}]" if text else label
    axis.set_label_text(full)
    return full


def wrap_label(text: str, width: int = 36) -> str:
    """A colour-bar label longer than ``width`` characters on two lines, broken before its parenthesis (so that
    it never sticks out beyond a panel's height).

    >>> wrap_label("trajectory cost − best (log scale; lower is better)")
    'trajectory cost − best\\n(log scale; lower is better)'
    """
    if len(text) <= width or " (" not in text:
        return text
    head, tail = text.split(" (", 1)
    return f"{head}\n({tail}"


def extent_text(alpha: np.ndarray, beta: np.ndarray) -> str:
    """``"±e"`` for a square symmetric slice, else ``"[a0, a1] × [b0, b1]"`` (for panel titles)."""
    a0, a1, b0, b1 = float(alpha[0]), float(alpha[-1]), float(beta[0]), float(beta[-1])
    if np.isclose(a0, -a1) and np.isclose(b0, -b1) and np.isclose(a1, b1):
        return f"±{a1:.3g}"
    return f"[{a0:.3g}, {a1:.3g}] × [{b0:.3g}, {b1:.3g}]"


def colorbar_ticks(cb: Any, scale: str, nbins: int = 5) -> None:
    """A few round ticks on a colour bar (a contour set's bar would tick every level): linear steps, decades on
    a log scale, zero and a few decades each side on a symlog scale (±linthresh left out when the bar spans three
    decades or more, where it would crowd zero's label)."""
    if scale == "log":
        cb.locator = LogLocator(numticks=nbins + 1)
    elif scale == "symlog":
        norm = cb.norm
        top = max(abs(norm.vmin), abs(norm.vmax))
        lt = float(norm.linthresh)
        decades = max(int(np.ceil(np.log10(top / lt))), 0)
        sides = 2 if norm.vmin < 0 < norm.vmax else 1  # a one-signed bar spends every tick on one side
        step = max(1, int(np.ceil(decades / max(nbins // sides, 1))))
        # With three decades or more the linear range is a thin band of the bar: ±linthresh would sit on 0's label.
        mags = [lt * 10.0 ** k for k in range(step if decades >= 3 else 0, decades + 1, step)]
        ticks = sorted({0.0, *mags, *(-m for m in mags)})
        cb.set_ticks([t for t in ticks if norm.vmin <= t <= norm.vmax])
        return
    else:
        cb.locator = MaxNLocator(nbins=nbins)
    cb.update_ticks()


def style_axes(ax: Any, nbins: int = 4) -> None:
    """At most ``nbins`` ticks per axis (tick labels never overlap) and the style's tick size."""
    # Round steps only (1, 2, 5): at ±0.5 the ticks are −0.5, 0, 0.5, never −0.50, −0.25, ... running together.
    ax.xaxis.set_major_locator(MaxNLocator(nbins=nbins, steps=[1, 2, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=nbins, steps=[1, 2, 5, 10]))
    ax.tick_params(labelsize=RC["xtick.labelsize"])
