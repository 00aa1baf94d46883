"""The CMA-ES driver: pycma's ask, evaluate, tell, with history, hooks, budgets and a progress bar around it.

Holds:

- :func:`run_cmaes`: one CMA-ES run; every generation's ``popsize`` candidates are scored in one batched call of
  the objective.
- :class:`RunState`: what a run needs to go on where it stopped (the strategy with its sample stream, the best
  point, the counters and the history): handed to a ``checkpoint`` callable after every generation, given back as
  ``resume=`` to continue bit for bit as the uninterrupted run.

Threads. The run limits BLAS/OpenMP (threadpoolctl) and torch to one thread, restored afterwards: on the 2-core
machines this project runs on, multithreaded OpenBLAS made pycma's small matrix products ~100x slower (threads
spinning for d x d updates of a few hundred variables), and torch's default thread count slowed the batched
pendulum objective the same way. The ``mujoco.rollout`` threads of the fast trajectory path are not BLAS threads
and are unaffected. The global ``numpy.random`` state is saved before the run and restored after it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from landscape_gym.cmaes.ask_tell import VARIANTS, AskTell, check_options
from landscape_gym.cmaes.budgets import Budget, exhausted, make_budget
from landscape_gym.cmaes.state import HISTORY_KEYS, CMAResult, GenerationState, frozen_array, history_arrays
from landscape_gym.common.threads import preserved_numpy_rng, single_threaded
from landscape_gym.common.validation import check_array, check_bool, check_choice, check_number, check_seed
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.torch_objective import TorchObjective

__all__ = ["Hook", "RunState", "run_cmaes"]

logger = logging.getLogger(__name__)

Hook = Callable[[GenerationState], bool | None]
"""Called after every generation with its :class:`GenerationState`; returning ``False`` stops the run."""


def _check_arguments(objective: Objective, sigma0: float, popsize: int | None, seed: int, variant: str,
                     x0: np.ndarray | None, hooks: Sequence[Hook], options: Mapping[str, Any] | None,
                     budgets: dict[str, int | None]) -> tuple[float, int, Budget, np.ndarray]:
    """Checked ``(sigma0, seed, budget, x0)``; raises before any work starts."""
    if not isinstance(objective, Objective):
        raise TypeError(f"`objective` should be a landscape_gym Objective. Received {type(objective).__name__}")
    sigma0 = check_number(sigma0, "sigma0", low=0, low_open=True)
    check_choice(variant, "variant", VARIANTS)
    seed = check_seed(seed)
    d = objective.dim
    budget = make_budget(popsize=4 + int(3 * math.log(d)) if popsize is None else popsize,
                         steps_per_evaluation=getattr(objective, "horizon_steps", None),
                         counts_steps=hasattr(objective, "simulated_steps"), **budgets)
    x0 = objective.center.copy() if x0 is None else check_array(x0, "x0", finite=False, non_empty=False).copy()
    if x0.shape != (d,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"`x0` should be a finite vector of shape ({d},). Received shape {x0.shape}")
    if callable(hooks) or isinstance(hooks, str) or not isinstance(hooks, Sequence):  # one hook is `[hook]`
        raise ValueError(f"`hooks` should be a list of callables. Received {hooks!r}")
    for hook in hooks:
        if not callable(hook):
            raise TypeError(f"`hooks` should hold callables. Received {hook!r}")
    check_options(options)
    return sigma0, seed, budget, x0


@dataclass
class RunState:
    """A CMA-ES run between two generations, everything its loop holds: pickle it to resume the run later.

    ``opt`` is the live strategy (its sample stream included): a ``checkpoint`` callable must write it (pickle)
    before it returns, since the next generation changes it.
    """

    opt: AskTell
    """The strategy, with its private sample stream."""
    best_x: np.ndarray
    """Best point so far."""
    best_f: float
    """Its value in pycma's minimized sense."""
    evaluations: int
    """Objective evaluations so far."""
    generation: int
    """Generations so far."""
    simulated_steps: int
    """Simulated control steps so far."""
    history: dict[str, list[float]]
    """The per-generation series so far (:data:`HISTORY_KEYS`)."""


def _step_counter(objective: Objective, before: int = 0) -> Callable[[], int]:
    """Simulated steps since now, plus ``before`` (always 0 for an objective that does not count them)."""
    if not hasattr(objective, "simulated_steps"):
        return lambda: 0
    start = int(objective.simulated_steps)
    return lambda: before + int(objective.simulated_steps) - start


def _progress_bar(objective: Objective, budget: Budget, progress: bool, initial: int = 0) -> Any:
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=budget.max_generations, initial=initial, desc=f"CMA-ES {objective.name}", unit="gen",
                leave=False)


def _report(bar: Any, state: GenerationState, pop_mean: float) -> None:
    """Log one generation at debug level and show it on the progress bar."""
    logger.debug("gen %d best %.6g mean %.6g sigma %.3g evals %d steps %d", state.generation, state.best_value,
                 pop_mean, state.sigma, state.evaluations, state.simulated_steps)
    if bar is not None:
        bar.update(1)
        bar.set_postfix(best=f"{state.best_value:.4g}", mean=f"{pop_mean:.4g}", sigma=f"{state.sigma:.3g}",
                        evals=state.evaluations, steps=state.simulated_steps)


def _check_resumable(checkpoint: Any, resume: Any) -> None:
    if checkpoint is not None and not callable(checkpoint):
        raise TypeError(f"`checkpoint` should be a callable taking a RunState. Received {checkpoint!r}")
    if resume is not None and not isinstance(resume, RunState):
        raise TypeError(f"`resume` should be a RunState (written by a `checkpoint`). Received {type(resume).__name__}")


def _starting_point(x0: np.ndarray, resume: RunState | None
                    ) -> tuple[dict[str, list[float]], np.ndarray, float, int, int]:
    """History, best point, best (minimized) value, evaluations and generations so far: none, or the resumed run's."""
    if resume is None:
        return {k: [] for k in HISTORY_KEYS}, x0.copy(), math.inf, 0, 0
    return ({k: list(resume.history[k]) for k in HISTORY_KEYS}, np.array(resume.best_x, dtype=np.float64),
            float(resume.best_f), int(resume.evaluations), int(resume.generation))


def _record(history: dict[str, list[float]], state: GenerationState, pop_mean: float) -> None:
    """One generation's row of the history (:data:`HISTORY_KEYS`)."""
    for key, value in zip(HISTORY_KEYS, (state.generation, state.evaluations, state.simulated_steps,
                                         state.best_value, pop_mean, state.sigma), strict=True):
        history[key].append(value)


def run_cmaes(
    objective: Objective,
    *,
    sigma0: float,
    popsize: int | None = None,
    seed: int = 0,
    max_generations: int | None = None,
    max_evaluations: int | None = None,
    max_simulated_steps: int | None = None,
    variant: str = "full",
    x0: np.ndarray | None = None,
    hooks: Sequence[Hook] = (),
    progress: bool = True,
    options: Mapping[str, Any] | None = None,
    checkpoint: Callable[[RunState], None] | None = None,
    resume: RunState | None = None,
) -> CMAResult:
    """Optimize ``objective`` with CMA-ES, one batched objective call per generation.

    Args:
        objective: any :class:`~landscape_gym.objectives.base.Objective`; its ``sense`` decides min or max.
        sigma0: initial step size (> 0).
        popsize: candidates per generation (default pycma's ``4 + 3 ln d``).
        seed: seed of the private sample generator (>= 0).
        max_generations: stop after this many generations.
        max_evaluations: never exceed this many objective evaluations (a generation that would is not started).
        max_simulated_steps: never exceed this many simulated control steps (``objective.simulated_steps``):
            a generation is not started when ``popsize × horizon_steps`` more steps could exceed it (objectives
            without ``horizon_steps``: stops after the generation that reaches it). See
            :mod:`landscape_gym.cmaes.budgets`.
        variant: ``"full"``, ``"sep"`` (``CMA_diagonal``) or ``"vkd"`` (``GaussVkDSampler``).
        x0: initial mean (default the objective's ``center``).
        hooks: callables ``hook(state: GenerationState)`` run after every generation with plain, read-only data;
            one returning ``False`` stops the run.
        progress: show a tqdm bar with best, mean, sigma, evaluations and simulated steps.
        options: further pycma options (e.g. ``{"tolfun": 0}``); budgets, seed and sampling are set here.
        checkpoint: called after every generation (after the hooks) with the :class:`RunState`; it decides whether
            to write it, and must pickle it before returning.
        resume: a :class:`RunState` written by ``checkpoint`` (in this process or another): the run goes on from
            it, and gives what the uninterrupted run with the same arguments gives (``x0`` is not used then).

    At least one budget is required. pycma's own termination criteria (``tolfun``, ``tolx``, ...) stay active.

    Example:
        >>> import numpy as np
        >>> class Sphere(Objective):
        ...     def __init__(self):
        ...         super().__init__(dim=4, center=np.ones(4), sense="min", name="sphere")
        ...     def _evaluate(self, X):
        ...         return (X**2).sum(axis=1)
        >>> res = run_cmaes(Sphere(), sigma0=0.5, popsize=8, max_generations=60, progress=False)
        >>> bool(res.fbest < 1e-6), res.evaluations, res.history["best"].shape
        (True, 480, (60,))
    """
    progress = check_bool(progress, "progress")
    sigma0, seed, budget, x0 = _check_arguments(
        objective, sigma0, popsize, seed, variant, x0, hooks, options,
        {"max_generations": max_generations, "max_evaluations": max_evaluations,
         "max_simulated_steps": max_simulated_steps})
    _check_resumable(checkpoint, resume)
    steps = _step_counter(objective, 0 if resume is None else int(resume.simulated_steps))
    history, best_x, best_f, evaluations, generation = _starting_point(x0, resume)  # best_f: pycma's (minimized)
    stop: dict[str, Any] = {}
    bar = _progress_bar(objective, budget, progress, initial=generation)
    with preserved_numpy_rng(), single_threaded(import_torch=isinstance(objective, TorchObjective)):
        opt = resume.opt if resume is not None else AskTell(
            x0, sigma0, popsize=budget.popsize, seed=seed, variant=variant, sense=objective.sense, options=options)
        try:
            while not (stop := exhausted(budget, generations=generation, evaluations=evaluations,
                                         simulated_steps=steps()) or opt.stop()):
                X = opt.ask()
                values = np.asarray(objective(X), dtype=np.float64)
                evaluations += X.shape[0]
                generation += 1
                minimized = opt.tell(X, values)
                i = int(np.argmin(minimized))
                if minimized[i] < best_f:
                    best_f, best_x = float(minimized[i]), X[i].copy()
                state = GenerationState(
                    generation=generation, mean=frozen_array(opt.mean), sigma=opt.sigma, best_x=frozen_array(best_x),
                    best_value=opt.sign * best_f, population_values=frozen_array(values), evaluations=evaluations,
                    simulated_steps=steps(), objective=objective, covariance=opt.covariance(),
                )
                pop_mean = float(np.nanmean(values)) if np.isfinite(values).any() else math.nan
                _record(history, state, pop_mean)
                _report(bar, state, pop_mean)
                if any(hook(state) is False for hook in hooks):
                    stop = {"hook": generation}
                    break
                if checkpoint is not None:
                    checkpoint(RunState(opt, best_x, best_f, evaluations, generation, state.simulated_steps, history))
        finally:
            if bar is not None:
                bar.close()
        xmean = opt.mean
    logger.info("CMA-ES %s: %d generations, %d evaluations, best %.6g, stop %s", objective.name, generation,
                evaluations, opt.sign * best_f, stop)
    return CMAResult(xbest=best_x, fbest=opt.sign * best_f, xmean=xmean, generations=generation,
                     evaluations=evaluations, simulated_steps=steps(), stop=stop, history=history_arrays(history))
