"""What the pendulum study's figure builders share: the run's :class:`Study`, the settings, the slice grids.

Holds:

- :class:`Study`: the run's settings, output folder and summary; :meth:`Study.slice` evaluates and saves one
  slice (its center named in ``metadata["center"]``), :meth:`Study.record` writes a figure's settings into the
  summary's ``figures`` section.
- :data:`HORIZONS`, :data:`TERMINATION`, :data:`TERMINATION_VARIANTS`: the study's settings.
- :func:`objective_settings`: the settings a reader needs to rebuild an objective (T, w, action and reward
  modes, the PD gains of target-angle actions, termination, alive bonus, the sense of its values).
- :func:`slice_grid_figure`: rows of slice panels with a colour mapping per panel (so panels of different
  figures can share one), an optional bottom row of Hessians and one marker legend.
- :func:`refined_optima`: the local optima of a slice that survive refining the grid around them (a narrow
  valley between grid points makes many false ones), drawn by :func:`slice_grid_figure` as ``marks``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from landscape_gym.analysis import local_optima
from landscape_gym.common.validation import check_int, check_number
from landscape_gym.grid.landscape import Landscape, evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.plotting import ColorMapping, landscape_grid_figure, save_figure

__all__ = ["HORIZONS", "TERMINATION", "TERMINATION_VARIANTS", "Study", "objective_settings", "refined_optima",
           "slice_grid_figure"]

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


def refined_optima(objective: Objective, landscape: Landscape, *, rounds: int = 4, points: int = 11,
                   zoom: float = 5.0) -> list[tuple[float, float, float]]:
    """The local optima ``(α, β, value)`` of a slice that survive refinement.

    Each strict local optimum of the grid (better than its 8 neighbours) is re-gridded ``rounds`` times with
    ``points`` × ``points`` points, first over ±1.5 grid cells, then ``zoom`` times finer around the best point
    found. A candidate whose best point lands on its sub-grid's border is an artifact of the grid (a valley
    floor running between grid points) and is dropped, as is one that leaves the slice; the survivors are
    merged within two grid cells. Every round of every candidate is one batch of objective evaluations.
    """
    rounds = check_int(rounds, "rounds", low=1)
    points = check_int(points, "points", low=3)
    zoom = check_number(zoom, "zoom", low=1, low_open=True)
    sign = 1.0 if landscape.sense == "min" else -1.0
    idx = np.argwhere(local_optima(landscape.values, landscape.sense))
    if not idx.size:
        return []
    cell = float(min(np.diff(landscape.alpha).min(), np.diff(landscape.beta).min()))
    cand = np.column_stack([landscape.alpha[idx[:, 0]], landscape.beta[idx[:, 1]]])
    keep = np.ones(len(cand), dtype=bool)
    grid, half, plane = np.linspace(-1.0, 1.0, points), 1.5 * cell, landscape.plane
    vals = np.zeros(len(cand))
    for _ in range(rounds):
        a = np.broadcast_to(cand[:, 0, None, None] + half * grid[None, :, None], (len(cand), points, points))
        b = np.broadcast_to(cand[:, 1, None, None] + half * grid[None, None, :], (len(cand), points, points))
        x = plane.center + a.reshape(-1, 1) * plane.u + b.reshape(-1, 1) * plane.v
        v = sign * np.asarray(objective(x), dtype=np.float64).reshape(len(cand), points * points)
        k = np.nanargmin(np.where(np.isfinite(v), v, np.inf), axis=1)
        i, j = np.divmod(k, points)
        keep &= (i > 0) & (i < points - 1) & (j > 0) & (j < points - 1)
        rows = np.arange(len(cand))
        cand = np.column_stack([a[rows, i, j], b[rows, i, j]])
        vals = sign * v[rows, k]
        half /= zoom
    inside = ((cand[:, 0] >= landscape.alpha[0]) & (cand[:, 0] <= landscape.alpha[-1])
              & (cand[:, 1] >= landscape.beta[0]) & (cand[:, 1] <= landscape.beta[-1]))
    found: list[tuple[float, float, float]] = []
    for (pa, pb), val in zip(cand[keep & inside], vals[keep & inside], strict=True):
        if all(np.hypot(pa - qa, pb - qb) > 2 * cell for qa, qb, _ in found):
            found.append((float(pa), float(pb), float(val)))
    return found


def _other_optima(ls: Landscape, optima: Sequence[tuple[float, float, float]]) -> list[tuple[float, float]]:
    """The optima to mark: all but the one at the best grid point (which has its own marker)."""
    best, cell = ls.best_offset, float(ls.alpha[1] - ls.alpha[0])
    return [(a, b) for a, b, _ in optima if np.hypot(a - best[0], b - best[1]) > 1.5 * cell]


def slice_grid_figure(rows: Sequence[Sequence[Landscape | None]], *,
                      mappings: Sequence[Sequence[ColorMapping | None]] | None = None,
                      titles: Sequence[Sequence[str | None]] | None = None,
                      row_labels: Sequence[str] | None = None, col_labels: Sequence[str] | None = None,
                      hessians: Sequence[np.ndarray | None] | None = None,
                      hessian_titles: Sequence[str] | None = None, title: str | None = None,
                      scale: str = "auto", panel: float = 2.7,
                      marks: Sequence[Sequence[Sequence[tuple[float, float, float]]]] | None = None) -> Figure:
    """A grid of contour panels, each drawn with its own entry of ``mappings`` (None: the panel's own scale).

    Like :func:`~landscape_gym.plotting.landscape_grid_figure`, but the mappings come from the caller, so
    panels of different figures (Fig. 5 and 7) or chosen groups of panels (Fig. 9) share colour limits.
    ``col_labels`` head the first row, ``titles`` every panel (each title is followed by the extent);
    ``hessians`` add a bottom row of symlog heatmaps; ``marks`` (per panel, from :func:`refined_optima`)
    are drawn as local optima, except the one at the best grid point.
    """
    other = None
    if marks is not None:
        other = [[[] if ls is None else _other_optima(ls, m) for ls, m in zip(r, mr, strict=True)]
                 for r, mr in zip(rows, marks, strict=True)]
    return landscape_grid_figure(rows, mappings=mappings, titles=titles, row_labels=row_labels,
                                 col_labels=col_labels, hessians=hessians, hessian_titles=hessian_titles,
                                 title=title, scale=scale, panel=panel, marks=other)
