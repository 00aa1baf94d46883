"""The objective contract: a batch of parameter vectors in, one number per vector out.

Holds:

- :class:`Objective`: the base class every objective derives from. ``objective(X)`` takes ``X`` of
  shape ``(K, d)`` and returns ``(K,)`` float64 values; it validates the input once and then calls the
  subclass's ``_evaluate``. ``dim``, ``center`` (the point a landscape is drawn around, e.g. the known
  optimum) and ``sense`` (``"min"`` for a cost, ``"max"`` for a reward or return) are plain attributes.
- :class:`ObjectiveWrapper`: the base of objectives that wrap another (a time budget, a call counter): the
  contract is the wrapped objective's, and every other attribute is read from it.
- :func:`check_points`: the shared input validation.

Per-point statistics (optional): an objective whose value comes from simulated episodes lists the statistics of
an evaluation in ``diagnostic_names`` (episode length, termination fraction, return spread, simulated steps: see
:mod:`landscape_gym.objectives.diagnostics`) and implements ``_evaluate_with_diagnostics``;
``objective.evaluate_with_diagnostics(X)`` then gives the values of ``objective(X)`` together with those
statistics of the same rollouts. Every other objective needs nothing: it has no statistics (an empty dict).

Values of ``NaN`` mean "this point failed or was not evaluated"; they are never encoded as ``<= 0``,
because returns can be negative.

This module imports nothing of the project: it is the contract every other layer builds on
(:class:`~landscape_gym.objectives.torch_objective.TorchObjective` adds autograd on top of it).
"""

from __future__ import annotations

import numbers
from typing import Any, Literal

import numpy as np

__all__ = ["SENSES", "Objective", "ObjectiveWrapper", "check_points", "check_sense"]

Sense = Literal["min", "max"]
SENSES: tuple[str, ...] = ("min", "max")


def check_sense(sense: str) -> Sense:
    """Validate an optimization sense (``"min"`` for costs, ``"max"`` for rewards)."""
    if sense not in SENSES:
        raise ValueError(f"`sense` should be one of {SENSES}. Received {sense!r}")
    return sense  # type: ignore[return-value]


def check_points(X: Any, dim: int, name: str = "X") -> np.ndarray:
    """Return ``X`` as a float64 array of shape ``(K, dim)``; a single ``(dim,)`` vector is refused.

    Raises ``ValueError`` naming ``name`` and what is allowed for entries that are not real numbers (texts,
    ``None``, complex numbers, booleans, ragged lists), a wrong shape or non-finite entries (numpy's own
    "could not convert string to float" names no argument).

    Example:
        >>> check_points([[1, 2]], 2).dtype
        dtype('float64')
        >>> check_points([["a", "b"]], 2)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: `X` should be a batch of K parameter vectors: real numbers (int or float) ... of type str: ...
    """
    if isinstance(X, np.ndarray) and X.dtype == np.float64:
        arr = X  # the common case, as fast as before
    else:
        arr = _real_array(X, dim, name)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(
            f"`{name}` should have shape (K, {dim}) (a batch of K parameter vectors). Received shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
        raise ValueError(f"`{name}` should be finite. Received {bad} row(s) with NaN or inf")
    return arr


def _real_array(X: Any, dim: int, name: str) -> np.ndarray:
    """``X`` as float64 if its entries are real numbers; ``ValueError`` naming ``name`` otherwise."""
    why = None
    raw = None
    if isinstance(X, str | bytes):
        why = f"a {type(X).__name__}"
    else:
        try:
            raw = np.asarray(X)
        except (TypeError, ValueError) as err:  # ragged nesting
            why = f"an object numpy cannot make an array of ({err})"
    if raw is not None:
        kind = raw.dtype.kind
        if kind in "fiu":
            return raw.astype(np.float64, copy=False)
        if kind == "O":
            types = sorted({type(e).__name__ for e in raw.ravel()
                            if not isinstance(e, numbers.Real) or isinstance(e, bool)})
            if not types:
                return raw.astype(np.float64)
            why = f"entries of type {', '.join(types)}"
        else:
            why = {"U": "entries of type str", "S": "entries of type bytes", "c": "complex entries",
                   "b": "booleans"}.get(kind, f"an array of dtype {raw.dtype}")
    shown = repr(X)
    shown = shown if len(shown) <= 80 else shown[:77] + "..."
    raise ValueError(f"`{name}` should be a batch of K parameter vectors: real numbers (int or float) of shape "
                     f"(K, {dim}). Received {why}: {shown}")


class Objective:
    """A batched objective ``(K, d) -> (K,)``.

    Subclasses set ``dim``, ``center``, ``sense`` and ``name`` and implement ``_evaluate(X)`` for an
    already validated float64 array. ``label`` names the quantity for plots ("cost", "reward",
    "mean return").

    Example:
        >>> import numpy as np
        >>> class Sphere(Objective):
        ...     def __init__(self, dim):
        ...         super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="sphere")
        ...     def _evaluate(self, X):
        ...         return (X**2).sum(axis=1)
        >>> Sphere(3)(np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]]))
        array([5., 0.])
    """

    def __init__(
        self,
        *,
        dim: int,
        center: np.ndarray,
        sense: str,
        name: str,
        label: str | None = None,
    ) -> None:
        # The form of landscape_gym.common.validation.check_int, written out: this module imports nothing of the
        # project.
        if isinstance(dim, bool) or not isinstance(dim, numbers.Integral) or dim < 1:
            raise ValueError(f"`dim` should be an int >= 1. Received {dim!r}")
        self.dim = int(dim)
        try:
            center = np.asarray(center, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"`center` should be a vector of {self.dim} numbers. Received {center!r}") from None
        if center.shape != (self.dim,):
            raise ValueError(f"`center` should have shape ({self.dim},). Received {center.shape}")
        if not np.all(np.isfinite(center)):
            raise ValueError("`center` should be finite (the point a landscape is drawn around)")
        self.center = center
        self.sense: Sense = check_sense(sense)
        self.name = name
        self.label = label or ("cost" if self.sense == "min" else "reward")

    dim: int
    """Number of parameters of a point."""
    center: np.ndarray
    """The point a landscape is drawn around, shape ``(dim,)``."""
    sense: Sense
    """``"min"`` (a cost) or ``"max"`` (a reward or return)."""
    name: str
    """A short name for titles and file descriptions."""
    label: str
    """What the values are, for colour bars."""

    diagnostic_names: tuple[str, ...] = ()
    """Names of the per-point statistics :meth:`evaluate_with_diagnostics` gives besides the values (none here)."""

    def __call__(self, X: Any) -> np.ndarray:
        """Evaluate a batch of parameter vectors; returns float64 values of shape ``(K,)``."""
        arr = check_points(X, self.dim)
        return self._checked(self._evaluate(arr), arr.shape[0], "_evaluate")

    def evaluate_with_diagnostics(self, X: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The values of a batch, bit for bit as ``objective(X)`` gives them, and per-point statistics of the same
        evaluation (no second one).

        Returns ``(values, statistics)``: float64 values of shape ``(K,)`` and ``{name: (K,) float64}`` for every
        name of :attr:`diagnostic_names` (an empty dict for an objective without statistics).

        Example:
            >>> import numpy as np
            >>> class Sphere(Objective):
            ...     def __init__(self):
            ...         super().__init__(dim=2, center=np.zeros(2), sense="min", name="sphere")
            ...     def _evaluate(self, X):
            ...         return (X**2).sum(axis=1)
            >>> Sphere().evaluate_with_diagnostics(np.ones((1, 2)))
            (array([2.]), {})
        """
        arr = check_points(X, self.dim)
        values, stats = self._evaluate_with_diagnostics(arr)
        k = arr.shape[0]
        values = self._checked(values, k, "_evaluate_with_diagnostics")
        if not isinstance(stats, dict) or set(stats) != set(self.diagnostic_names):
            raise RuntimeError(f"{type(self).__name__}._evaluate_with_diagnostics returned statistics "
                               f"{sorted(stats) if isinstance(stats, dict) else stats!r}, expected "
                               f"{sorted(self.diagnostic_names)}")
        return values, {name: self._checked(stats[name], k, f"_evaluate_with_diagnostics()[1][{name!r}]")
                        for name in self.diagnostic_names}

    def _checked(self, values: Any, k: int, what: str) -> np.ndarray:
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (k,):
            raise RuntimeError(f"{type(self).__name__}.{what} returned shape {values.shape}, expected ({k},)")
        return values

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _evaluate_with_diagnostics(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Values and statistics of an already validated batch; by default the values alone."""
        return self._evaluate(X), {}

    def metadata(self) -> dict[str, Any]:
        """Plain-data description stored with every landscape (JSON-serializable)."""
        return {"name": self.name, "dim": self.dim, "sense": self.sense, "label": self.label}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, dim={self.dim}, sense={self.sense!r})"


class ObjectiveWrapper(Objective):
    """An objective that wraps another one, as ``gymnasium.Wrapper`` wraps an env.

    The contract (``dim``, ``center``, ``sense``, ``name``, ``label``, :attr:`diagnostic_names`, :meth:`metadata`)
    is the wrapped objective's, values and per-point statistics pass through unchanged, and any other attribute
    (``simulated_steps``, ``shapes``, ``engine_choice``, ...) is read from the wrapped objective, so a wrapper
    never hides what the objective it wraps offers. A subclass overrides ``_evaluate`` (and
    ``_evaluate_with_diagnostics`` where the statistics change too) and calls ``self.objective``.

    Example:
        >>> import numpy as np
        >>> class Sphere(Objective):
        ...     simulated_steps = 0
        ...     def __init__(self):
        ...         super().__init__(dim=2, center=np.zeros(2), sense="min", name="sphere")
        ...     def _evaluate(self, X):
        ...         return (X**2).sum(axis=1)
        >>> class Counted(ObjectiveWrapper):
        ...     calls = 0
        ...     def _evaluate(self, X):
        ...         self.calls += 1
        ...         return self.objective(X)
        >>> f = Counted(Sphere())
        >>> f(np.ones((3, 2))).tolist(), f.calls, f.name, f.simulated_steps, f.unwrapped.name
        ([2.0, 2.0, 2.0], 1, 'sphere', 0, 'sphere')
    """

    def __init__(self, objective: Objective) -> None:
        if not isinstance(objective, Objective):
            raise TypeError(f"`objective` should be a landscape_gym Objective. Received {type(objective).__name__}")
        super().__init__(dim=objective.dim, center=objective.center, sense=objective.sense, name=objective.name,
                         label=objective.label)
        self.objective = objective
        """The wrapped objective."""
        self.diagnostic_names = objective.diagnostic_names

    def __getattr__(self, name: str) -> Any:
        # Called only for attributes the wrapper itself lacks. Dunder names and `objective` (absent while a pickle
        # is restored) are never forwarded.
        if name.startswith("__") or name == "objective":
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(self.objective, name)

    @property
    def unwrapped(self) -> Objective:
        """The innermost objective, under every wrapper."""
        inner = self.objective
        return inner.unwrapped if isinstance(inner, ObjectiveWrapper) else inner

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self.objective(X)

    def _evaluate_with_diagnostics(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        return self.objective.evaluate_with_diagnostics(X)

    def metadata(self) -> dict[str, Any]:
        return self.objective.metadata()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.objective!r})"
