"""What the pendulum study's figure builders share: the run's :class:`Study`, the settings, the slice grids.

Holds:

- :class:`Study`: the run's settings, output folder and summary; :meth:`Study.slice` evaluates and saves one
  slice (its center named in ``metadata["center"]``), :meth:`Study.record` writes a figure's settings into the
  summary's ``figures`` section.
- :data:`HORIZONS`, :data:`TERMINATION`, :data:`TERMINATION_VARIANTS`: the study's settings.
- :func:`objective_settings`: the settings a reader needs to rebuild an objective (T, w, action and reward
  modes, the PD gains of target-angle actions, termination, alive bonus, the sense of its values).
- :func:`slice_grid_figure`: rows of slice panels coloured by ``share_color`` (a mapping per panel, so panels of
  different figures can share one), an optional bottom row of Hessians, the local optima and one marker legend.

The local optima the figures mark are :func:`~landscape_gym.analysis.optima.refined_optima`'s (the package's one
rule), drawn by :func:`slice_grid_figure` as ``marks``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from landscape_gym.analysis import other_optima
from landscape_gym.analysis import refined_optima as _refined_optima
from landscape_gym.common.deprecation import renamed_attributes
from landscape_gym.grid.landscape import Landscape, evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.plotting import ColorMapping, landscape_grid_figure, save_figure

__all__ = ["HORIZONS", "TERMINATION", "TERMINATION_VARIANTS", "Study", "objective_settings", "slice_grid_figure"]

HORIZONS: tuple[int, ...] = (10, 20, 50, 100, 200)
"""Trajectory lengths of Fig. 5, 7 and 8."""

TERMINATION = 2.0
"""The paper's early-termination bound on |α| (§7)."""

# (reward_mode, termination, alive bonus, label) of Fig. 9 and 10.
TERMINATION_VARIANTS: tuple[tuple[str, float | None, float, str], ...] = (
    ("cost", None, 0.0, "cost"), ("cost", TERMINATION, 0.0, "cost + termination"),
    ("cost", TERMINATION, 10.0, "cost + termination + alive bonus 10"),
    ("reward", None, 0.0, "reward"), ("reward", TERMINATION, 0.0, "reward + termination"),
)


@dataclass
class Study:
    """One run of the study: its settings, where it writes, and the summary the builders fill."""

    out: Path
    """Output folder (figures, ``summary.json``, ``landscapes/``)."""
    resolution: int
    """Grid points per slice axis."""
    seed: int
    """Seed of the random slice directions."""
    horizons: tuple[int, ...]
    """Trajectory lengths of Fig. 5–8."""
    summary: dict[str, Any] = field(default_factory=dict)
    """What ``summary.json`` will hold."""

    def figure(self, name: str, figure: Any) -> None:
        """Write ``figure`` as ``<out>/<name>.png``."""
        save_figure(figure, self.out / f"{name}.png")

    def slice(self, objective: Objective, seed: int, extent: float, name: str,
              normalization: str = "unit", center: str = "optimum", resolution: int | None = None) -> Landscape:
        """A random slice of ``objective`` around its center, evaluated in one batch and saved as ``name``.

        ``center`` names the slice's center for the figures (a key of ``CENTER_LABELS`` or a text);
        ``resolution`` overrides the study's.
        """
        res = resolution or self.resolution
        plane = random_plane(objective.center, seed=seed, normalization=normalization)
        ls = evaluate(objective, plane, extent=extent, resolution=res, batch_size=res * res,
                      metadata={"center": center})
        ls.save(self.out / "landscapes" / name)
        return ls

    def record(self, name: str, **settings: Any) -> dict[str, Any]:
        """Store ``settings`` as ``summary["figures"][name]`` (the figure's objectives, extents, seeds)."""
        entry = self.summary.setdefault("figures", {})[name] = dict(settings)
        return entry


def objective_settings(objective: Objective, **extra: Any) -> dict[str, Any]:
    """The settings of a pendulum objective: T, w, modes, PD gains, termination, alive bonus and the sense.

    ``kp``/``kd`` are the §5 PD gains for target-angle actions and None for torque actions (not used).
    Other objectives give their own metadata.
    """
    meta = objective.metadata()
    if "horizon" not in meta:
        return {**{k: v for k, v in meta.items() if k != "name"}, **extra}
    pd = meta["action_mode"] == "target_angle"
    out = {"T": meta["horizon"], "action_mode": meta["action_mode"], "reward_mode": meta["reward_mode"],
           "sense": meta["sense"], "w": meta["w"], "kp": meta["params"]["kp"] if pd else None,
           "kd": meta["params"]["kd"] if pd else None, "termination": meta["termination"],
           "alive_bonus": meta["alive_bonus"], "termination_penalty": meta["termination_penalty"]}
    if "initial_angles" in meta:
        out["initial_angles"] = meta["initial_angles"]
    else:
        out["initial_state"] = {"alpha": 0.0, "omega": 0.0}
    return {**out, **extra}


def _other_optima(ls: Landscape, optima: Sequence[tuple[float, float, float]]) -> list[tuple[float, float]]:
    """The optima to mark: all but the one at the best grid point (which has its own marker)."""
    return [(a, b) for a, b, _ in other_optima(optima, ls, at=ls.best_offset)]


def slice_grid_figure(rows: Sequence[Sequence[Landscape | None]], *,
                      share_color: bool | str | Sequence[Sequence[ColorMapping | None]] = False,
                      titles: Sequence[Sequence[str | None]] | None = None,
                      row_labels: Sequence[str] | None = None, col_labels: Sequence[str] | None = None,
                      hessians: Sequence[np.ndarray | None] | None = None,
                      hessian_titles: Sequence[str] | None = None, title: str | None = None,
                      scale: str = "auto", panel: float = 2.7,
                      marks: Sequence[Sequence[Sequence[tuple[float, float, float]]]] | None = None) -> Figure:
    """A grid of contour panels, coloured as ``share_color`` says (as in
    :func:`~landscape_gym.plotting.landscape_grid_figure`): a grid of :class:`~landscape_gym.plotting.ColorMapping`
    from the caller (None: the panel's own scale) lets panels of different figures (Fig. 5 and 7) or chosen groups
    of panels (Fig. 9) share colour limits.
    ``col_labels`` head the first row, ``titles`` every panel (each title is followed by the extent);
    ``hessians`` add a bottom row of symlog heatmaps; ``marks`` (per panel, from
    :func:`~landscape_gym.analysis.optima.refined_optima`)
    are drawn as local optima, except the one at the best grid point.
    """
    other = None
    if marks is not None:
        other = [[[] if ls is None else _other_optima(ls, m) for ls, m in zip(r, mr, strict=True)]
                 for r, mr in zip(rows, marks, strict=True)]
    return landscape_grid_figure(rows, share_color=share_color, titles=titles, row_labels=row_labels,
                                 col_labels=col_labels, hessians=hessians, hessian_titles=hessian_titles,
                                 title=title, scale=scale, panel=panel, marks=other)


__getattr__ = renamed_attributes(
    __name__, {"refined_optima": (_refined_optima, "landscape_gym.analysis.refined_optima")}, since="0.3")
