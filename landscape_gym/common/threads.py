"""Threads and global random streams: the one place the package limits threads and isolates RNG state.

Holds:

- :func:`pin_threads`: one thread for torch and the BLAS libraries in this process (entry points and workers).
- :func:`torch_threads`: a block with torch limited to ``n`` threads, restored afterwards.
- :func:`single_threaded`: a block with BLAS/OpenMP (threadpoolctl) and torch on one thread (CMA-ES, Hessians).
- :func:`isolated_global_state`: a block that leaves the global random streams (numpy's legacy generator,
  python ``random``, torch CPU and CUDA) and torch's thread count as it found them, run without autograd.
- :func:`preserved_numpy_rng`: the same for numpy's legacy global generator alone (what pycma reseeds).
- :func:`mark_worker`, :func:`in_worker`, :func:`default_threads`: worker processes of the chunk backends.

Why one thread: on the 2-core machines this project runs on, torch's default thread count made PPO training
8x slower (94 vs 767 env-steps/s with the other core busy; even on a quiet machine 2 threads were slower than 1),
a 40,000-pendulum torch batch took 4.3 s on 2 threads and 0.3 s on 1, and multithreaded OpenBLAS made pycma's
small matrix products ~100x slower. The threads of parallel workers fight over the cores and the per-op work is
too small to split, so parallelism comes from processes (or MuJoCo's physics threads, which are not BLAS threads).

Nothing here runs at import time: the library never changes thread settings just by being imported.
This module imports nothing of the project.
"""

from __future__ import annotations

import contextlib
import os
import random
import sys
from collections.abc import Iterator

import numpy as np

__all__ = [
    "default_threads",
    "in_worker",
    "isolated_global_state",
    "mark_worker",
    "pin_threads",
    "preserved_numpy_rng",
    "single_threaded",
    "torch_threads",
]

_WORKER_ENV = "LANDSCAPE_GYM_WORKER"
_THREAD_ENV_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def pin_threads(n: int = 1) -> None:
    """Limit torch and the BLAS libraries of this process to ``n`` threads (for good).

    Called by workers, training and CMA-ES entry points, never at import time. Environment variables are set for
    child processes; threadpoolctl limits the already loaded BLAS; torch is limited only if it is already
    imported (importing it here would make the core heavy).
    """
    for var in _THREAD_ENV_VARS:
        os.environ[var] = str(n)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=n)
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != n:
        torch.set_num_threads(n)


@contextlib.contextmanager
def torch_threads(n: int = 1) -> Iterator[None]:
    """Run a block with torch limited to ``n`` intra-op threads, then restore the previous count."""
    import torch

    previous = torch.get_num_threads()
    if previous != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)


@contextlib.contextmanager
def single_threaded(import_torch: bool = False) -> Iterator[None]:
    """BLAS/OpenMP and torch (if imported, or ``import_torch``) on one thread for the block, then restored."""
    from threadpoolctl import threadpool_limits

    if import_torch:
        import torch  # noqa: F401  (the caller's objective will import it anyway)
    torch_module = sys.modules.get("torch")
    with threadpool_limits(limits=1):
        if torch_module is None:
            yield
        else:
            with torch_threads(1):
                yield


@contextlib.contextmanager
def preserved_numpy_rng() -> Iterator[None]:
    """Restore numpy's legacy global generator after the block (pycma's ``seed`` option reseeds it)."""
    state = np.random.get_state()  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


@contextlib.contextmanager
def isolated_global_state(threads: int = 1) -> Iterator[None]:
    """Run the body with ``threads`` torch threads and no autograd, then restore every global random stream.

    What an evaluation in the middle of training must leave as it found it: numpy's legacy global generator
    (what SB3's ``set_random_seed`` and pycma draw from), python ``random``, torch's CPU and CUDA generators,
    and torch's thread count.

    Example:
        >>> import numpy as np
        >>> np.random.seed(0)
        >>> with isolated_global_state():
        ...     _ = np.random.rand(3)
        >>> float(np.random.rand()) == float(np.random.RandomState(0).rand())
        True
    """
    py_state = random.getstate()
    torch = sys.modules.get("torch")
    torch_state = cuda_state = None
    guard: contextlib.AbstractContextManager = contextlib.nullcontext()
    if torch is not None:
        torch_state = torch.get_rng_state()
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            cuda_state = torch.cuda.get_rng_state_all()
        guard = contextlib.ExitStack()
        guard.enter_context(torch_threads(threads))
        guard.enter_context(torch.no_grad())
    try:
        with preserved_numpy_rng(), guard:
            yield
    finally:
        random.setstate(py_state)
        if torch is not None:
            torch.set_rng_state(torch_state)
            if cuda_state is not None:
                torch.cuda.set_rng_state_all(cuda_state)


def mark_worker() -> None:
    """Mark this process as a worker of the chunk backends and pin it to one thread."""
    os.environ[_WORKER_ENV] = str(os.getpid())
    pin_threads(1)


def in_worker() -> bool:
    """Whether this process is a worker of the chunk backends (a process pool or a Ray task)."""
    return os.environ.get(_WORKER_ENV) == str(os.getpid())


def default_threads() -> int:
    """Physics threads an engine should use when none are given: all cores, or 1 inside a worker.

    Workers already use every core between them; threads inside each would oversubscribe the machine.
    """
    return 1 if in_worker() else (os.cpu_count() or 1)
