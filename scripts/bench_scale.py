"""Benchmark: what a paper-scale Hopper policy landscape costs on 2 to 256 cores, predicted from measured pieces.

A paper-scale policy landscape is 100 x 100 points and, per point, one simulated episode of 400 control steps
(20 s at 20 Hz): with a fixed initial state and a deterministic policy the paper's 10 episodes per point are one
(``scripts/bench_landscape.py``'s docstring). This script measures the pieces of its cost in the ``"processes"``
backend of :func:`landscape_gym.grid.landscape.evaluate`, side by side in interleaved rounds (each piece keeps its
best round), and adds them up for more cores. Hopper-v5, PPO's default net_arch (64-64), the MuJoCo closed loop
(``SB3PolicyObjective(engine="mujoco")``), early termination off, so every episode runs its horizon:

- ``rate``: the per-core rate, control steps per second of the closed loop on 1 thread in this process, with
  ``--rate-points`` points of the grid in one chunk, at 20 Hz, and at 50 Hz (a 20-s horizon is 1000 steps there);
- ``c_engine``: the engine's own cost per chunk (its resets, and at every control step one actor forward and the
  bookkeeping of the chunk's episodes): the same points one per chunk minus one chunk of all, per extra chunk;
  it grows with the horizon;
- ``c_ipc``: the backend's cost per chunk (pickling the points, IPC, the result), from a 1-step objective on the
  grid over W workers, in chunks of 1 point and in 2 chunks per worker;
- ``start-up``: the backend on W workers with one chunk of a 1-step objective per worker: the pool's start, each
  worker's env copies, the pool's shutdown.

The prediction for C cores is ``start-up + points * steps / (C * rate) + chunks * c / C``, with
``c = c_ipc + c_engine * steps / --horizon`` and a chunk size of ``max(1, ceil(points / (2 C)))`` (two chunks per
worker). Check: the grid is also run on W workers with the full horizon at two chunk sizes and each wall is
printed beside the model's. Only the 2-core row is this machine; the others extrapolate the measured per-core
rate, chunk costs and start-up. With ``--ray`` a local Ray cluster (``ray.init(address="local", num_cpus=W)``)
is measured the same way; without it, Ray's per-task cost and cluster start are not included.

Usage: ``python scripts/bench_scale.py`` (1-2 minutes on 2 cores), ``--ray`` for the Ray backend too.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

PAPER_POINTS, PAPER_STEPS, PAPER_SECONDS = 100 * 100, 400, 20.0
CORES = (2, 16, 64, 256)
EXTENT = 0.5


def _hms(seconds: float) -> str:
    if seconds < 10:
        return f"{seconds:.2f} s"
    if seconds < 60:
        return f"{seconds:.1f} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, nargs=2, default=(16, 8), metavar=("NU", "NV"),
                        help="grid of the chunk measurement (a multiple of 2 x workers x --large points)")
    parser.add_argument("--horizon", type=int, default=100, help="control steps per episode of the measurements")
    parser.add_argument("--rate-points", type=int, default=64,
                        help="points of the per-core rate measurement (spread over the grid)")
    parser.add_argument("--small", type=int, default=4, help="the small chunk size (points)")
    parser.add_argument("--large", type=int, default=32, help="the large chunk size (points)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="W, the workers measured")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds; each piece keeps its best")
    parser.add_argument("--ray", action="store_true", help="also measure a local Ray cluster")
    args = parser.parse_args(argv)
    for name in ("horizon", "rate_points", "small", "large", "workers", "repeats"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} should be at least 1, got {getattr(args, name)}")
    if min(args.grid) < 2:
        parser.error(f"--grid should have at least 2 points per axis, got {args.grid}")
    if args.small >= args.large:
        parser.error(f"--small should be smaller than --large, got {args.small} and {args.large}")
    return args


@dataclass
class Setup:
    """The model, the plane and the objectives every measurement shares."""

    args: argparse.Namespace
    plane: Any
    objectives: dict[str, Any]

    @property
    def n_points(self) -> int:
        return self.args.grid[0] * self.args.grid[1]

    @property
    def n_rate(self) -> int:
        return min(self.args.rate_points, self.n_points)

    @property
    def per_worker2(self) -> int:
        """The chunk size that gives two chunks per worker on the grid."""
        return max(1, -(-self.n_points // (2 * self.args.workers)))

    @property
    def start_workers(self) -> list[int]:
        """The worker counts whose start-up is measured: 1, W, 2 W and 4 W."""
        W = self.args.workers
        return sorted({1, W, 2 * W, 4 * W})

    def chunks(self, batch: int) -> int:
        return -(-self.n_points // batch)

    def close(self) -> None:
        for f in self.objectives.values():
            f.close()


def _factory(hz: int, horizon: int) -> Any:
    from bench_envs import hopper

    return hopper(horizon, control_hz=hz)


def _setup(args: argparse.Namespace) -> Setup:
    from stable_baselines3 import PPO

    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.policy import SB3PolicyObjective

    H = args.horizon
    model = PPO("MlpPolicy", _factory(20, H)(), device="cpu", seed=0)  # default net_arch: 64-64 tanh

    def objective(hz: int, steps: int, threads: int | None = 1) -> Any:
        return SB3PolicyObjective(model, _factory(hz, steps), n_episodes=10, max_steps=steps, engine="mujoco",
                                  threads=threads, check_determinism=False)

    objectives = {"rate20": objective(20, H), "rate50": objective(50, H), "workers": objective(20, H, None),
                  "one_step": objective(20, 1, None)}
    assert objectives["rate20"].effective_episodes == 1  # fixed start + deterministic policy: 10 episodes are one
    f = objectives["rate20"]
    plane = random_plane(f.center, seed=0, normalization="filter", shapes=f.shapes)
    return Setup(args=args, plane=plane, objectives=objectives)


def _timed(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _methods(s: Setup, backend: str) -> dict[str, Callable[[], float]]:
    """The timed pieces on ``backend`` (and, for ``"processes"``, the in-process ones): each returns its seconds."""
    from landscape_gym.grid.landscape import evaluate

    args, f, W, grid = s.args, s.objectives, s.args.workers, tuple(s.args.grid)

    def run_on(name: str, res: tuple[int, int], batch: int, workers: int) -> Callable[[], float]:
        return lambda: _timed(lambda: evaluate(f[name], s.plane, EXTENT, res, batch_size=batch, backend=backend,
                                               workers=workers))

    def run(name: str, res: tuple[int, int], batch: int) -> Callable[[], float]:
        return run_on(name, res, batch, W)

    starts = s.start_workers if backend == "processes" else [W]  # Ray runs at most W tasks at once here
    methods = {f"{backend}: start-up x{w}": run_on("one_step", (2, 2 * w), 4, w) for w in starts}
    methods |= {
               f"{backend}: 1 step, chunks of 1": run("one_step", grid, 1),
               f"{backend}: 1 step, chunks of {s.per_worker2}": run("one_step", grid, s.per_worker2),
               f"{backend}: grid, chunks of {args.small}": run("workers", grid, args.small),
               f"{backend}: grid, chunks of {args.large}": run("workers", grid, args.large)}
    if backend != "processes":
        return methods
    X = _rate_points(s)
    return {"rate 20 Hz": lambda: _timed(lambda: f["rate20"](X)),
            "rate 50 Hz": lambda: _timed(lambda: f["rate50"](X)),
            "engine, chunks of 1": lambda: _timed(lambda: [f["rate20"](x[None]) for x in X]),
            **methods}


def _rate_points(s: Setup) -> np.ndarray:
    """``--rate-points`` points spread evenly over the chunk measurement's grid (the same mix of gaits)."""
    from landscape_gym.grid.landscape import grid_coordinates

    X = s.plane.points(*grid_coordinates(EXTENT, tuple(s.args.grid)))
    picks = np.linspace(0, len(X) - 1, min(s.args.rate_points, len(X))).round().astype(int)
    return X[picks]


def _race(methods: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """Interleaved rounds (one of each piece per round); each piece keeps its shortest wall time."""
    best: dict[str, float] = {}
    for _ in range(repeats):
        for name, fn in methods.items():
            best[name] = min(best.get(name, math.inf), fn())
    return best


@dataclass(frozen=True)
class Pieces:
    """The measured pieces of a landscape's cost on one backend (seconds; rates in control steps per second)."""

    rate20: float
    rate50: float
    start: float
    start_per_worker: float
    c_ipc: float
    c_engine: float
    horizon: int
    workers: int
    """W, the workers ``start`` was measured on."""

    def chunk_seconds(self, steps: int) -> float:
        """Seconds per chunk of episodes of ``steps`` control steps: the backend's part plus the engine's, scaled."""
        return max(0.0, self.c_ipc) + max(0.0, self.c_engine) * steps / self.horizon

    def predict(self, cores: int, points: int, steps: int, rate: float) -> tuple[int, int, float, float, float]:
        """Chunk size, chunks, compute seconds, chunk seconds and the total wall on ``cores`` cores."""
        batch = max(1, -(-points // (2 * cores)))
        chunks = -(-points // batch)
        compute = points * steps / (cores * rate)
        overhead = chunks * self.chunk_seconds(steps) / cores
        return batch, chunks, compute, overhead, self.start_up(cores) + compute + overhead

    def start_up(self, workers: int) -> float:
        """The start-up on ``workers`` workers: the measured one, plus the fitted seconds per extra worker."""
        return self.start + max(0.0, self.start_per_worker) * max(0, workers - self.workers)


def _pieces(s: Setup, best: dict[str, float], backend: str) -> Pieces:
    """The per-core rates, the start-up, ``c_ipc`` and ``c_engine`` from the best wall times."""
    W, n_rate = s.args.workers, s.n_rate
    t_one = best["rate 20 Hz"]
    c_engine = (best["engine, chunks of 1"] - t_one) / max(n_rate - 1, 1)
    few = s.chunks(s.per_worker2)
    c_ipc = W * (best[f"{backend}: 1 step, chunks of 1"] - best[f"{backend}: 1 step, chunks of {s.per_worker2}"]) \
        / max(s.n_points - few, 1)
    steps = n_rate * s.args.horizon
    ws = s.start_workers if backend == "processes" else [W]
    slope = float(np.polyfit(ws, [best[f"{backend}: start-up x{w}"] for w in ws], 1)[0]) if len(ws) > 1 else 0.0
    return Pieces(rate20=steps / t_one, rate50=steps / best["rate 50 Hz"], start=best[f"{backend}: start-up x{W}"],
                  start_per_worker=slope, c_ipc=c_ipc, c_engine=c_engine, horizon=s.args.horizon, workers=W)


def _row(name: str, value: str, model: str = "") -> None:
    print(f"{name:<72} {value:>12} {model:>10}".rstrip())


def _report_pieces(s: Setup, best: dict[str, float], p: Pieces, backend: str) -> None:
    args, W, H = s.args, s.args.workers, s.args.horizon
    label = f"{backend} x{W}"
    _row("measured piece", "value", "model")
    if backend == "processes":
        _row(f"per-core rate, 20 Hz (closed loop, 1 thread, {s.n_rate} points x {H} steps, 1 chunk)",
             f"{p.rate20:,.0f} st/s")
        _row(f"per-core rate, 50 Hz (the same, {H} steps)", f"{p.rate50:,.0f} st/s")
        _row(f"c_engine, the engine's seconds per chunk (this process, 1 core, {H} steps)", f"{p.c_engine:.4f} s")
    _row(f"c_ipc, the backend's seconds per chunk ({label}: pickling, IPC, result)", f"{p.c_ipc:.4f} s")
    if backend == "processes":
        for w in s.start_workers:
            _row(f"start-up, processes x{w} (pool, env copies, shutdown)", f"{best[f'processes: start-up x{w}']:.3f} s")
        _row(f"start-up per extra worker (the slope over {s.start_workers} workers)", f"{p.start_per_worker:.4f} s")
    else:
        _row(f"start-up, {label} (the objective put, each task's env copies)", f"{p.start:.3f} s")
    walls = {}
    for batch in (args.small, args.large):
        n = s.chunks(batch)
        model = p.start + s.n_points * H / (W * p.rate20) + n * p.chunk_seconds(H) / W
        walls[batch] = best[f"{backend}: grid, chunks of {batch}"]
        _row(f"check: grid {args.grid[0]}x{args.grid[1]} x {H} steps, {label}, chunks of {batch} ({n} chunks)",
             f"{walls[batch]:.3f} s", f"{model:.3f} s")
    fit = W * (walls[args.small] - walls[args.large]) / max(s.chunks(args.small) - s.chunks(args.large), 1)
    _row(f"c from the two checks, W (wall_{args.small} - wall_{args.large}) / (chunks difference)",
         f"{fit:.4f} s", f"{p.chunk_seconds(H):.4f} s")


def _report_table(p: Pieces, backend: str, note: str) -> None:
    steps50 = int(PAPER_SECONDS * 50)
    print(f"\npredicted paper-scale landscape, {backend} backend: {PAPER_POINTS:,} points x 1 episode, "
          f"wall = start-up + points * steps / (cores * rate) + chunks * c / cores, two chunks per worker, "
          f"c = {p.chunk_seconds(PAPER_STEPS):.4f} s per chunk at {PAPER_STEPS} steps, "
          f"{p.chunk_seconds(steps50):.4f} s at {steps50}")
    print(f"{'cores':>5} {'chunk':>6} {'chunks':>6} {'start-up':>9} {'20 Hz x 400: compute':>21} {'chunk cost':>11} "
          f"{'total':>10} {f'50 Hz x {steps50}: total':>20}")
    for cores in CORES:
        batch, chunks, compute, overhead, total = p.predict(cores, PAPER_POINTS, PAPER_STEPS, p.rate20)
        *_, total50 = p.predict(cores, PAPER_POINTS, steps50, p.rate50)
        print(f"{cores:>5} {batch:>6} {chunks:>6} {_hms(p.start_up(cores)):>9} {_hms(compute):>21} "
              f"{_hms(overhead):>11} {_hms(total):>10} {_hms(total50):>20}")
    start = ("the start-up growing by the measured slope per worker" if p.start_per_worker else
             "the start-up as measured on W workers")
    print("the 2-core row adds up this machine's measured pieces; the 16-, 64- and 256-core rows are extrapolations "
          "from the measured per-core rate and chunk costs, with every core as fast as one here and free, and "
          f"{start}; {note}")


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    from landscape_gym.common.threads import pin_threads

    pin_threads(1)  # one torch/BLAS thread per process: parallelism comes from the workers
    load0 = os.getloadavg()
    s = _setup(args)
    backends = ["processes"]
    ray_start = None
    if args.ray:
        import ray

        ray_start = _timed(lambda: ray.init(address="local", num_cpus=args.workers, include_dashboard=False,
                                            log_to_driver=False))
        backends.append("ray")
    methods = {name: fn for b in backends for name, fn in _methods(s, b).items()}
    try:
        best = _race(methods, args.repeats)
    finally:
        s.close()
        if args.ray:
            ray.shutdown()
    load1 = os.getloadavg()
    d = s.objectives["rate20"].dim
    print(f"Hopper-v5, PPO default net_arch 64-64 (d = {d:,}), closed loop, early termination off, fixed initial "
          f"state; this machine: {os.cpu_count()} cores, W = {args.workers} workers; best of {args.repeats} "
          f"interleaved rounds")
    print("load average (1, 5, 15 min) before: " + " ".join(f"{x:.2f}" for x in load0)
          + ", after: " + " ".join(f"{x:.2f}" for x in load1))
    note = "Ray's per-task cost and cluster start are not included (--ray measures them)"
    for backend in backends:
        pieces = _pieces(s, best, backend)
        print()
        _report_pieces(s, best, pieces, backend)
        if backend == "ray":
            _row("ray.init(address='local'), the cluster's start, once", f"{ray_start:.3f} s")
            note = f"this table holds Ray's measured per-task cost, not its cluster's start ({ray_start:.1f} s here)"
        _report_table(pieces, backend, note if backend == "ray" or not args.ray else
                      "the ray backend's own table follows")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
