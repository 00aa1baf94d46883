"""Hessian heatmaps (Fig. 5, 7, 8 bottom rows) on a symmetric log colour scale.

Holds :func:`draw_hessian` (one heatmap into given axes) and :func:`hessian_figure` (a figure of one).

The entries of a long-horizon trajectory Hessian span many decades (at T = 200 the first actions' block
reaches 1e5 while the diagonal is 2w); on a linear scale everything but the largest block is white. The
default scale is symlog, linear within ``±linthresh``: by default the decade below the smallest nonzero
diagonal entry, so that the diagonal stays visible next to the largest entries.

The colours follow the signs (:func:`hessian_colors`): a Hessian whose entries all have one sign (a cost's at
its minimum with torque actions: every entry ≥ 0; a reward's: every entry ≤ 0) is drawn on a sequential map
(``magma``, monotone in lightness, brighter for larger ``|H_ij|``) over its own half of the range, so that the
whole colour range tells magnitudes apart; one with entries of both signs on a diverging map (``RdBu_r``, red
positive, blue negative, white zero).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import Normalize, SymLogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from landscape_gym.common.validation import check_choice, check_number
from landscape_gym.plotting.style import colorbar_ticks, new_figure, styled, wrap_label

__all__ = ["HESSIAN_LABEL", "default_linthresh", "draw_hessian", "hessian_colors", "hessian_figure"]

HESSIAN_LABEL = r"$\partial^2 f / \partial x_i \partial x_j$"
"""The colour bar's quantity."""


def default_linthresh(h: np.ndarray) -> float:
    """The linear range of a Hessian's symlog scale: the decade below the smallest nonzero ``|H_ij|`` when every
    entry has one sign (the sequential map is then a log scale over every nonzero entry: a long horizon's small
    diagonal stays visible beside its smaller neighbours), else the decade below the smallest nonzero ``|H_ii|``
    (the diagonal stays out of the diverging map's white band); a power of ten, at least the one below
    ``max|H| · 1e-8``.

    >>> one_sign, mixed = np.array([[2.0, 0.05], [0.05, 300.0]]), np.array([[2.0, -0.05], [-0.05, 3.0]])
    >>> float(default_linthresh(one_sign)), float(default_linthresh(mixed))
    (0.01, 1.0)
    """
    m = np.asarray(h, dtype=np.float64)
    a = np.abs(m)
    top = float(a.max()) or 1.0
    entries = a if (np.all(m >= 0) or np.all(m <= 0)) else np.diag(a)
    entries = entries[entries > 0]
    low = float(entries.min()) if entries.size else top * 1e-3
    return float(10.0 ** np.floor(np.log10(max(low, top * 1e-8))))  # a round decade: the colour bar ticks decades


def hessian_colors(h: np.ndarray) -> tuple[str, float, float, str]:
    """``(colour map, vmin, vmax, what the colours say)`` of a Hessian heatmap: a sequential map over ``[0, max]``
    when no entry is negative, over ``[−max|H|, 0]`` (reversed: brighter is larger ``|H_ij|``) when none is
    positive, else a diverging map over ``[−max|H|, max|H|]``.

    >>> hessian_colors(np.eye(2))[:3], hessian_colors(-np.eye(2))[:3], hessian_colors(np.diag([1.0, -1.0]))[:3]
    (('magma', 0.0, 1.0), ('magma_r', -1.0, 0.0), ('RdBu_r', -1.0, 1.0))
    """
    m = np.asarray(h, dtype=np.float64)
    lim = float(np.max(np.abs(m))) or 1.0
    if np.all(m >= 0):
        return "magma", 0.0, lim, "every entry ≥ 0"
    if np.all(m <= 0):
        return "magma_r", -lim, 0.0, "every entry ≤ 0"
    return "RdBu_r", -lim, lim, "red > 0 > blue"


def draw_hessian(ax: Any, h: np.ndarray, title: str | None = None, colorbar: bool = True, *,
                 scale: str = "symlog", linthresh: float | None = None, label: str = HESSIAN_LABEL) -> Any:
    """Heatmap of a Hessian, ``scale`` "symlog" (default) or "linear", coloured as :func:`hessian_colors` says.

    The axes are the parameter indices i (rows) and j (columns); the colour bar names the quantity, the scale and
    the signs.
    """
    scale = check_choice(scale, "scale", ("symlog", "linear"))
    linthresh = check_number(linthresh, "linthresh", low=0, low_open=True, optional=True)
    m = np.asarray(h, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"`h` should be a square matrix. Received shape {m.shape}")
    cmap, vmin, vmax, signs = hessian_colors(m)
    lt = linthresh or default_linthresh(m)
    norm = SymLogNorm(lt, vmin=vmin, vmax=vmax, base=10) if scale == "symlog" else Normalize(vmin, vmax)
    im = ax.imshow(m, cmap=cmap, norm=norm, interpolation="nearest")
    ax.xaxis.set_major_locator(MaxNLocator(3, integer=True))  # "0 50 100 150" runs together in a panel
    ax.yaxis.set_major_locator(MaxNLocator(3, integer=True))
    ax.set_xlabel("parameter j")
    ax.set_ylabel("parameter i")
    if title:
        ax.set_title(title)
    if colorbar:
        cb = ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        cb.ax.tick_params(labelsize=8)
        colorbar_ticks(cb, scale, nbins=4)
        how = f"symlog, linear within ±{lt:.3g}" if scale == "symlog" else "linear"
        cb.set_label(wrap_label(f"{label} ({how}; {signs})", width=30), fontsize=8)
    return im


@styled
def hessian_figure(h: np.ndarray, title: str | None = None, **kwargs: Any) -> Figure:
    """One Hessian heatmap as a figure (``kwargs`` go to :func:`draw_hessian`)."""
    fig = new_figure(4.4, 3.8)
    draw_hessian(fig.add_subplot(1, 1, 1), h, title=title, **kwargs)
    fig.tight_layout()
    return fig
