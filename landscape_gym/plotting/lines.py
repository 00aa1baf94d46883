"""Figures of 1D lines: an objective's value along ``t``, its cliffs and its named points.

Holds :func:`line_figure`: one or more :class:`~landscape_gym.analysis.lines.Line` objects (checkpoint interpolations,
line searches along the gradient) in one axes, each line's landmarks (the checkpoints at ``t = 0`` and
``t = 1``, a line search's start) marked and named in the legend, and its cliffs
(:func:`~landscape_gym.analysis.lines.find_cliffs`) drawn as red segments over a red band.

Lines and cliffs are read by their attributes (this layer draws; :mod:`landscape_gym.analysis.lines`, which evaluates
objectives, sits above it and is not imported here).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from landscape_gym.common.validation import check_bool
from landscape_gym.plotting.style import SCREEN_DPI, fold_offset, new_figure, styled, value_label

__all__ = ["line_figure"]

CLIFF_COLOR = "tab:red"
"""Colour of cliffs (lines are drawn in the other colours of the cycle)."""
_LINE_COLORS = ("C0", "C1", "C2", "C4", "C5", "C6", "C8", "C9")
_LANDMARK_MARKERS = "osD^vP"
_CLIFF_STYLE: dict[str, Any] = {"color": CLIFF_COLOR, "lw": 3.0, "solid_capstyle": "round", "zorder": 4}


def _is_line(obj: Any) -> bool:
    return all(hasattr(obj, k) for k in ("t", "values", "sense", "label", "kind", "landmarks", "cliffs"))


def _is_cliff(obj: Any) -> bool:
    return all(hasattr(obj, k) for k in ("t_before", "t_after", "value_before", "value_after"))


def _as_lines(lines: Any) -> list[Any]:
    out = [lines] if _is_line(lines) else list(lines) if isinstance(lines, Sequence) else None
    if not out or not all(_is_line(line) for line in out):
        raise ValueError(f"`lines` should be a Line or a non-empty sequence of Lines. Received {lines!r}")
    if len({line.sense for line in out}) > 1:
        raise ValueError("`lines` should share one sense (a cost and a reward need two figures)")
    return out


def _as_cliffs(cliffs: Any, lines: list[Any]) -> list[list[Any]] | None:
    """Per line its cliffs; None when cliffs are not shown."""
    if isinstance(cliffs, bool):
        return [line.cliffs() for line in lines] if cliffs else None
    if isinstance(cliffs, Sequence) and all(_is_cliff(c) for c in cliffs) and len(lines) == 1:
        return [list(cliffs)]
    if (isinstance(cliffs, Sequence) and len(cliffs) == len(lines)
            and all(isinstance(cs, Sequence) and all(_is_cliff(c) for c in cs) for cs in cliffs)):
        return [list(cs) for cs in cliffs]
    raise ValueError("`cliffs` should be True (find them), False, a list of Cliffs (one line) or one list per line. "
                     f"Received {cliffs!r}")


def _title(line: Any) -> str:
    if line.kind == "interpolation":
        return f"{line.label} on the line between two checkpoints"
    if line.kind == "gradient":
        way = "ascent" if line.sense == "max" else "descent"
        return f"{line.label} along the normalized gradient ({way})"
    return f"{line.label} along a direction"


@styled
def line_figure(lines: Any, cliffs: bool | Sequence[Any] = True, *,
                names: Sequence[str] | None = None, title: str | None = None, xlabel: str | None = None,
                logx: bool = False, size: tuple[float, float] = (6.4, 4.2), dpi: int = SCREEN_DPI) -> Figure:
    """The value along ``t`` of one or more lines, with their cliffs and named points (checkpoints, start).

    Args:
        lines: a :class:`~landscape_gym.analysis.lines.Line` or a sequence of lines of one ``sense``.
        cliffs: True to mark :func:`~landscape_gym.analysis.lines.find_cliffs` with its defaults (``line.cliffs()``),
            False for none, or the cliffs to mark: a list for one line, one list per line. Where cliffs are asked for
            and none is found, the legend says so.
        names: legend names of the lines (default: each line's ``metadata["name"]``, else its kind).
        title: the title (default: the quantity and what the first line follows).
        xlabel: the x label (default: the first line's ``t_label``).
        logx: a log ``t`` axis (line searches over ``np.geomspace`` step sizes; ``t <= 0`` is not drawn).
        size, dpi: figure size in inches and on-screen resolution (``save_figure`` writes 200 dpi).

    Returns:
        A ``Figure`` on the Agg canvas; the y label names the quantity and which way is better.
    """
    lines = _as_lines(lines)
    per_line = _as_cliffs(cliffs, lines)
    logx = check_bool(logx, "logx")
    if names is not None and (isinstance(names, str) or len(names) != len(lines)):
        raise ValueError(f"`names` should hold one name per line ({len(lines)}). Received {names!r}")
    fig = new_figure(*size, dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    markers: dict[str, str] = {}
    for i, line in enumerate(lines):
        name = names[i] if names is not None else str(line.metadata.get("name", line.kind))
        color = _LINE_COLORS[i % len(_LINE_COLORS)]
        ax.plot(line.t, line.values, color=color, lw=1.6, marker="." if line.t.size <= 80 else None, ms=4,
                label=name, zorder=3)
        for c in (per_line[i] if per_line else []):
            ax.axvspan(c.t_before, c.t_after, color=CLIFF_COLOR, alpha=0.12, lw=0, zorder=1)
            ax.plot([c.t_before, c.t_after], [c.value_before, c.value_after], **_CLIFF_STYLE)
        for t, mark in line.landmarks:
            value = line.value_at(t)
            if value != value or (logx and t <= 0):  # NaN: outside the sampled range
                continue
            new = mark not in markers
            markers.setdefault(mark, _LANDMARK_MARKERS[len(markers) % len(_LANDMARK_MARKERS)])
            ax.plot(t, value, marker=markers[mark], markersize=8, markerfacecolor="white", markeredgecolor="black",
                    markeredgewidth=1.2, linestyle="none", zorder=6, label=mark if new else None)
    handles, texts = ax.get_legend_handles_labels()
    order = sorted(range(len(texts)), key=lambda k: texts[k] in markers)  # the lines, then the named points
    handles = [handles[k] for k in order]
    if per_line is not None:
        found = sum(len(cs) for cs in per_line)
        handles.append(Line2D([], [], label=f"cliff ({found} found)" if found else "no cliff found", **_CLIFF_STYLE))
    if logx:
        ax.set_xscale("log")
    ax.grid(True, alpha=0.3)
    fold_offset(ax.xaxis, xlabel if xlabel is not None else lines[0].t_label)
    fold_offset(ax.yaxis, value_label(lines[0].label, lines[0].sense))
    ax.set_title(title if title is not None else _title(lines[0]))
    if len(handles) <= 4:
        ax.legend(handles=handles, fontsize=7, loc="best")
    else:  # many entries would cover the curves: one row of columns under the axes
        ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                  ncol=min(len(handles), 3), frameon=False)
    fig.tight_layout()
    return fig
