"""Per-point diagnostics of landscapes whose points are episodes: how long they ran, how they ended, how noisy.

A policy or trajectory objective scores a point by simulating episodes; besides the value (the mean return), the
same rollouts tell how long the episodes ran, whether they ended by termination (a fall) or by truncation (the
step limit), and how much their returns spread. These functions turn the per-episode results into per-point
statistics; nothing is simulated again.

Holds:

- :data:`POINT_STATISTICS`: the statistics of a point, in their order, and :data:`LABELS` (their plot texts
  with units).
- :func:`point_statistics`: the episodes of K points (``returns``, ``lengths``, ``terminated`` of a rollout) to
  ``{name: (K,) array}``.
- :func:`summarize`: plain numbers of a whole landscape (mean termination fraction, mean standard error, mean
  length, total simulated steps), for tables and TensorBoard scalars.
- :class:`WithDiagnostics`, :func:`split_rows`: an objective's values and statistics as one ``(K, 1 + m)``
  array (the rows a chunk of the landscape grid carries, in worker processes and on disk) and back;
  :class:`GridStatistics`: the statistics of a whole grid, collected chunk by chunk.
- :func:`check_diagnostics`, :func:`to_npz_arrays`, :func:`from_npz_arrays`: a landscape's diagnostics checked,
  and written to / read from its ``.npz`` file.

The statistics of a point whose N episodes were simulated as ``n`` rollouts (``n = N``, or ``n = 1`` when the N
episodes are known to be identical):

- ``length``: mean episode length in control steps;
- ``terminated``: fraction of the episodes that ended by termination (not truncation or the step limit);
- ``std``: sample standard deviation of the episode returns (``ddof=1``);
- ``stderr``: standard error of the mean return, ``std / sqrt(n)``;
- ``steps``: control steps simulated for the point (the sum of the ``n`` lengths).

Where ``n = 1``, one return has no spread to measure: ``std`` and ``stderr`` are 0 when that episode is known to
stand for every episode of the point (``identical=True``: the policy objective's episodes from a fixed start,
where resets with different seeds give the same observation, under a deterministic policy; a trajectory's one
open-loop episode from its checked fixed initial state), and NaN otherwise (one episode from a start that depends
on the reset seed, e.g. a policy objective with ``n_episodes=1`` on an env with random resets). A non-finite
return makes ``std`` and ``stderr`` NaN.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["LABELS", "NPZ_PREFIX", "POINT_STATISTICS", "GridStatistics", "WithDiagnostics", "check_diagnostics",
           "from_npz_arrays", "point_statistics", "split_rows", "summarize", "to_npz_arrays"]

POINT_STATISTICS: tuple[str, ...] = ("length", "terminated", "std", "stderr", "steps")
"""The per-point statistics of episode objectives, in the order chunks carry them (see the module docstring)."""

LABELS: dict[str, tuple[str, str]] = {
    "length": ("mean episode length", "control steps"),
    "terminated": ("episodes terminated", "fraction"),
    "std": ("return std. dev. over episodes", "return units"),
    "stderr": ("std. error of the mean return", "return units"),
    "steps": ("simulated steps", "control steps"),
}
"""``name: (quantity, unit)`` of each statistic, for panel titles and colour bars."""

NPZ_PREFIX = "diagnostic_"
"""Prefix of a diagnostic's array name in a landscape's ``.npz`` file (``diagnostic_length``, ...)."""

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*$")


def _episodes(value: Any, name: str, k: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim > 2 or arr.size == 0 or arr.size % k:
        raise ValueError(f"`{name}` should hold n episodes for each of k={k} points (a multiple of {k} entries, "
                         f"point-major). Received shape {np.shape(value)}")
    return arr.reshape(k, -1)


def point_statistics(returns: Any, lengths: Any, terminated: Any, k: int, *,
                     identical: bool = False) -> dict[str, np.ndarray]:
    """Per-point statistics of the episodes of ``k`` points: ``{name: (k,) float64}`` for :data:`POINT_STATISTICS`.

    Args:
        returns, lengths, terminated: one entry per episode, ``k * n`` of each, point-major (point ``p``'s
            episodes are entries ``p * n`` to ``p * n + n - 1``): a :class:`~landscape_gym.engines.RolloutResult`'s
            arrays, or ``(k, n)`` arrays.
        k: the number of points (an int >= 1).
        identical: the one simulated episode of each point stands for all of its episodes (``n = 1`` only): its
            ``std`` and ``stderr`` are 0 instead of NaN (see the module docstring).

    Example:
        >>> s = point_statistics([1.0, 3.0, 2.0, 2.0], [10, 30, 20, 20], [True, False, False, False], k=2)
        >>> {name: v.tolist() for name, v in s.items()}  # doctest: +NORMALIZE_WHITESPACE
        {'length': [20.0, 20.0], 'terminated': [0.5, 0.0], 'std': [1.4142135623730951, 0.0],
         'stderr': [1.0, 0.0], 'steps': [40.0, 40.0]}
        >>> point_statistics([5.0], [7], [False], k=1)["stderr"].tolist()
        [nan]
    """
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
        raise ValueError(f"`k` should be an int >= 1 (the number of points). Received {k!r}")
    if not isinstance(identical, bool):
        raise ValueError(f"`identical` should be a bool. Received {identical!r}")
    r = _episodes(returns, "returns", k).astype(np.float64)
    n = r.shape[1]
    lens = _episodes(lengths, "lengths", k).astype(np.float64)
    term = _episodes(terminated, "terminated", k).astype(bool)
    if lens.shape != r.shape or term.shape != r.shape:
        raise ValueError(f"`returns`, `lengths` and `terminated` should have the same number of episodes. Received "
                         f"{np.size(returns)}, {np.size(lengths)} and {np.size(terminated)}")
    if n >= 2:
        with np.errstate(invalid="ignore"):
            std = r.std(axis=1, ddof=1)
        stderr = std / np.sqrt(n)
    else:
        std = np.zeros(k) if identical else np.full(k, np.nan)
        stderr = std.copy()
    finite = np.isfinite(r).all(axis=1)
    return {"length": lens.mean(axis=1), "terminated": term.mean(axis=1),
            "std": np.where(finite, std, np.nan), "stderr": np.where(finite, stderr, np.nan),
            "steps": lens.sum(axis=1)}


def _mean(a: np.ndarray) -> float:
    finite = a[np.isfinite(a)]
    return float(finite.mean()) if finite.size else float("nan")


def summarize(source: Any) -> dict[str, float]:
    """Plain numbers of a landscape's diagnostics (give the landscape, or its ``diagnostics`` mapping).

    Keys, for the statistics present (an empty dict when there are none): ``mean_length``, ``mean_terminated``
    (the mean termination fraction over the points), ``mean_std``, ``mean_stderr``, ``max_stderr``,
    ``total_steps`` (the control steps simulated for the points, when they were evaluated), and, for a landscape,
    ``relative_stderr``: ``mean_stderr`` over the range of the finite values (well below 1: the slice's shapes
    stand above the noise of its N-episode means). Means skip NaN points; NaN when no point has a finite value.

    Example:
        >>> summarize({"length": np.array([[10.0, 20.0]]), "terminated": np.array([[1.0, 0.0]]),
        ...            "stderr": np.array([[0.5, np.nan]]), "steps": np.array([[10.0, 20.0]])})
        {'mean_length': 15.0, 'mean_terminated': 0.5, 'mean_stderr': 0.5, 'max_stderr': 0.5, 'total_steps': 30.0}
    """
    diagnostics = getattr(source, "diagnostics", source)
    if not isinstance(diagnostics, Mapping):
        raise ValueError(f"`source` should be a Landscape or a mapping of diagnostics. Received "
                         f"{type(source).__name__}")
    d = {name: np.asarray(a, dtype=np.float64) for name, a in diagnostics.items()}
    out: dict[str, float] = {}
    for name in ("length", "terminated", "std", "stderr"):
        if name in d:
            out[f"mean_{name}"] = _mean(d[name])
    if "stderr" in d:
        finite = d["stderr"][np.isfinite(d["stderr"])]
        out["max_stderr"] = float(finite.max()) if finite.size else float("nan")
    if "steps" in d:
        out["total_steps"] = float(np.nansum(d["steps"]))
    values = None if isinstance(source, Mapping) else getattr(source, "values", None)
    if "stderr" in d and values is not None:
        v = np.asarray(values, dtype=np.float64)
        v = v[np.isfinite(v)]
        span = float(v.max() - v.min()) if v.size else 0.0
        out["relative_stderr"] = out["mean_stderr"] / span if span > 0 else float("nan")
    return out


class WithDiagnostics:
    """An objective whose calls return its values and statistics as one ``(K, 1 + m)`` float64 array.

    Column 0 holds ``objective(X)``'s values (bit for bit), columns ``1..m`` the statistics of
    ``objective.diagnostic_names`` in that order: the rows a chunk of the landscape grid carries through worker
    processes and on disk (:func:`split_rows` reads them back). It pickles when the objective does.
    """

    def __init__(self, objective: Any) -> None:
        self.objective = objective
        """The wrapped objective (with ``evaluate_with_diagnostics`` and ``diagnostic_names``)."""
        self.names: tuple[str, ...] = tuple(objective.diagnostic_names)
        """The statistics of columns ``1..m``."""

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """``(K, 1 + m)`` rows: values, then the statistics."""
        values, stats = self.objective.evaluate_with_diagnostics(X)
        return np.column_stack([values, *(stats[name] for name in self.names)]).astype(np.float64, copy=False)


class GridStatistics:
    """The per-point statistics of a landscape grid of ``n_points``, collected chunk by chunk with its values.

    ``function`` is what the chunks are evaluated with: ``objective`` itself when it has no statistics
    (``diagnostic_names`` empty: chunks are ``(size,)`` values, as ever), else :class:`WithDiagnostics` (chunks
    are ``(size, columns)`` rows). :meth:`put` takes a finished or stored chunk and returns its values;
    :meth:`finish` gives the statistics as arrays (NaN at the points of a stored chunk of values alone).

    Example:
        >>> class Episodes:
        ...     diagnostic_names = ("length",)
        ...     def evaluate_with_diagnostics(self, X):
        ...         return X[:, 0], {"length": 10 * X[:, 0]}
        >>> grid = GridStatistics(Episodes(), n_points=3)
        >>> grid.put(0, grid.function(np.array([[1.0], [2.0]]))).tolist(), grid.put(2, grid.function(np.ones((1, 1))))
        ([1.0, 2.0], array([1.]))
        >>> grid.finish((1, 3))["length"].tolist()
        [[10.0, 20.0, 10.0]]
    """

    def __init__(self, objective: Any, n_points: int) -> None:
        self.names: tuple[str, ...] = tuple(getattr(objective, "diagnostic_names", ()))
        """The statistics collected (``objective.diagnostic_names``)."""
        self.function: Any = WithDiagnostics(objective) if self.names else objective
        """The callable the chunks are evaluated with."""
        self.columns = 1 + len(self.names)
        """Columns of a chunk's rows (1: values alone)."""
        self._stats = np.full((n_points, len(self.names)), np.nan)
        self._bare = 0

    def chunk_shape(self, size: int) -> tuple[int, ...]:
        """The shape ``function`` returns for a chunk of ``size`` points."""
        return (size, self.columns) if self.names else (size,)

    def put(self, start: int, rows: np.ndarray) -> np.ndarray:
        """Keep the statistics of the chunk whose first point is ``start``; returns its values."""
        values, stats = split_rows(rows, len(self.names))
        self._stats[start:start + values.size] = stats
        self._bare += int(bool(self.names) and np.ndim(rows) == 1)
        return values

    def finish(self, shape: tuple[int, int], where: Any = None) -> dict[str, np.ndarray]:
        """The statistics as ``{name: array of shape}``; a warning names ``where`` if stored chunks lacked them
        (written before chunks carried statistics: their points have NaN statistics)."""
        if self._bare:
            warnings.warn(f"{self._bare} chunk(s) in {where} were stored without per-point diagnostics; their points "
                          "have NaN diagnostics", stacklevel=3)
        return {name: self._stats[:, i].reshape(shape) for i, name in enumerate(self.names)}


def split_rows(rows: Any, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(values (K,), statistics (K, m))`` of a chunk: ``(K, 1 + m)`` rows of :class:`WithDiagnostics`, or
    ``(K,)`` values alone (a chunk stored without statistics: they are NaN).

    Example:
        >>> v, s = split_rows(np.array([[1.0, 2.0, 3.0]]), 2)
        >>> v.tolist(), s.tolist(), split_rows(np.array([4.0]), 1)[1].tolist()
        ([1.0], [[2.0, 3.0]], [[nan]])
    """
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim == 1:
        return rows, np.full((rows.size, m), np.nan)
    if rows.ndim != 2 or rows.shape[1] != 1 + m:
        raise ValueError(f"`rows` should have shape (K,) or (K, {1 + m}). Received {rows.shape}")
    return rows[:, 0], rows[:, 1:]


def check_diagnostics(diagnostics: Any, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """``diagnostics`` as ``{name: float64 array of shape}``; names are identifiers (``[A-Za-z][A-Za-z0-9_]*``)."""
    if diagnostics is None:
        return {}
    if not isinstance(diagnostics, Mapping):
        raise ValueError(f"`diagnostics` should be a mapping of names to arrays of shape {shape}. Received "
                         f"{type(diagnostics).__name__}")
    out = {}
    for name, arr in diagnostics.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise ValueError(f"`diagnostics` names should be identifiers ([A-Za-z][A-Za-z0-9_]*). Received {name!r}")
        a = np.asarray(arr, dtype=np.float64)
        if a.shape != tuple(shape):
            raise ValueError(f"`diagnostics[{name!r}]` should have shape {tuple(shape)} (the values'). "
                             f"Received {a.shape}")
        out[name] = a
    return out


def to_npz_arrays(diagnostics: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays of a landscape's ``.npz`` file that hold its diagnostics (names prefixed :data:`NPZ_PREFIX`)."""
    return {NPZ_PREFIX + name: np.asarray(a, dtype=np.float64) for name, a in diagnostics.items()}


def from_npz_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The diagnostics among a ``.npz`` file's arrays (none in files written before landscapes carried them)."""
    return {key[len(NPZ_PREFIX):]: a for key, a in arrays.items() if key.startswith(NPZ_PREFIX)}
