"""How the chunks of a landscape grid are evaluated: in this process, or in a pool of processes.

Holds:

- :func:`pin_threads`: one thread for torch and BLAS in this process. On a 2-core machine torch's
  default thread count made PPO training 8× slower and multithreaded OpenBLAS made pycma ~100× slower,
  because the threads of parallel workers fight over the cores; every worker therefore runs
  single-threaded and parallelism comes from processes (or ``mujoco.rollout`` threads).
- :func:`run_chunks`: evaluate ``objective`` on a list of point chunks and hand each finished chunk to a
  callback (the chunk store), with ``backend``

  * ``"inprocess"``: one chunk after the other in this process;
  * ``"processes"``: a local pool of ``workers`` processes (default: all cores), the objective sent to each
    worker once;
  * ``"ray"``: tasks on a Ray cluster (``pip install landscape-gym[ray]``). It connects to the cluster
    that ``ray.init`` already joined, or to ``RAY_ADDRESS``, or starts a local one with ``workers`` CPUs.
    The objective goes into Ray's object store once; each task is pinned to one thread.

  Chunks are reported in completion order, so the chunk store keeps every finished chunk even when a
  run is killed half-way.

The landscape grid in :mod:`landscape_gym.landscape` calls :func:`run_chunks`; nothing here knows about
grids or planes.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

__all__ = ["BACKENDS", "default_threads", "in_worker", "pin_threads", "run_chunks", "torch_threads"]

_WORKER_ENV = "LANDSCAPE_GYM_WORKER"

BACKENDS: tuple[str, ...] = ("inprocess", "processes", "ray")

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


@contextlib.contextmanager
def torch_threads(n: int = 1) -> Iterator[None]:
    """Run a block with torch limited to ``n`` intra-op threads, then restore the previous count.

    Used around every batched torch evaluation: on a 2-core machine a 40,000-pendulum batch took
    4.3 s with torch's default of 2 threads and 0.3 s with 1 (the threads contend with each other and
    with any other process for the cores, and the per-op work is too small to split).
    """
    import torch

    previous = torch.get_num_threads()
    if previous != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if previous != n:
            torch.set_num_threads(previous)


def in_worker() -> bool:
    """Whether this process is a worker of :func:`run_chunks` (a process pool or a Ray task)."""
    return os.environ.get(_WORKER_ENV) == str(os.getpid())


def default_threads() -> int:
    """Physics threads an objective should use when none are given: all cores, or 1 inside a worker.

    Workers already use every core between them; threads inside each would oversubscribe the machine.
    """
    return 1 if in_worker() else (os.cpu_count() or 1)


def _worker_init() -> None:
    os.environ[_WORKER_ENV] = str(os.getpid())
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
    if workers is not None and int(workers) < 1:
        raise ValueError(f"`workers` should be >= 1. Received {workers}")
    n = int(workers or os.cpu_count() or 1)
    if backend == "ray":
        _run_ray(objective, chunks, on_done, n)
        return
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


def _ray_eval(objective: Any, index: int, points: np.ndarray) -> tuple[int, np.ndarray]:
    _worker_init()
    return index, np.asarray(objective(points), dtype=np.float64)


def _run_ray(objective: Any, chunks: Sequence[tuple[int, np.ndarray]], on_done: Callable[[int, np.ndarray], None],
             workers: int) -> None:
    try:
        import ray
    except ImportError as err:  # pragma: no cover - depends on the optional extra
        raise ImportError("backend='ray' needs Ray: pip install 'landscape-gym[ray]'") from err
    if not ray.is_initialized():
        if os.environ.get("RAY_ADDRESS"):
            ray.init(address=os.environ["RAY_ADDRESS"], ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, ignore_reinit_error=True, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(_ray_eval)
    obj_ref = ray.put(objective)
    pending = iter(chunks)
    in_flight = []
    for _ in range(2 * workers):
        nxt = next(pending, None)
        if nxt is None:
            break
        in_flight.append(remote.remote(obj_ref, *nxt))
    while in_flight:
        done, in_flight = ray.wait(in_flight, num_returns=1)
        index, values = ray.get(done[0])
        on_done(index, values)
        nxt = next(pending, None)
        if nxt is not None:
            in_flight.append(remote.remote(obj_ref, *nxt))
