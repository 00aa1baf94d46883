"""Local optima of a sampled landscape: the one rule the callbacks, the studies, the figures and the docs use.

**The rule.** A local optimum of a landscape sampled on a grid (a 2D slice, or a 1D curve) is a grid point

1. *off the border*: a border point has no neighbour on one side, so a valley or a slope that runs off the grid
   reads as an optimum there, and the grid cannot tell;
2. *strictly better than every finite neighbour* (8 on a 2D grid, 2 on a curve); NaN points are never optima;
3. when the objective is at hand, *still the best point of a finer grid around it* (:func:`refined_optima`): a
   point on the floor of a narrow valley that runs between grid points is better than its 8 neighbours without
   being an optimum, and refining the grid around it slides off along the valley. Refinement also locates each
   optimum more precisely than the grid.

Steps 1–2 are :func:`local_optima` (a mask; :func:`count_local_optima` counts it, optionally after a blur, for the
callbacks' ``landscape/local_optima`` scalars, which have no objective evaluations to spare); step 3 is
:func:`refined_optima`, which starts from :func:`local_optima`'s points. :func:`other_optima` leaves out the one at
a given point (the slice center, or the best grid point, which figures mark on their own).

A curve is a 1D array: a ``(1, n)`` array is a grid of one row, all border, so it has no optimum.

Example:
    >>> v = np.array([[3., 2., 3., 4.], [2., 0., 2., 4.], [3., 2., 1., 4.], [4., 4., 4., -1.]])
    >>> local_optima(v).astype(int).tolist()  # (3, 3) is the best point but on the border
    [[0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]
    >>> local_optima(np.array([3.0, 1.0, 2.0, 0.5, 4.0])).nonzero()[0].tolist()  # a curve
    [1, 3]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_choice, check_int, check_number
from landscape_gym.grid.landscape import Landscape, check_landscape
from landscape_gym.objectives.base import SENSES

__all__ = ["SAME_OPTIMUM_CELLS", "count_local_optima", "local_optima", "other_optima", "refined_optima"]

SAME_OPTIMUM_CELLS = 2.0
"""Refined optima closer than this many grid cells are one optimum (:func:`refined_optima` merges them,
:func:`other_optima` leaves out those this close to a point)."""


def local_optima(values: Any, sense: str = "min") -> np.ndarray:
    """Boolean mask of the grid points off the border that are strictly better than every finite neighbour.

    ``values``: a 2D grid (8 neighbours) or a 1D curve (2 neighbours); ``sense``: ``"min"`` (a cost) or ``"max"``.
    NaN points are never optima, and a NaN neighbour does not count against a point.
    """
    arr = check_array(values, "values", finite=False)
    if arr.ndim not in (1, 2):
        raise ValueError(f"`values` should be a 1D curve or a 2D grid. Received shape {arr.shape}")
    sense = check_choice(sense, "sense", SENSES)
    grid = arr[None, :] if arr.ndim == 1 else arr
    signed = grid if sense == "min" else -grid
    padded = np.pad(np.where(np.isfinite(signed), signed, np.inf), 1, constant_values=np.inf)
    n, m = grid.shape
    better = np.isfinite(signed)
    for di in ((0,) if arr.ndim == 1 else (-1, 0, 1)):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            better &= signed < padded[1 + di:1 + di + n, 1 + dj:1 + dj + m]
    better[:, [0, -1]] = False
    if arr.ndim == 2:
        better[[0, -1], :] = False
    return better[0] if arr.ndim == 1 else better


def count_local_optima(landscape: Landscape, blur_sigma: float | None = None) -> int:
    """Number of :func:`local_optima` of a slice (optionally after :meth:`Landscape.blurred`)."""
    landscape = check_landscape(landscape)
    blur_sigma = check_number(blur_sigma, "blur_sigma", low=0, optional=True)
    ls = landscape.blurred(blur_sigma) if blur_sigma else landscape
    return int(local_optima(ls.values, ls.sense).sum())


def refined_optima(objective: Any, landscape: Landscape, *, rounds: int = 4, points: int = 11,
                   zoom: float = 5.0) -> list[tuple[float, float, float]]:
    """The local optima ``(α, β, value)`` of a slice that survive refinement, best first.

    Each point of :func:`local_optima` is re-gridded ``rounds`` times with ``points`` × ``points`` points, first
    over ±1.5 grid cells, then ``zoom`` times finer around the best point found. A candidate whose best point lands
    on its sub-grid's border is an artifact of the grid (a valley floor running between grid points) and is
    dropped, as is one that leaves the slice; the survivors are merged within :data:`SAME_OPTIMUM_CELLS` grid
    cells, the better one kept. Every round of
    every candidate is one batch of objective evaluations (``objective``: the landscape's, ``(K, d)`` in, ``K``
    values out).
    """
    landscape = check_landscape(landscape)
    rounds = check_int(rounds, "rounds", low=1)
    points = check_int(points, "points", low=3)
    zoom = check_number(zoom, "zoom", low=1, low_open=True)
    idx = np.argwhere(local_optima(landscape.values, landscape.sense))
    if not idx.size:
        return []
    cell = _cell(landscape)
    cand = np.column_stack([landscape.alpha[idx[:, 0]], landscape.beta[idx[:, 1]]])
    cand, vals, keep = _refine(objective, landscape, cand, rounds, points, zoom)
    inside = ((cand[:, 0] >= landscape.alpha[0]) & (cand[:, 0] <= landscape.alpha[-1])
              & (cand[:, 1] >= landscape.beta[0]) & (cand[:, 1] <= landscape.beta[-1]))
    found: list[tuple[float, float, float]] = []
    sign = 1.0 if landscape.sense == "min" else -1.0
    for k in np.argsort(sign * vals, kind="stable"):
        far = all(np.hypot(cand[k, 0] - qa, cand[k, 1] - qb) > SAME_OPTIMUM_CELLS * cell for qa, qb, _ in found)
        if keep[k] and inside[k] and far:
            found.append((float(cand[k, 0]), float(cand[k, 1]), float(vals[k])))
    return found


def _refine(objective: Any, landscape: Landscape, cand: np.ndarray, rounds: int, points: int, zoom: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The candidates after ``rounds`` rounds of re-gridding, their values, and which stayed off their sub-grid's
    border in every round."""
    sign = 1.0 if landscape.sense == "min" else -1.0
    keep = np.ones(len(cand), dtype=bool)
    grid, half, plane = np.linspace(-1.0, 1.0, points), 1.5 * _cell(landscape), landscape.plane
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
    return cand, vals, keep


def _cell(landscape: Landscape) -> float:
    """The smaller grid step of a slice."""
    return float(min(np.diff(landscape.alpha).min(), np.diff(landscape.beta).min()))


def other_optima(optima: Sequence[tuple[float, float, float]], landscape: Landscape,
                 at: tuple[float, float] = (0.0, 0.0)) -> list[tuple[float, float, float]]:
    """The optima of ``optima`` (:func:`refined_optima` of ``landscape``) other than the one at the point ``at``
    (plane coordinates; default the slice center, or e.g. the best grid point, which figures mark on their own):
    those farther from it than :data:`SAME_OPTIMUM_CELLS` grid cells, the distance within which
    :func:`refined_optima` merges two.

    Example:
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> ab = np.linspace(-1.0, 1.0, 21)  # cells of 0.1
        >>> ls = Landscape(np.zeros((21, 21)), ab, ab, plane_from_directions(np.zeros(2), [1.0, 0], [0, 1.0]))
        >>> other_optima([(0.0, 0.15, 1.0), (0.5, 0.0, 3.0)], ls)
        [(0.5, 0.0, 3.0)]
    """
    within = SAME_OPTIMUM_CELLS * _cell(check_landscape(landscape))
    return [m for m in optima if np.hypot(m[0] - at[0], m[1] - at[1]) > within]
