"""Wall-clock overhead of LandscapeCallback on PPO Hopper-v5: the same run with and without it, side by side.

    python scripts/bench_callback_overhead.py               # ~5-8 minutes on 2 cores: 60k steps, one slice
    python scripts/bench_callback_overhead.py --long        # 1M steps, the default cadence (hours)
    python scripts/bench_callback_overhead.py --mode async --timesteps 200000 --every 50000
    # every core busy: one env process per core, the worker's priority before (normal) and after (idle), 5 rounds
    python scripts/bench_callback_overhead.py --mode async --n-envs cores --priority normal idle --rounds 5 \
        --chunk 0 --timesteps 32768 --every 4096

One run without the callback and one per ``--mode`` (default both, ``async`` and ``sync``) use the same seed and
take turns every ``--chunk`` steps (``learn(reset_num_timesteps=False)``), so all see the same machine load. The
callback runs with its defaults (11 x 11 grid, extent 1, one deterministic episode, filter normalization, no
``max_overhead``) unless overridden. In ``async`` mode the worker process is kept across the chunks
(``wait_at_end=False``) and the final wait for its queue is reported on its own line: in a real run it comes
once, at the end of ``learn()``. For each mode the script prints the wall-clock and CPU time of the training
process and their ratios to the run without the callback, the slices taken against the slices due, the
training thread's landscape seconds and the slices' own seconds as the callback measured them, and whether the
final parameters are bit-identical. Everything runs single-threaded (the worker on the other core).

``--n-envs N`` (or ``cores``) trains on a ``SubprocVecEnv`` of N env processes: with one per core no core is
idle, and the worker competes with training. ``--priority`` lists the worker priorities to compare
(:data:`landscape_gym.callbacks.background.WORKER_PRIORITIES`, one async run each; default: the default,
``"idle"``). ``--rounds R`` repeats the whole comparison R times with fresh models and prints, per variant, the
per-round ratios to that round's run without the callback and their median and spread: the pair of runs of a
round see nearly the same machine load, so the paired ratio is far less noisy than times compared across rounds.
The order of the runs rotates from round to round. ``--chunk 0`` trains each run in one go, back to back; an
async run's worker is closed at the end of its own run, so no worker ever slices during another run's training
(with chunks, a worker with a backlog keeps slicing while the other runs train, which hides part of its cost).
The load average is printed before and after: on a shared machine the numbers are only as steady as it.
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import statistics
import tempfile
import time
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO

from landscape_gym.callbacks import MODES, LandscapeCallback
from landscape_gym.callbacks.background import WORKER_PRIORITIES, WORKER_PRIORITY_ENV
from landscape_gym.common.threads import pin_threads


class Run:
    """One PPO run trained chunk by chunk, with its wall-clock and CPU seconds summed over the chunks.

    The global random streams (torch, numpy, python) are process-wide, so each run keeps its own copy and puts
    it in place for its chunks: the runs then draw exactly what they would draw alone.
    """

    def __init__(self, name: str, seed: int, callback: LandscapeCallback | None, log_dir: str, n_envs: int = 1,
                 priority: str | None = None) -> None:
        self.name = name
        env: Any = "Hopper-v5"
        if n_envs > 1:
            from stable_baselines3.common.env_util import make_vec_env
            from stable_baselines3.common.vec_env import SubprocVecEnv

            env = make_vec_env("Hopper-v5", n_envs=n_envs, seed=seed, vec_env_cls=SubprocVecEnv)
        self.model = PPO("MlpPolicy", env, seed=seed, device="cpu", tensorboard_log=log_dir)
        self.callback = callback
        self.priority = priority
        self.wall = self.cpu = self.final_wait = 0.0
        self.done = 0
        self.rng = _rng_state()

    def train(self, timesteps: int) -> None:
        if self.priority is not None:  # the worker starts at the first slice, with the priority set here
            os.environ[WORKER_PRIORITY_ENV] = self.priority
        _set_rng_state(self.rng)
        t0, c0 = time.perf_counter(), time.process_time()
        self.model.learn(timesteps, callback=self.callback, reset_num_timesteps=False)
        self.wall += time.perf_counter() - t0
        self.cpu += time.process_time() - c0
        self.done += timesteps
        self.rng = _rng_state()

    def finish(self) -> None:
        """Wait for the callback's worker (async) and close it: the end of a real ``learn()``; close the envs."""
        if self.callback is not None:
            t0 = time.perf_counter()
            self.callback.close()
            self.final_wait = time.perf_counter() - t0
        self.model.env.close()


def _rng_state() -> tuple:
    return torch.get_rng_state(), np.random.get_state(), random.getstate()  # noqa: NPY002


def _set_rng_state(state: tuple) -> None:
    torch.set_rng_state(state[0])
    np.random.set_state(state[1])  # noqa: NPY002
    random.setstate(state[2])


def _report(run: Run, plain: Run) -> None:
    cb = run.callback
    assert cb is not None
    identical = all(torch.equal(a, b) for a, b in zip(plain.model.policy.state_dict().values(),
                                                       run.model.policy.state_dict().values(), strict=True))
    slices = [int(s) for s in cb.history.get("timesteps", [])]
    print(f"  {run.name}:")
    print(f"    wall {run.wall:8.1f} s  (ratio {run.wall / plain.wall:.3f}, overhead {run.wall / plain.wall - 1:+.1%})"
          f"   CPU {run.cpu:8.1f} s  (ratio {run.cpu / plain.cpu:.3f}, overhead {run.cpu / plain.cpu - 1:+.1%})")
    if cb.mode == "async":
        total = run.wall + run.final_wait
        print(f"    final wait for the worker: {run.final_wait:.1f} s  (wall with it: {total / plain.wall - 1:+.1%})")
    print(f"    slices: {len(slices)} taken of {cb.due} due at {slices}; skipped {cb.skipped} "
          f"{cb.faults.by_reason or ''}")
    print(f"    training-thread landscape time {cb.thread_seconds:.2f} s "
          f"({cb.thread_seconds / max(run.wall - cb.thread_seconds, 1e-9):.2%} of training), waits for a full "
          f"queue {cb.wait_seconds:.2f} s; slices {np.round(cb.history.get('eval_seconds', []), 1).tolist()} s")
    print(f"    final parameters bit-identical to the run without the callback: {identical}")


def _n_envs(text: str) -> int:
    if text == "cores":
        return os.cpu_count() or 1
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"should be an int >= 1 or 'cores'. Received {text!r}")
    return n


def _round(args: argparse.Namespace, modes: list[str], priorities: list[str | None], timesteps: int, k: int,
           tmp: str) -> tuple[Run, list[Run]]:
    """One round: the run without the callback and one per variant, fresh models, the order rotated by ``k``."""
    options = {k: v for k, v in (("every_timesteps", args.every), ("resolution", args.resolution)) if v is not None}
    plain = Run("without callback", args.seed, None, f"{tmp}/r{k}-plain", args.n_envs)
    logged = []
    for m in modes:
        for p in (priorities if m == "async" else [None]):
            name = f"mode={m}" if m != "async" or len(priorities) == 1 else f"mode=async, priority={p}"
            logged.append(Run(name, args.seed, LandscapeCallback("Hopper-v5", mode=m, wait_at_end=False, **options),
                              f"{tmp}/r{k}-{m}-{p}", args.n_envs, p))
    runs = [plain, *logged]
    order = runs[k % len(runs):] + runs[:k % len(runs)]
    chunk = args.chunk if args.chunk > 0 else timesteps
    while any(run.done < timesteps for run in order):
        for run in order:
            if run.done < timesteps:
                run.train(min(chunk, timesteps - run.done))
                if run.done >= timesteps:  # its worker stops now, not while the other runs train
                    run.finish()
    return plain, logged


def _spread(values: list[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.3f}"
    q = statistics.quantiles(values, n=4, method="inclusive")
    return (f"median {statistics.median(values):.3f} ({statistics.median(values) - 1:+.1%}), "
            f"quartiles {q[0]:.3f}..{q[2]:.3f}, range {min(values):.3f}..{max(values):.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=60_000, help="training steps per run")
    parser.add_argument("--every", type=int, default=None, help="callback cadence (default: the callback's)")
    parser.add_argument("--resolution", type=int, default=None, help="grid points per axis (default: the callback's)")
    parser.add_argument("--mode", choices=(*MODES, "both"), default="both",
                        help="the callback's mode; 'both': an async and a sync run beside the plain one")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--long", action="store_true", help="1M timesteps (overrides --timesteps)")
    parser.add_argument("--chunk", type=int, default=10_240,
                        help="the runs take turns every this many steps, so all see the same machine load; "
                             "0: each run in one go, back to back")
    parser.add_argument("--n-envs", type=_n_envs, default=1,
                        help="env processes of a SubprocVecEnv (an int, or 'cores': one per core); 1: one env")
    parser.add_argument("--priority", nargs="+", choices=WORKER_PRIORITIES, default=None,
                        help="the async worker's CPU priority; several: one async run each (default: idle)")
    parser.add_argument("--rounds", type=int, default=1, help="repeat the comparison; print paired-ratio medians")
    args = parser.parse_args()
    if args.rounds < 1 or args.chunk < 0:
        parser.error(f"--rounds should be >= 1 and --chunk >= 0. Received {args.rounds} and {args.chunk}")
    timesteps = 1_000_000 if args.long else args.timesteps
    modes = list(MODES) if args.mode == "both" else [args.mode]
    priorities: list[str | None] = list(dict.fromkeys(args.priority)) if args.priority else [None]
    # One thread: torch's default thread count made PPO 8x slower on this project's 2-core machines.
    pin_threads(1)

    ratios: dict[str, list[tuple[float, float]]] = {}
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.rounds):
            plain, logged = _round(args, modes, priorities, timesteps, k, tmp)
            envs = f"SubprocVecEnv of {args.n_envs} envs" if args.n_envs > 1 else "one env"
            chunking = f"alternating every {args.chunk} steps" if args.chunk else "back to back"
            head = f"round {k + 1} of {args.rounds}: " if args.rounds > 1 else ""
            print(f"{head}PPO Hopper-v5 ({envs}, {os.cpu_count()} cores), {timesteps} timesteps, seed {args.seed}, "
                  f"runs {chunking}")
            print(f"  without callback: {plain.wall:8.1f} s wall, {plain.cpu:8.1f} s CPU")
            for run in logged:
                _report(run, plain)
                ratios.setdefault(run.name, []).append((run.wall / plain.wall,
                                                        (run.wall + run.final_wait) / plain.wall))
            if "async" in modes and args.n_envs == 1 and args.rounds == 1:
                children = resource.getrusage(resource.RUSAGE_CHILDREN)
                print(f"  CPU of the worker processes (other core): {children.ru_utime + children.ru_stime:.1f} s")
    load_after = os.getloadavg()
    if args.rounds > 1:
        print(f"paired wall-time ratios, with / without the callback, over {args.rounds} rounds:")
        for name, pairs in ratios.items():
            print(f"  {name}:")
            print(f"    training:                {_spread([a for a, _ in pairs])}")
            print(f"    with the final wait:     {_spread([b for _, b in pairs])}")
            print(f"    per round (training):    {' '.join(f'{a:.3f}' for a, _ in pairs)}")
    print("load average (1, 5, 15 min) before: " + " ".join(f"{x:.2f}" for x in load_before)
          + ", after: " + " ".join(f"{x:.2f}" for x in load_after))


if __name__ == "__main__":
    main()
