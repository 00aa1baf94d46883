"""What an evaluation in the middle of an optimization must leave as it found it, and a time budget.

Holds:

- :func:`preserved_global_state`: a context manager that saves the global random streams (torch CPU and
  CUDA, numpy's legacy global generator, python ``random``) and torch's thread count on entry and puts them
  back on exit, and runs its body single-threaded under ``torch.no_grad()``.
- :class:`BudgetedObjective`: an objective that answers NaN ("not evaluated") for every batch that starts
  after a deadline, so a slice stops on time and its finished points are kept. A batch holding the slice
  center is always evaluated, so every slice has its center value.
"""

from __future__ import annotations

import contextlib
import random
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from landscape_gym.objectives.base import Objective

__all__ = ["BudgetedObjective", "preserved_global_state"]


@contextlib.contextmanager
def preserved_global_state(threads: int = 1) -> Iterator[None]:
    """Run the body with ``threads`` torch threads and no autograd, then restore every global stream.

    Example:
        >>> import numpy as np
        >>> np.random.seed(0)
        >>> with preserved_global_state():
        ...     _ = np.random.rand(3)
        >>> float(np.random.rand()) == float(np.random.RandomState(0).rand())
        True
    """
    # The legacy global generator is what SB3's set_random_seed and pycma draw from, so it is what must survive.
    np_state = np.random.get_state()  # noqa: NPY002
    py_state = random.getstate()
    torch = sys.modules.get("torch")
    torch_state = cuda_state = None
    saved_threads = None
    grad = contextlib.nullcontext()
    if torch is not None:
        torch_state = torch.get_rng_state()
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            cuda_state = torch.cuda.get_rng_state_all()
        saved_threads = torch.get_num_threads()
        # One thread: torch's default thread count made PPO training 8x slower on the 2-core machines this
        # project runs on; the evaluation's forward passes are small anyway. Restored below.
        if saved_threads != threads:
            torch.set_num_threads(threads)
        grad = torch.no_grad()
    try:
        with grad:
            yield
    finally:
        np.random.set_state(np_state)  # noqa: NPY002
        random.setstate(py_state)
        if torch is not None:
            torch.set_rng_state(torch_state)
            if cuda_state is not None:
                torch.cuda.set_rng_state_all(cuda_state)
            if saved_threads is not None and torch.get_num_threads() != saved_threads:
                torch.set_num_threads(saved_threads)


class BudgetedObjective(Objective):
    """``objective`` until ``deadline`` (a ``time.perf_counter()`` value), then NaN for every later batch.

    ``None`` means no deadline. A batch that contains ``keep`` (default the objective's center) is evaluated
    whatever the time. ``cut`` counts the points left unevaluated.
    """

    def __init__(self, objective: Objective, deadline: float | None, keep: np.ndarray | None = None) -> None:
        super().__init__(dim=objective.dim, center=objective.center, sense=objective.sense, name=objective.name,
                         label=objective.label)
        self.inner = objective
        self.deadline = deadline
        self.keep = np.asarray(objective.center if keep is None else keep, dtype=np.float64)
        self.cut = 0

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        if (self.deadline is not None and time.perf_counter() > self.deadline
                and not np.any(np.all(X == self.keep, axis=1))):
            self.cut += X.shape[0]
            return np.full(X.shape[0], np.nan)
        return self.inner(X)

    def metadata(self) -> dict[str, Any]:
        return self.inner.metadata()
