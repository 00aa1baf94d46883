"""Plain data of a CMA-ES run: what hooks see after a generation, and what a run returns.

Holds:

- :class:`CovarianceFactors`: a frozen copy of the search covariance's factors at one generation (full ``C``
  with pycma's ``sigma_vec`` scaling, the sep-CMA diagonal, or VkD's ``D``, ``V``, ``S``), with its
  :meth:`~CovarianceFactors.principal_axes`.
- :class:`GenerationState`: the optimizer after one generation, as hooks receive it (no live optimizer).
- :class:`CMAResult`: the best point, its value and the per-generation history.
- :data:`HISTORY_KEYS`, :func:`history_arrays`: the per-generation series of :attr:`CMAResult.history`.
- :func:`frozen_array`: a read-only float64 copy.

Every array here is a read-only copy, so a hook can neither change the optimizer through what it receives nor
see it change in later generations. This module imports neither pycma nor anything above numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_choice, check_int
from landscape_gym.objectives.base import Objective

__all__ = ["HISTORY_KEYS", "CMAResult", "CovarianceFactors", "GenerationState", "frozen_array", "history_arrays"]

HISTORY_KEYS: tuple[str, ...] = ("generation", "evaluations", "simulated_steps", "best", "mean", "sigma")
"""Per-generation series of :attr:`CMAResult.history` (the first three are integers)."""

_INT_KEYS = frozenset({"generation", "evaluations", "simulated_steps"})

COVARIANCE_KINDS: dict[str, tuple[str, ...]] = {"full": ("C",), "diagonal": ("C",), "vkd": ("D", "V", "S")}
"""``kind`` of :class:`CovarianceFactors` -> the factors that kind needs."""


def frozen_array(a: Any) -> np.ndarray:
    """A read-only float64 copy of ``a``."""
    out = np.array(a, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


def _leading_eigenvectors(matvec: Callable[[np.ndarray], np.ndarray], dense: Callable[[], np.ndarray], d: int,
                          n: int) -> np.ndarray:
    """The ``n`` leading unit eigenvectors (columns, largest first) of a symmetric PSD operator, signs fixed."""
    if d <= 400 or n >= d - 1:
        w, v = np.linalg.eigh(dense())
        vecs = v[:, np.argsort(w)[::-1][:n]]
    else:
        from scipy.sparse.linalg import LinearOperator, eigsh

        op = LinearOperator((d, d), matvec=matvec, dtype=np.float64)
        w, v = eigsh(op, k=n, which="LA", v0=np.ones(d) / math.sqrt(d))
        vecs = v[:, np.argsort(w)[::-1]]
    # Fix the sign (largest-magnitude entry positive), so axes logged at different generations are comparable.
    idx = np.argmax(np.abs(vecs), axis=0)
    return vecs * np.sign(vecs[idx, np.arange(vecs.shape[1])])


@dataclass(frozen=True, eq=False)
class CovarianceFactors:
    """The search covariance at one generation, without ``sigma²``, as read-only copies of pycma's factors.

    ``kind`` says which factors are set: ``"full"`` (``C`` of shape (d, d)), ``"diagonal"`` (``C`` of shape (d,),
    sep-CMA) or ``"vkd"`` (``D`` (d,), ``V`` (k, d), ``S`` (k,): ``C = D (I + Vᵀ diag(S) V) D``). ``scaling`` is
    pycma's diagonal decoding ``sigma_vec``; the covariance is ``diag(scaling) C diag(scaling)``.
    """

    kind: str
    scaling: np.ndarray
    C: np.ndarray | None = None
    D: np.ndarray | None = None
    V: np.ndarray | None = None
    S: np.ndarray | None = None

    def __post_init__(self) -> None:
        check_choice(self.kind, "kind", tuple(COVARIANCE_KINDS))
        for name in COVARIANCE_KINDS[self.kind]:
            if getattr(self, name) is None:
                raise ValueError(f"`{name}` should be an array for kind={self.kind!r} (it needs "
                                 f"{', '.join(COVARIANCE_KINDS[self.kind])}). Received None")

    @property
    def dim(self) -> int:
        return int(self.scaling.size)

    def _factor(self, name: str) -> np.ndarray:
        """The factor ``name`` (``__post_init__`` made sure the kind's factors are set)."""
        value: np.ndarray | None = getattr(self, name)
        if value is None:
            raise ValueError(f"kind={self.kind!r} has no factor `{name}`")
        return value

    def _operator(self) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[], np.ndarray]]:
        """``(matvec, dense)`` of the covariance."""
        d, scaling = self.dim, self.scaling
        if self.kind == "vkd":
            D, V, S = self._factor("D") * scaling, self._factor("V"), self._factor("S")

            def matvec(x: np.ndarray) -> np.ndarray:
                y = D * np.ravel(x)
                return D * (y + V.T @ (S * (V @ y)))

            def dense() -> np.ndarray:
                C = np.eye(d) + (V.T * S) @ V
                return C * D[:, None] * D[None, :]
        elif self.kind == "diagonal":
            diag = self._factor("C") * scaling**2

            def matvec(x: np.ndarray) -> np.ndarray:
                return diag * np.ravel(x)

            def dense() -> np.ndarray:
                return np.diag(diag)
        else:
            C = self._factor("C")

            def matvec(x: np.ndarray) -> np.ndarray:
                return scaling * (C @ (scaling * np.ravel(x)))

            def dense() -> np.ndarray:
                return C * scaling[:, None] * scaling[None, :]
        return matvec, dense

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """The covariance times ``x`` (without forming it)."""
        return self._operator()[0](x)

    def dense(self) -> np.ndarray:
        """The covariance as a (d, d) array."""
        return self._operator()[1]()

    def principal_axes(self, n: int = 2) -> np.ndarray:
        """``(d, n)`` leading unit eigenvectors, largest first, each with its largest-magnitude entry positive.

        Dense ``eigh`` up to d = 400, Lanczos (``scipy.sparse.linalg.eigsh`` on :meth:`matvec`) above.
        """
        n = check_int(n, "n", low=1, high=self.dim)
        matvec, dense = self._operator()
        return _leading_eigenvectors(matvec, dense, self.dim, n)


@dataclass(frozen=True, eq=False)
class GenerationState:
    """The optimizer after one generation, as hooks receive it: plain, read-only data.

    The arrays are copies taken at this generation; ``objective`` is the objective being optimized (a hook may
    evaluate it, e.g. to slice a landscape around ``mean``).
    """

    generation: int
    """1-based, after ``tell``."""
    mean: np.ndarray
    """The CMA mean, shape (d,)."""
    sigma: float
    """The step size."""
    best_x: np.ndarray
    """Best point so far, shape (d,)."""
    best_value: float
    """Its value, in the objective's own sense (return or cost)."""
    population_values: np.ndarray
    """This generation's values, shape (popsize,), in the objective's own sense (NaN for a failed point)."""
    evaluations: int
    """Cumulative objective evaluations."""
    simulated_steps: int
    """Cumulative control steps (0 if the objective does not count them)."""
    objective: Objective
    """The objective being optimized."""
    covariance: CovarianceFactors = field(repr=False)
    """The search covariance's factors at this generation."""

    def principal_axes(self, n: int = 2) -> np.ndarray:
        """``(d, n)`` leading eigenvectors of the search covariance (full, sep-CMA and VkD alike).

        The covariance is pycma's ``C`` with its diagonal decoding ``sigma_vec`` applied
        (``diag(s) C diag(s)``; sep-CMA keeps its whole covariance in ``s``); ``sigma`` only scales it.
        See :meth:`CovarianceFactors.principal_axes`.
        """
        return self.covariance.principal_axes(n)


@dataclass(frozen=True)
class CMAResult:
    """What :func:`~landscape_gym.cmaes.run_cmaes` returns."""

    xbest: np.ndarray
    """Best point found, shape (d,)."""
    fbest: float
    """Its value, in the objective's own sense."""
    xmean: np.ndarray
    """The final CMA mean."""
    generations: int
    evaluations: int
    simulated_steps: int
    stop: dict[str, Any]
    """Why the run stopped: the budget that was reached, a hook, or pycma's own termination criteria."""
    history: dict[str, np.ndarray] = field(repr=False)
    """Per-generation arrays: ``generation``, ``evaluations``, ``simulated_steps``, ``best`` (best so far),
    ``mean`` (mean of the generation's values), ``sigma``."""


def history_arrays(rows: dict[str, list[float]]) -> dict[str, np.ndarray]:
    """The per-generation lists as arrays (int64 for the counters, float64 for the rest)."""
    return {k: np.asarray(v, dtype=np.int64 if k in _INT_KEYS else np.float64) for k, v in rows.items()}
