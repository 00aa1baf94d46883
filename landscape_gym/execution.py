"""How the chunks of a landscape grid are evaluated: in this process, or in a pool of processes.

Holds:

- :func:`pin_threads`: one thread for torch and BLAS in this process. On a 2-core machine torch's
  default thread count made PPO training 8× slower and multithreaded OpenBLAS made pycma ~100× slower,
  because the threads of parallel workers fight over the cores; every worker therefore runs
  single-threaded and parallelism comes from processes (or ``mujoco.rollout`` threads).
- :func:`run_chunks`: evaluate ``objective`` on a list of point chunks and hand each finished chunk to a
  callback (the chunk store), with ``backend`` ``"inprocess"`` or ``"processes"``.

The landscape grid in :mod:`landscape_gym.landscape` calls :func:`run_chunks`; nothing here knows about
grids or planes.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

__all__ = ["BACKENDS", "pin_threads", "run_chunks"]

BACKENDS: tuple[str, ...] = ("inprocess", "processes")

_THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_threads(n: int = 1) -> None:
    """Limit torch and the BLAS libraries of this process to ``n`` threads.

    Called by workers, training and CMA-ES entry points, never at import time of the library.
    Environment variables are set for child processes; threadpoolctl limits the already loaded BLAS;
    torch is limited only if it is already imported (importing it here would make the core heavy).
    """
    for var in _THREAD_ENV_VARS:
        os.environ[var] = str(n)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=n)
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        pass
    import sys

    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        if torch.get_num_threads() != n:
            torch.set_num_threads(n)


def _worker_init() -> None:
    pin_threads(1)


_WORKER_OBJECTIVE: Any = None


def _worker_set(objective: Any) -> None:
    global _WORKER_OBJECTIVE
    _worker_init()
    _WORKER_OBJECTIVE = objective


def _worker_eval(index: int, points: np.ndarray) -> tuple[int, np.ndarray]:
    return index, np.asarray(_WORKER_OBJECTIVE(points), dtype=np.float64)


def run_chunks(
    objective: Callable[[np.ndarray], np.ndarray],
    chunks: Sequence[tuple[int, np.ndarray]],
    on_done: Callable[[int, np.ndarray], None],
    backend: str = "inprocess",
    workers: int | None = None,
) -> None:
    """Evaluate every ``(index, points)`` chunk and call ``on_done(index, values)`` as each finishes.

    ``"processes"`` sends the objective to each worker once (it must be picklable) and keeps at most
    ``2 × workers`` chunks in flight; finished chunks are reported in completion order.
    """
    if backend not in BACKENDS:
        raise ValueError(f"`backend` should be one of {BACKENDS}. Received {backend!r}")
    if backend == "inprocess" or len(chunks) == 0:
        for index, points in chunks:
            on_done(index, np.asarray(objective(points), dtype=np.float64))
        return
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ValueError(f"`workers` should be >= 1. Received {workers}")
    pending_iter: Iterator[tuple[int, np.ndarray]] = iter(chunks)
    with ProcessPoolExecutor(max_workers=n, initializer=_worker_set, initargs=(objective,)) as pool:
        in_flight = set()
        for index, points in pending_iter:
            in_flight.add(pool.submit(_worker_eval, index, points))
            if len(in_flight) >= 2 * n:
                break
        while in_flight:
            done, in_flight = wait(in_flight, return_when=FIRST_COMPLETED)
            for fut in done:
                index, values = fut.result()
                on_done(index, values)
                nxt = next(pending_iter, None)
                if nxt is not None:
                    in_flight.add(pool.submit(_worker_eval, *nxt))
