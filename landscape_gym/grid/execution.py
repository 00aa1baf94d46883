"""How the chunks of a landscape grid are evaluated: in this process, or in a pool of processes.

Holds:

- :func:`run_chunks`: evaluate ``objective`` on a list of point chunks and hand each finished chunk to a
  callback (the chunk store), with ``backend``

  * ``"inprocess"``: one chunk after the other in this process;
  * ``"processes"``: a local pool of ``workers`` processes (default: all cores), the objective sent to each
    worker once;
  * ``"ray"``: tasks on a Ray cluster (``pip install landscape-gym[ray]``). It connects to the cluster
    that ``ray.init`` already joined, or to ``RAY_ADDRESS``, or starts a local one with ``workers`` CPUs.
    The objective goes into Ray's object store once; each task takes one CPU and is pinned to one thread;
    ``2 × workers`` chunks are in flight (``workers`` None: twice the cluster's CPUs). A chunk whose worker
    process or node dies is run again, up to :data:`RAY_MAX_RETRIES` times (Ray's ``max_retries``); an
    exception of the objective is not retried. docs/cluster.md says how to run on a real cluster.

  Chunks are reported in completion order, so the chunk store keeps every finished chunk even when a
  run is killed half-way. ``chunks`` may be a lazy iterator: a chunk is taken from it only when a worker
  is free for it (the chunk store claims chunks that way).

A parent's death ends its pool workers: on Linux each worker asks the kernel for ``SIGKILL`` when its parent
dies (``prctl(PR_SET_PDEATHSIG)``), and everywhere a watchdog thread in each worker exits when its parent
process changes (``os.getppid()``). Without them, workers of a killed parent run on for as long as their
current chunk takes, holding cores.

The landscape grid in :mod:`landscape_gym.grid.landscape` calls :func:`run_chunks`; nothing here knows about
grids or planes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import itertools
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

from landscape_gym.common.threads import mark_worker
from landscape_gym.common.validation import check_choice, check_int

__all__ = ["BACKENDS", "RAY_MAX_RETRIES", "run_chunks"]

BACKENDS: tuple[str, ...] = ("inprocess", "processes", "ray")

RAY_MAX_RETRIES = 3
"""How often the ``"ray"`` backend runs a chunk again whose worker process or node died (Ray's ``max_retries``).

The objective is deterministic, so a chunk run again gives the same values. A chunk is tried at most
``RAY_MAX_RETRIES + 1`` times; after as many losses the error reaches the caller; the chunks finished until then
are in the chunk store, and calling again with the same ``chunk_dir`` evaluates only the rest.
"""

_WORKER_OBJECTIVE: Any = None
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
_WATCH_SECONDS = 0.5


def _set_parent_death_signal() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; whether that was possible."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int, interval: float = _WATCH_SECONDS) -> threading.Thread:
    """Start a daemon thread that ends this process as soon as its parent is no longer ``parent``."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    thread = threading.Thread(target=watch, name="landscape-gym-parent-watchdog", daemon=True)
    thread.start()
    return thread


def _worker_set(objective: Any, parent: int, direct: bool) -> None:
    global _WORKER_OBJECTIVE
    _set_parent_death_signal()
    # ``parent`` is the pool's owner. It is this process's parent unless a fork server started it (``direct``
    # False); then the server is, and it exits when the owner does.
    watched = os.getppid()
    if direct and watched != parent:
        os._exit(1)  # the owner died before the death signal was set
    _watch_parent(watched)
    mark_worker()
    _WORKER_OBJECTIVE = objective


def _worker_eval(index: int, points: np.ndarray) -> tuple[int, np.ndarray]:
    return index, np.asarray(_WORKER_OBJECTIVE(points), dtype=np.float64)


def run_chunks(
    objective: Callable[[np.ndarray], np.ndarray],
    chunks: Iterable[tuple[int, np.ndarray]],
    on_done: Callable[[int, np.ndarray], None],
    backend: str = "inprocess",
    workers: int | None = None,
) -> None:
    """Evaluate every ``(index, points)`` chunk and call ``on_done(index, values)`` as each finishes.

    ``"processes"`` sends the objective to each worker once (it must be picklable) and keeps at most
    ``2 × workers`` chunks in flight; finished chunks are reported in completion order. No pool is started
    when ``chunks`` is empty.
    """
    backend = check_choice(backend, "backend", BACKENDS)
    workers = check_int(workers, "workers", low=1, optional=True)
    pending_iter: Iterator[tuple[int, np.ndarray]] = iter(chunks)
    if backend == "inprocess":
        for index, points in pending_iter:
            on_done(index, np.asarray(objective(points), dtype=np.float64))
        return
    first = next(pending_iter, None)
    if first is None:
        return
    pending_iter = itertools.chain([first], pending_iter)
    if backend == "ray":
        _run_ray(objective, pending_iter, on_done, workers)
        return
    n = workers or os.cpu_count() or 1
    ctx = multiprocessing.get_context()
    direct = ctx.get_start_method() != "forkserver"
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_set,
                             initargs=(objective, os.getpid(), direct)) as pool:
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
    mark_worker()
    return index, np.asarray(objective(points), dtype=np.float64)


def _ray_connect(workers: int | None) -> int:
    """Join the Ray cluster (the one joined already, ``RAY_ADDRESS``, or a new local one); the chunks to keep in
    flight: twice ``workers``, or twice the cluster's CPUs."""
    import ray

    if not ray.is_initialized():
        if os.environ.get("RAY_ADDRESS"):
            ray.init(address=os.environ["RAY_ADDRESS"], ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=workers or os.cpu_count() or 1, ignore_reinit_error=True, include_dashboard=False,
                     log_to_driver=False)
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
    return 2 * workers


def _run_ray(objective: Any, chunks: Iterable[tuple[int, np.ndarray]], on_done: Callable[[int, np.ndarray], None],
             workers: int | None) -> None:
    try:
        import ray
    except ImportError as err:  # pragma: no cover - depends on the optional extra
        raise ImportError("backend='ray' needs Ray: pip install 'landscape-gym[ray]'") from err
    in_flight_max = _ray_connect(workers)
    # Ray runs a task again when its worker process or its node dies (a system failure), not when it raises.
    remote = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(_ray_eval)
    obj_ref = ray.put(objective)
    pending = iter(chunks)
    in_flight = []
    for _ in range(in_flight_max):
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
