"""Budgets of a CMA-ES run as plain data and pure functions: generations, evaluations, simulated control steps.

Holds:

- :class:`Budget`: the limits of one run and the size of one generation.
- :func:`make_budget`: a checked :class:`Budget`; refuses a run that could not start (no budget at all, or a
  budget below one generation).
- :func:`exhausted`: the budget, if any, that forbids starting another generation.

The rule is "never exceed": a generation is not started when it could take the run past a budget. For simulated
steps, one generation can take up to ``popsize × steps_per_evaluation`` steps (every episode at full length);
with an objective that does not say its episode length, the run stops after the generation that reaches the
budget.

Example:
    >>> b = make_budget(max_evaluations=55, popsize=10)
    >>> exhausted(b, generations=4, evaluations=40, simulated_steps=0) is None
    True
    >>> exhausted(b, generations=5, evaluations=50, simulated_steps=0)
    {'max_evaluations': 55}
"""

from __future__ import annotations

from dataclasses import dataclass

from landscape_gym.common.validation import check_int

__all__ = ["Budget", "exhausted", "make_budget"]


@dataclass(frozen=True)
class Budget:
    """The limits of one CMA-ES run (``None``: no limit of that kind) and what one generation can use."""

    popsize: int
    """Candidates per generation: the evaluations one generation uses."""
    max_generations: int | None = None
    """Generations to run at most."""
    max_evaluations: int | None = None
    """Objective evaluations never to exceed."""
    max_simulated_steps: int | None = None
    """Simulated control steps never to exceed."""
    steps_per_evaluation: int | None = None
    """The most control steps one evaluation can take (the objective's ``horizon_steps``); None if unknown."""

    @property
    def steps_per_generation(self) -> int:
        """The most control steps one generation can take (0 when the episode length is unknown)."""
        return self.popsize * self.steps_per_evaluation if self.steps_per_evaluation else 0


def make_budget(*, popsize: int, max_generations: int | None = None, max_evaluations: int | None = None,
                max_simulated_steps: int | None = None, steps_per_evaluation: int | None = None,
                counts_steps: bool = True) -> Budget:
    """A checked :class:`Budget`.

    Args:
        popsize: candidates per generation (>= 2).
        max_generations, max_evaluations, max_simulated_steps: the limits (each an int >= 1, or None); at least
            one is required.
        steps_per_evaluation: the objective's ``horizon_steps`` (None or 0: unknown).
        counts_steps: whether the objective counts its simulated steps; a step budget needs one that does.

    Raises:
        ValueError: a bad value, no budget, or a budget below one generation (no generation could run).

    Example:
        >>> make_budget(popsize=10, max_evaluations=5)
        Traceback (most recent call last):
        ...
        ValueError: `max_evaluations`=5 is smaller than one generation (`popsize`=10)
    """
    popsize = check_int(popsize, "popsize", low=2)
    max_generations = check_int(max_generations, "max_generations", low=1, optional=True)
    max_evaluations = check_int(max_evaluations, "max_evaluations", low=1, optional=True)
    max_simulated_steps = check_int(max_simulated_steps, "max_simulated_steps", low=1, optional=True)
    steps_per_evaluation = check_int(steps_per_evaluation, "steps_per_evaluation", low=0, optional=True)
    if max_generations is None and max_evaluations is None and max_simulated_steps is None:
        raise ValueError("Give at least one budget: `max_generations`, `max_evaluations` or `max_simulated_steps`")
    budget = Budget(popsize, max_generations, max_evaluations, max_simulated_steps,
                    int(steps_per_evaluation) if steps_per_evaluation else None)
    if max_evaluations is not None and max_evaluations < popsize:
        raise ValueError(f"`max_evaluations`={max_evaluations} is smaller than one generation (`popsize`={popsize})")
    if max_simulated_steps is not None:
        if not counts_steps:
            raise ValueError("`max_simulated_steps` needs an objective that counts its simulated steps "
                             "(a `simulated_steps` attribute); give `max_generations` or `max_evaluations`")
        if max_simulated_steps < budget.steps_per_generation:
            raise ValueError(
                f"`max_simulated_steps`={max_simulated_steps} is smaller than one generation of full-length "
                f"episodes (`popsize`={popsize} x {budget.steps_per_evaluation} steps = "
                f"{budget.steps_per_generation}): no generation could run. Raise the budget or lower `popsize`"
            )
    return budget


def exhausted(budget: Budget, *, generations: int, evaluations: int, simulated_steps: int) -> dict[str, int] | None:
    """``{name: limit}`` of the first budget that forbids another generation after these counts, else None.

    Checked in the order generations, evaluations, simulated steps.
    """
    if budget.max_generations is not None and generations >= budget.max_generations:
        return {"max_generations": budget.max_generations}
    if budget.max_evaluations is not None and evaluations + budget.popsize > budget.max_evaluations:
        return {"max_evaluations": budget.max_evaluations}
    limit = budget.max_simulated_steps
    if limit is not None and (simulated_steps + budget.steps_per_generation > limit or simulated_steps >= limit):
        return {"max_simulated_steps": limit}
    return None
