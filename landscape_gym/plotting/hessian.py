"""Hessian heatmaps (Fig. 5, 7, 8 bottom rows) on a symmetric log colour scale.

Holds :func:`draw_hessian` (one heatmap into given axes) and :func:`hessian_figure` (a figure of one).

The entries of a long-horizon trajectory Hessian span many decades (at T = 200 the first actions' block
reaches 1e5 while the diagonal is 2w); on a linear scale everything but the largest block is white. The
default scale is symlog, linear within ``±linthresh``: by default the decade below the smallest nonzero
diagonal entry, so that the diagonal stays visible next to the largest entries.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import Normalize, SymLogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from landscape_gym.common.validation import check_choice, check_number
from landscape_gym.plotting.style import colorbar_ticks, new_figure, styled, wrap_label

__all__ = ["HESSIAN_LABEL", "default_linthresh", "draw_hessian", "hessian_figure"]

HESSIAN_LABEL = r"$\partial^2 f / \partial x_i \partial x_j$"
"""The colour bar's quantity."""


def default_linthresh(h: np.ndarray) -> float:
    """The decade below the smallest nonzero ``|H_ii|``, and at least ``max|H| · 1e-8``."""
    m = np.abs(np.asarray(h, dtype=np.float64))
    top = float(m.max()) or 1.0
    diag = np.diag(m)
    diag = diag[diag > 0]
    low = float(diag.min()) if diag.size else top * 1e-3
    return max(10.0 ** np.floor(np.log10(low)), top * 1e-8)


def draw_hessian(ax: Any, h: np.ndarray, title: str | None = None, colorbar: bool = True, *,
                 scale: str = "symlog", linthresh: float | None = None, label: str = HESSIAN_LABEL) -> Any:
    """Heatmap of a Hessian: diverging colours symmetric around zero, ``scale`` "symlog" (default) or "linear".

    The axes are the parameter indices i (rows) and j (columns); the colour bar names the quantity and scale.
    """
    scale = check_choice(scale, "scale", ("symlog", "linear"))
    linthresh = check_number(linthresh, "linthresh", low=0, low_open=True, optional=True)
    m = np.asarray(h, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"`h` should be a square matrix. Received shape {m.shape}")
    lim = float(np.max(np.abs(m))) or 1.0
    if scale == "symlog":
        lt = linthresh or default_linthresh(m)
        norm: Normalize = SymLogNorm(lt, vmin=-lim, vmax=lim, base=10)
    else:
        norm = Normalize(-lim, lim)
    im = ax.imshow(m, cmap="RdBu_r", norm=norm, interpolation="nearest")
    ax.xaxis.set_major_locator(MaxNLocator(4, integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(4, integer=True))
    ax.set_xlabel("parameter j")
    ax.set_ylabel("parameter i")
    if title:
        ax.set_title(title)
    if colorbar:
        cb = ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        cb.ax.tick_params(labelsize=8)
        colorbar_ticks(cb, scale, nbins=4)
        text = f"{label} (symlog, linear within ±{lt:.3g})" if scale == "symlog" else label
        cb.set_label(wrap_label(text, width=30), fontsize=8)
    return im


@styled
def hessian_figure(h: np.ndarray, title: str | None = None, **kwargs: Any) -> Figure:
    """One Hessian heatmap as a figure (``kwargs`` go to :func:`draw_hessian`)."""
    fig = new_figure(4.4, 3.8)
    draw_hessian(fig.add_subplot(1, 1, 1), h, title=title, **kwargs)
    fig.tight_layout()
    return fig
