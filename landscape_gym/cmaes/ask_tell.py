"""pycma's ask/tell in the objective's own sense, on a private random stream.

Holds:

- :data:`VARIANTS`: ``"full"`` (CMA-ES), ``"sep"`` (sep-CMA, diagonal covariance, for thousands of variables) and
  ``"vkd"`` (VkD-CMA, a diagonal plus rank-k covariance).
- :data:`RESERVED_OPTIONS`: the pycma options set here, which callers may not override.
- :func:`cma_options`: the pycma options of a run (population, sample stream, variant, no output).
- :func:`to_minimized`: values in the objective's sense → what pycma minimizes (``NaN`` → ``+inf``).
- :class:`StandardNormal`: the private, picklable sample stream.
- :class:`AskTell`: a ``cma.CMAEvolutionStrategy`` behind ``ask() -> (popsize, d) array``,
  ``tell(X, values)`` with values in the objective's sense, ``stop()``, and frozen copies of its mean, step
  size and covariance factors.

Randomness. pycma draws its samples from ``numpy.random`` unless given a ``randn`` option. Here every sample comes
from a private ``numpy.random.Generator(PCG64(seed))`` passed as ``randn``, so two runs with the same seed are
identical whatever the global generator's state. pycma seeds the global generator only when it samples from it,
so the ``seed`` option it is given has no effect; the caller still restores the global state after a run
(:func:`landscape_gym.common.threads.preserved_numpy_rng`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from landscape_gym.cmaes.state import CovarianceFactors, frozen_array
from landscape_gym.common.validation import (
    check_array,
    check_choice,
    check_int,
    check_mapping,
    check_number,
    check_seed,
)

__all__ = ["RESERVED_OPTIONS", "VARIANTS", "AskTell", "StandardNormal", "cma_options", "check_options",
           "to_minimized"]

VARIANTS: tuple[str, ...] = ("full", "sep", "vkd")
"""CMA-ES variants: full covariance, sep-CMA (diagonal), VkD-CMA (diagonal plus rank k)."""

RESERVED_OPTIONS: frozenset[str] = frozenset({"popsize", "seed", "randn", "maxiter", "maxfevals"})
"""pycma options :func:`cma_options` sets itself (budgets, population and sampling have their own arguments)."""


def check_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Further pycma options as a dict; refuses names pycma does not know and the :data:`RESERVED_OPTIONS`.

    A name is resolved as pycma resolves it (``cma.CMAOptions().corrected_key``: a unique prefix, any case), so
    a misspelt option fails here, naming ``options``, instead of deep inside pycma.
    """
    import cma

    out = check_mapping(options, "options")
    corrected = cma.CMAOptions().corrected_key
    for key in out:
        name = corrected(key) if isinstance(key, str) else None
        if name is None:
            raise ValueError(f"`options` holds {key!r}, which is not a pycma option (see cma.CMAOptions())")
        if name in RESERVED_OPTIONS or key in RESERVED_OPTIONS:
            raise ValueError(f"`options` may not set {key!r}; use run_cmaes's own argument")
    return out


def cma_options(*, popsize: int, seed: int, variant: str, randn: Callable[..., np.ndarray],
                options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """pycma options: ``popsize``, samples from ``randn``, no budget of its own, no output, then ``options``."""
    variant = check_choice(variant, "variant", VARIANTS)
    opts: dict[str, Any] = {
        "popsize": int(popsize),
        "seed": int(seed) + 1,  # unused by pycma with a `randn` of our own (see the module docstring)
        "randn": randn,
        "maxiter": np.inf,  # budgets are counted by the caller
        "maxfevals": np.inf,
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "signals_filename": "",  # no signals file is read
    }
    if variant == "sep":
        opts["CMA_diagonal"] = True
    elif variant == "vkd":
        from cma.restricted_gaussian_sampler import GaussVkDSampler

        opts = GaussVkDSampler.extend_cma_options(opts)
    opts.update(check_options(options))
    if variant == "vkd":
        # pycma builds the VkD sampler with `CMA_sampler_options` only: without its own `randn` it would draw
        # from numpy's global generator, and a run would depend on whatever state that generator is in.
        sampler_options = dict(opts.get("CMA_sampler_options") or {})
        if "randn" in sampler_options:
            raise ValueError("`options` may not set 'randn' in 'CMA_sampler_options'; the samples come from `seed`")
        opts["CMA_sampler_options"] = {**sampler_options, "randn": randn}
    return opts


def to_minimized(values: np.ndarray, sign: float) -> np.ndarray:
    """What pycma minimizes: ``sign × values`` (``sign`` = −1 for a maximized objective), ``NaN`` → ``+inf``.

    >>> to_minimized(np.array([1.0, np.nan, -2.0]), -1.0).tolist()
    [-1.0, inf, 2.0]
    """
    return np.where(np.isnan(values), np.inf, sign * values)


class StandardNormal:
    """``randn(*shape)``: standard normal samples from a private ``numpy.random.Generator(PCG64(seed))``.

    A class rather than a closure so that a strategy pickles (a checkpoint of a run): the generator's state goes
    with it, and an unpickled strategy draws the samples the uninterrupted one would have drawn.
    """

    def __init__(self, seed: int) -> None:
        self.rng = np.random.Generator(np.random.PCG64(int(seed)))

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class AskTell:
    """One pycma strategy: ask for a generation, tell its values in the objective's own sense.

    Args:
        x0: initial mean, shape (d,).
        sigma0: initial step size.
        popsize: candidates per generation.
        seed: seed of the private sample generator.
        variant: one of :data:`VARIANTS`.
        sense: ``"min"`` or ``"max"``: the sense of the values given to :meth:`tell`.
        options: further pycma options (not the :data:`RESERVED_OPTIONS`).

    ``es`` is the live ``cma.CMAEvolutionStrategy``; everything else this class returns is a copy. It pickles,
    with its sample stream (:class:`StandardNormal`), so a run can be checkpointed and resumed bit for bit.

    Example:
        >>> opt = AskTell(np.ones(3), 0.5, popsize=6, seed=0)
        >>> for _ in range(40):
        ...     X = opt.ask()
        ...     _ = opt.tell(X, (X**2).sum(axis=1))
        >>> X.shape, bool((opt.mean**2).sum() < 1e-3), opt.covariance().kind
        ((6, 3), True, 'full')
    """

    def __init__(self, x0: np.ndarray, sigma0: float, *, popsize: int, seed: int, variant: str = "full",
                 sense: str = "min", options: Mapping[str, Any] | None = None) -> None:
        import cma

        self.sign = 1.0 if check_choice(sense, "sense", ("min", "max")) == "min" else -1.0
        x0 = check_array(x0, "x0", ndim=1)
        sigma0 = check_number(sigma0, "sigma0", low=0, low_open=True)
        popsize, seed = check_int(popsize, "popsize", low=2), check_seed(seed)
        opts = cma_options(popsize=popsize, seed=seed, variant=variant, options=options, randn=StandardNormal(seed))
        self.es = cma.CMAEvolutionStrategy(x0, float(sigma0), opts)

    def ask(self) -> np.ndarray:
        """This generation's candidates, shape (popsize, d)."""
        return np.asarray(self.es.ask(), dtype=np.float64)

    def tell(self, X: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Update the strategy with ``values`` (objective's sense) of the asked ``X``; returns what it minimized."""
        minimized = to_minimized(np.asarray(values, dtype=np.float64), self.sign)
        self.es.tell(list(X), minimized.tolist())
        return minimized

    def stop(self) -> dict[str, Any]:
        """pycma's own termination criteria that are met (empty while none is)."""
        return dict(self.es.stop()) if self.es.stop() else {}

    @property
    def mean(self) -> np.ndarray:
        """A copy of the CMA mean."""
        return np.array(self.es.mean, dtype=np.float64)

    @property
    def sigma(self) -> float:
        """The step size."""
        return float(self.es.sigma)

    def covariance(self) -> CovarianceFactors:
        """Read-only copies of the covariance factors now (full ``C``, the sep-CMA diagonal, VkD's D/V/S)."""
        es = self.es
        d = int(np.asarray(es.mean).size)
        scaling = frozen_array(np.broadcast_to(np.asarray(getattr(es.sigma_vec, "scaling", 1.0)), (d,)))
        sm = es.sm
        if type(sm).__name__ == "GaussVkDSampler":
            ka = int(sm.k_active)
            return CovarianceFactors("vkd", scaling, D=frozen_array(sm.D), V=frozen_array(sm.V[:ka]),
                                     S=frozen_array(sm.S[:ka]))
        C = getattr(sm, "C", None)
        if C is None:  # sep-CMA: the sampler is the identity, the diagonal is in sigma_vec
            C = np.ones(d)
        C = frozen_array(C)
        return CovarianceFactors("diagonal" if C.ndim == 1 else "full", scaling, C=C)
