"""Line figures: κ against the horizon, 1D objectives, and optimization progress with bands.

Holds:

- :func:`kappa_curve_figure`: κ against horizon T on a log scale, one line per series.
- :func:`curve_figure`: 1D objectives (Fig. 4, 6, 10), in one axes or one panel each.
- :class:`Band` and :func:`band_figure`: a centre line with a band (mean ± std, or min–max) per method, one
  panel per setting (Fig. 11, 17, 18), its sample size in the legend.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from landscape_gym.common.validation import check_choice
from landscape_gym.objectives.base import SENSES
from landscape_gym.plotting.style import fold_offset, new_figure, styled

__all__ = ["Band", "band_figure", "curve_figure", "kappa_curve_figure"]


@styled
def kappa_curve_figure(horizons: Sequence[int], kappas: Mapping[str, Sequence[float]],
                       title: str = "Condition number of the Hessian at the optimum",
                       ylabel: str = r"$\kappa$ (log scale)") -> Figure:
    """κ against horizon T on a log scale, one line per action space (or any labelled series)."""
    fig = new_figure(5.5, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    # Series can coincide (a reward's kappa equals its cost's at the optimum, §6): later series are drawn
    # dashed with hollow markers so that the ones underneath stay visible.
    for i, (name, ks) in enumerate(kappas.items()):
        ax.semilogy(list(horizons), list(ks), marker="os^Dv"[i % 5], markersize=9 - 2 * (i % 3),
                    linestyle="-" if i < 2 else "--", fillstyle="full" if i < 2 else "none", label=name)
    ax.set_xlabel("horizon $T$ (steps)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


@styled
def curve_figure(x: np.ndarray, curves: Mapping[str, np.ndarray], *, xlabel: str, ylabel: str,
                 title: str | None = None, mark_best: str | None = None, logy: bool | Sequence[str] = False,
                 panels: bool = False, best_label: str = "optimum on the plotted range") -> Figure:
    """1D objective curves, in one axes or (``panels=True``) one axes each with its own y scale.

    ``mark_best`` ("min"/"max") marks each curve's optimum (a legend entry says so); ``logy`` is True for log
    y axes, or the names of the panels to draw with a log y axis. Axis offsets are folded into the labels.
    """
    if mark_best is not None:
        mark_best = check_choice(mark_best, "mark_best", SENSES)
    n = len(curves) if panels else 1
    fig = new_figure(5.8 if n == 1 else 3.2 * n, 4.2)
    axes = [fig.add_subplot(1, n, i + 1) for i in range(n)]
    names = list(curves)
    for i, (name, y) in enumerate(curves.items()):
        ax = axes[i if panels else 0]
        y = np.asarray(y, dtype=float)
        (line,) = ax.plot(x, y, label=name)
        if mark_best and np.any(np.isfinite(y)):
            k = int(np.nanargmin(y) if mark_best == "min" else np.nanargmax(y))
            ax.plot(x[k], y[k], marker="o", color=line.get_color(), linestyle="none",
                    label=best_label if (panels or i == 0) else None)
        if panels:
            ax.set_title(name)
    for i, ax in enumerate(axes):
        if logy is True or (panels and not isinstance(logy, bool) and names[i] in logy):
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        fold_offset(ax.xaxis, xlabel)
        fold_offset(ax.yaxis, ylabel if (i == 0 or panels) else "")
        if not panels or mark_best:
            ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


@dataclass(frozen=True)
class Band:
    """One method's progress: a centre line and a band over runs, on a common x grid."""

    x: np.ndarray
    """The x grid (simulated steps, generations)."""
    center: np.ndarray
    """Mean (or median) over runs at each x; NaN where no run has a value."""
    low: np.ndarray
    """Lower edge of the band (mean − std, min)."""
    high: np.ndarray
    """Upper edge of the band (mean + std, max)."""
    n: int
    """Runs aggregated."""

    @classmethod
    def mean_std(cls, x: np.ndarray, runs: np.ndarray) -> Band:
        """Mean ± standard deviation over the rows of ``runs`` (NaN entries ignored)."""
        runs = np.atleast_2d(np.asarray(runs, dtype=np.float64))
        with warnings.catch_warnings():  # an x where no run has a value yet stays NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, std = np.nanmean(runs, axis=0), np.nanstd(runs, axis=0)
        return cls(np.asarray(x, dtype=np.float64), mean, mean - std, mean + std, int(runs.shape[0]))

    @classmethod
    def min_max(cls, x: np.ndarray, runs: np.ndarray) -> Band:
        """Mean with the min–max band over the rows of ``runs``."""
        runs = np.atleast_2d(np.asarray(runs, dtype=np.float64))
        return cls(np.asarray(x, dtype=np.float64), runs.mean(axis=0), runs.min(axis=0), runs.max(axis=0),
                   int(runs.shape[0]))


@styled
def band_figure(panels: Mapping[str, Mapping[str, Band]], *, xlabel: str, ylabel: str, title: str | None = None,
                logy: bool = False, band_text: str = "mean ± std", ylim: tuple[float, float] | None = None,
                ylabel_each: bool = False) -> Figure:
    """One panel per key of ``panels`` (a horizon, a setting), one line + band per method inside it.

    Methods keep their colour across panels; the legend gives each method's number of runs and what the band
    is (``band_text``). The y label is on the first panel only unless ``ylabel_each``.
    """
    methods: list[str] = []
    for bands in panels.values():
        methods += [m for m in bands if m not in methods]
    n = max(len(panels), 1)
    fig = new_figure(max(3.3 * n, 5.0), 3.9)
    axes = [fig.add_subplot(1, n, i + 1) for i in range(n)]
    for ax, (name, bands) in zip(axes, panels.items(), strict=False):
        for method, band in bands.items():
            color = f"C{methods.index(method)}"
            ax.plot(band.x, band.center, color=color, lw=1.8, label=f"{method} (n = {band.n})")
            ax.fill_between(band.x, band.low, band.high, color=color, alpha=0.18, linewidth=0)
        ax.set_title(name)
        if logy:
            ax.set_yscale("log")
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.grid(True, alpha=0.3)
        fold_offset(ax.xaxis, xlabel)
        fold_offset(ax.yaxis, ylabel if (ax is axes[0] or ylabel_each) else "")
        ax.legend(fontsize=7, loc="best", title=band_text, title_fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
