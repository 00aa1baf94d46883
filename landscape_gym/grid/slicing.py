"""One slice, taken and logged: the sequence every landscape of a run goes through, in one place.

Holds:

- :func:`take_slice`: evaluate an objective on a grid over a plane already centred where the slice is taken,
  with the global random streams and thread count isolated
  (:func:`~landscape_gym.common.threads.isolated_global_state`), an optional time budget, the objective's
  ``simulated_steps`` counter left as it was, then save the :class:`~landscape_gym.grid.landscape.Landscape` and hand it
  to a sink (the TensorBoard writer). The SB3 callback, the CMA-ES hook, the offline command and the app's final slices
  all go through it.
- :class:`Slice`: one slice: its landscape, where it was saved, what was logged, how long it took.
- :class:`EmptySliceError`: a slice whose every value is NaN (every point failed or was cut): raised like any
  failure of a slice, so the callbacks count it (``landscape/errors``), warn and log it as a failed slice.
- :class:`LandscapeSink`: what a sink must offer (``log(landscape, step, *, eval_seconds, title, extra_scalars)``);
  :class:`~landscape_gym.callbacks.LandscapeTensorBoardWriter` is one. This module imports no TensorBoard.
- :class:`BudgetedObjective`: an objective that answers NaN ("not evaluated") for every batch that starts after a
  deadline, except the batch holding the slice centre, so a slice stops on time and always has its centre value.
- :func:`check_grid`: the checks of a logged slice's ``resolution`` (at least 3 points per axis) and ``extent``.
- ``policy_landscape``, ``trajectory_landscape`` (deprecated): a random slice around an SB3 model's actor
  or an action sequence; :func:`take_slice` of the objective on ``make_plane("random", ...)``
  (:func:`~landscape_gym.analysis.plane_kinds.make_plane`) takes it.
- :func:`check_center_name`: the check of a slice's center name.
- :func:`uncounted`: the objective's ``simulated_steps`` counter put back after evaluations that are not the
  optimizer's (a slice, a curvature probe, a line).

Every slice names its center, what the point at (0, 0) is, in ``landscape.metadata["center"]`` (``center_name=``):
a key of :data:`landscape_gym.plotting.CENTER_LABELS` (``"policy"``: the current policy during training,
``"cmaes_mean"``: the CMA-ES mean, ``"optimum"``: the best point an optimizer found, ...) or a text of its own
(``"trained policy"``, ``"checkpoint"``). Figures name the center marker after it; it is saved with the slice.

Example:
    >>> import tempfile
    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> from landscape_gym.grid.planes import random_plane
    >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     result = take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=5, save_to=f"{d}/ls")
    ...     result.path.name, result.landscape.values.shape, result.landscape.center_value
    ('ls.npz', (5, 5), 0.0)
"""

from __future__ import annotations

import json
import numbers
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from landscape_gym.common.deprecation import renamed_attributes, warn_deprecated
from landscape_gym.common.threads import isolated_global_state
from landscape_gym.common.validation import check_bool, check_int, check_mapping, check_number, check_pair, check_path
from landscape_gym.grid.chunk_store import _json_default
from landscape_gym.grid.landscape import Landscape, check_objective_and_plane, evaluate, grid_coordinates
from landscape_gym.grid.planes import Plane, normalization_shapes, random_plane
from landscape_gym.objectives.base import Objective, ObjectiveWrapper

if TYPE_CHECKING:
    import os

__all__ = [
    "BudgetedObjective",
    "EmptySliceError",
    "LandscapeSink",
    "Slice",
    "check_center_name",
    "check_grid",
    "take_slice",
    "uncounted",
]


class BudgetedObjective(ObjectiveWrapper):
    """``objective`` until ``deadline`` (a ``time.perf_counter()`` value), then NaN for every later batch.

    ``None`` means no deadline. A batch that contains ``keep`` (default the objective's center; :func:`take_slice`
    gives the plane's) is evaluated whatever the time. ``cut`` counts the points left unevaluated. The objective's
    per-point diagnostics pass through (NaN for the points cut).

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> f = IllConditionedQuadratic(dim=2, k=1, eps=0.0)
        >>> late = BudgetedObjective(f, deadline=0.0)  # already past
        >>> late(np.ones((2, 2))).tolist(), late(np.zeros((1, 2))).tolist(), late.cut
        ([nan, nan], [0.0], 2)
    """

    def __init__(self, objective: Objective, deadline: float | None, keep: np.ndarray | None = None) -> None:
        super().__init__(objective)
        self.deadline = deadline
        self.keep = np.asarray(objective.center if keep is None else keep, dtype=np.float64)
        self.cut = 0

    def _late(self, X: np.ndarray) -> bool:
        """Past the deadline, and ``keep`` not in the batch: the batch is cut (and counted)."""
        late = (self.deadline is not None and time.perf_counter() > self.deadline
                and not np.any(np.all(X == self.keep, axis=1)))
        self.cut += X.shape[0] if late else 0
        return late

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return np.full(X.shape[0], np.nan) if self._late(X) else self.objective(X)

    def _evaluate_with_diagnostics(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        if self._late(X):  # a cut point's statistics are NaN too
            return np.full(X.shape[0], np.nan), {name: np.full(X.shape[0], np.nan) for name in self.diagnostic_names}
        return self.objective.evaluate_with_diagnostics(X)


class EmptySliceError(RuntimeError):
    """A slice whose every value is NaN: the objective failed (or gave a non-finite value) at every point, or a
    time budget cut every batch but the center's and the center failed too. Nothing is saved or logged.

    :attr:`landscape` is the evaluated grid (all NaN, with its per-point diagnostics), for a look at why.
    """

    def __init__(self, message: str, landscape: Landscape) -> None:
        super().__init__(message)
        self.landscape = landscape
        """The all-NaN landscape."""


def _check_not_empty(landscape: Landscape, objective: Objective, cut: int) -> None:
    """Raise :class:`EmptySliceError` when ``landscape`` has no finite value."""
    if np.isfinite(landscape.values).any():
        return
    n = landscape.values.size
    why = f" ({cut} of them cut by `max_eval_seconds`)" if cut else ""
    raise EmptySliceError(
        f"the slice of {objective.name!r} has no finite value: all {n} points of its {landscape.values.shape[0]} × "
        f"{landscape.values.shape[1]} grid are NaN{why}: the objective failed or gave a non-finite value at every "
        "point it evaluated, the center included; nothing was saved or logged", landscape)


def _check_json(value: dict[str, Any], name: str) -> None:
    try:
        json.dumps(value, default=_json_default)
    except (TypeError, ValueError) as err:
        raise TypeError(f"`{name}` should be plain JSON (numbers, texts, lists, dicts, numpy scalars and arrays): "
                         f"it is saved with the slice. Received {value!r} ({err})") from None


@runtime_checkable
class LandscapeSink(Protocol):
    """Where a slice is logged: ``log`` writes one landscape at ``step`` and returns its scalars."""

    def log(self, landscape: Landscape, step: int, *, eval_seconds: float | None = None, title: str | None = None,
            extra_scalars: dict[str, float] | None = None) -> dict[str, float]: ...


@dataclass(frozen=True)
class Slice:
    """One slice: its landscape, where it was saved, what was logged, how long it took (what :func:`take_slice`
    returns)."""

    landscape: Landscape
    """The evaluated grid (NaN where a time budget cut it)."""
    path: Path | None = None
    """The saved ``.npz`` (next to its ``.json``), or None when ``save_to`` was not given."""
    scalars: dict[str, float] = field(default_factory=dict)
    """What the sink logged (center and best value, κ_2D, ...); empty without a sink."""
    seconds: float = 0.0
    """Wall-clock seconds of the evaluation (what the sink gets as ``eval_seconds``)."""


def _check_sink_arguments(sink: Any, step: Any, title: Any, extra_scalars: Any
                          ) -> tuple[dict[str, float] | None, int | None]:
    """What :func:`take_slice` hands its sink, checked: ``extra_scalars`` (str -> number) and ``step``."""
    if title is not None and not isinstance(title, str):
        raise ValueError(f"`title` should be None or a str. Received {title!r}")
    if extra_scalars is not None:
        extra_scalars = check_mapping(extra_scalars, "extra_scalars")
        for key, value in extra_scalars.items():
            if not isinstance(key, str) or not isinstance(value, numbers.Real):
                raise ValueError(f"`extra_scalars` should map str names to numbers (inf and NaN allowed). Received "
                                 f"{key!r}: {value!r}")
    if sink is not None:
        if not callable(getattr(sink, "log", None)):
            raise TypeError(f"`sink` should have a `log(landscape, step, ...)` method. Received {type(sink).__name__}")
        step = check_int(step, "step", low=0)
    return extra_scalars, step


def take_slice(
    objective: Objective,
    plane: Plane,
    *,
    extent: float | tuple[float, float],
    resolution: int | tuple[int, int],
    batch_size: int | None = None,
    max_eval_seconds: float | None = None,
    metadata: dict[str, Any] | None = None,
    save_to: str | os.PathLike | None = None,
    sink: LandscapeSink | None = None,
    step: int | None = None,
    title: str | None = None,
    extra_scalars: dict[str, float] | None = None,
    progress: bool = False,
    center_name: str | None = None,
) -> Slice:
    """Evaluate ``objective`` on a ``resolution`` grid of half-width ``extent`` over ``plane``, save and log it.

    ``plane`` is already centred where the slice is taken (:meth:`Plane.at`). Points go to the objective
    ``batch_size`` at a time (default: one grid row). The whole sequence runs under
    :func:`~landscape_gym.common.threads.isolated_global_state`, so the global random streams (numpy, python, torch) and
    torch's thread count are what they were, and the objective's ``simulated_steps`` counter (when it has one) is
    put back, so a step budget counts only optimization steps. With ``max_eval_seconds``, batches started after
    the deadline are NaN ("not evaluated"), except the one holding ``plane.center``. ``save_to`` is a path stem
    (:meth:`Landscape.save <landscape_gym.grid.landscape.Landscape.save>`); ``sink.log`` gets the landscape at
    ``step`` with ``title`` and ``extra_scalars``. ``center_name`` says what the center is (saved as
    ``metadata["center"]``, see the module's docstring); default: what ``metadata`` says, if anything.

    A slice whose every value is NaN raises :class:`EmptySliceError` (nothing saved or logged), like any failed
    slice. Every argument is checked before any evaluation (``metadata`` must be plain JSON when it is saved:
    ``TypeError`` otherwise, as :meth:`Landscape.save <landscape_gym.grid.landscape.Landscape.save>` gives).
    """
    check_objective_and_plane(objective, plane, same_dim=False)  # the dimensions: evaluate, after the rest
    grid_coordinates(extent, resolution)  # `extent` and `resolution`, before _row_length reads them
    metadata = check_mapping(metadata, "metadata")
    if center_name is not None:
        metadata = {**metadata, "center": check_center_name(center_name)}
    if batch_size is not None:
        batch_size = check_int(batch_size, "batch_size", low=1, optional=True)
    max_eval_seconds = check_number(max_eval_seconds, "max_eval_seconds", low=0, low_open=True, optional=True)
    progress = check_bool(progress, "progress")
    save_to = check_path(save_to, "save_to", optional=True, what="path stem (of <stem>.npz and <stem>.json)")
    if save_to is not None:
        _check_json(metadata, "metadata")
    extra_scalars, step = _check_sink_arguments(sink, step, title, extra_scalars)
    if batch_size is None:
        batch_size = _row_length(resolution)
    t0 = time.perf_counter()
    with isolated_global_state():
        with uncounted(objective):
            deadline = None if max_eval_seconds is None else t0 + max_eval_seconds
            budgeted = objective if deadline is None else BudgetedObjective(objective, deadline, keep=plane.center)
            landscape = evaluate(budgeted, plane, extent, resolution, batch_size=batch_size, progress=progress,
                                 metadata=metadata)
        seconds = time.perf_counter() - t0
        _check_not_empty(landscape, objective, budgeted.cut if isinstance(budgeted, BudgetedObjective) else 0)
        path = None if save_to is None else landscape.save(save_to)
        scalars: dict[str, float] = {}
        if sink is not None:
            scalars = sink.log(landscape, int(step or 0), eval_seconds=seconds, title=title,
                               extra_scalars=extra_scalars)
    return Slice(landscape=landscape, path=path, scalars=dict(scalars), seconds=seconds)


@contextmanager
def uncounted(objective: Any) -> Iterator[None]:
    """Put the objective's ``simulated_steps`` counter (when it has one) back to its value on entry, on any exit:
    evaluations for landscapes, curvature probes and lines do not spend an optimizer's step budget.

    Example:
        >>> class Counting:
        ...     simulated_steps = 10
        >>> f = Counting()
        >>> with uncounted(f):
        ...     f.simulated_steps += 500
        >>> f.simulated_steps
        10
    """
    before = getattr(objective, "simulated_steps", None)
    try:
        yield
    finally:
        if before is not None:
            objective.simulated_steps = before


def check_grid(resolution: Any, extent: Any, *, min_resolution: int = 3) -> tuple[int, int]:
    """``resolution`` as a pair of ints >= ``min_resolution`` (``ValueError`` otherwise); ``extent`` checked too.

    Three points per axis is the least a local quadratic fit (κ_2D) and an optimum count need, which every logged
    slice reports.

    Example:
        >>> check_grid(11, 1.0), check_grid((5, 7), (1.0, 2.0))
        ((11, 11), (5, 7))
        >>> check_grid(2, 1.0)
        Traceback (most recent call last):
        ...
        ValueError: `resolution` should be an int >= 3. Received 2
    """
    res = check_pair(resolution, "resolution", lambda v, name: check_int(v, name, low=min_resolution))
    grid_coordinates(extent, res)  # validates `extent`
    return res


def check_center_name(name: Any, arg: str = "center_name") -> str:
    """``name`` if it is a non-empty text (a key of ``CENTER_LABELS`` or a text of its own), else ``ValueError``.

    Example:
        >>> check_center_name("optimum"), check_center_name("trained policy")
        ('optimum', 'trained policy')
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"`{arg}` should be a non-empty text: 'policy', 'cmaes_mean', 'best', 'optimum', 'origin', "
                         f"'center' or a name of its own. Received {name!r}")
    return name


def _row_length(resolution: Any) -> int:
    """Points along the second axis of a ``resolution`` (an int or a pair): one grid row."""
    if isinstance(resolution, list | tuple | np.ndarray):
        return int(resolution[1]) if len(resolution) == 2 else 1
    return int(resolution)


__getattr__ = renamed_attributes(__name__, {"SliceResult": (Slice, "landscape_gym.grid.Slice")}, since="0.3")


_REPLACEMENT = 'take_slice(objective, make_plane("random", ...), ...)'
"""What the deprecated random slices are (:func:`~landscape_gym.analysis.plane_kinds.make_plane`)."""


def policy_landscape(model: Any, make_env: Any, *, resolution: int = 51, extent: float = 1.0, episodes: int = 1,
                     deterministic: bool = True, normalization: str = "filter", seed: int = 0,
                     max_steps: int | None = None, progress: bool = False,
                     center_name: str = "policy") -> Landscape:
    """Deprecated: use ``take_slice(objective, make_plane("random", ...), ...)``.

    Mean return of ``episodes`` episodes on a ``resolution``² grid around ``model``'s actor: the landscape of the
    slice by :func:`take_slice` of ``SB3PolicyObjective(model, make_env, n_episodes=episodes, max_steps=max_steps,
    deterministic=deterministic, seed=seed)`` (built with the global random streams left as they were, closed
    after) on ``make_plane("random", f.center, objective=f, seed=seed, normalization=normalization)``, one grid row
    per batch, ``metadata={"kind": "policy", "algorithm": type(model).__name__}``.
    """
    warn_deprecated("landscape_gym.grid.slicing.policy_landscape",
                    f"{_REPLACEMENT} of objective = SB3PolicyObjective(model, make_env, ...)", since="0.3",
                    skip_files=(__file__,))
    from landscape_gym.objectives.policy import SB3PolicyObjective

    check_center_name(center_name)
    deterministic = check_bool(deterministic, "deterministic")
    progress = check_bool(progress, "progress")
    with isolated_global_state():
        f = SB3PolicyObjective(model, make_env, n_episodes=episodes, max_steps=max_steps,
                               deterministic=deterministic, seed=seed)
        try:
            plane = random_plane(f.center, seed=seed, normalization=normalization,
                                 shapes=normalization_shapes(f, normalization))
            return take_slice(f, plane, extent=extent, resolution=resolution, batch_size=resolution,
                              progress=progress, center_name=center_name,
                              metadata={"kind": "policy", "algorithm": type(model).__name__}).landscape
        finally:
            f.close()


def trajectory_landscape(objective: Any, center: np.ndarray, *, resolution: int = 51, extent: float = 1.0,
                         normalization: str = "unit", seed: int = 0, progress: bool = False,
                         center_name: str = "center") -> Landscape:
    """Deprecated: use ``take_slice(objective, make_plane("random", ...), ...)``.

    Return of the action sequences on a ``resolution``² grid around ``center``: the landscape of the slice by
    :func:`take_slice` of ``objective`` on ``make_plane("random", center, seed=seed, normalization=normalization)``,
    the whole grid in one batch, ``metadata={"kind": "trajectory"}``.
    """
    warn_deprecated("landscape_gym.grid.slicing.trajectory_landscape", _REPLACEMENT, since="0.3",
                    skip_files=(__file__,))
    check_center_name(center_name)
    progress = check_bool(progress, "progress")
    plane = random_plane(np.asarray(center, dtype=np.float64), seed=seed, normalization=normalization)
    return take_slice(objective, plane, extent=extent, resolution=resolution, batch_size=resolution * resolution,
                      progress=progress, metadata={"kind": "trajectory"}, center_name=center_name).landscape
