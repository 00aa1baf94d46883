"""Where the time of a policy landscape goes in the MuJoCo closed loop, beside the physics limit, in one run.

The landscape of ``scripts/bench_landscape.py``'s (b) (Hopper-v5 at 20 Hz, PPO's default 64-64 actor, early
termination off, a 14 x 14 grid of 100-step episodes) is evaluated once with the engine's phases timed:

- ``actor forward``: the batched forward of the K actors (``SB3PolicyObjective``'s controller), in the calling
  thread while the physics threads wait;
- ``physics phase``: the wall time of the threads' part of every control step (``MujocoClosedLoop._step``); it is
  split by a micro-benchmark on one thread of the same rows into ``mj_step`` itself and the state swaps
  (``mj_setState`` + ``mj_getState`` of ``mjSTATE_INTEGRATION``), and what remains of it is the thread pool and
  Python (the row loop, ``pool.map``, waiting for the slowest thread);
- ``observations and rewards``: recomputed from the states for all rows at once (numpy);
- ``other``: the rest of the engine's loop (bookkeeping of live rows, returns).

The physics limit (d) is ``data.ctrl[:] = a; mj_step(nstep=25)`` in a tight loop on all cores replaying the
landscape's own episodes (the policies' recorded actions from the same initial state: the same contacts and solver
work), measured in rounds interleaved with the landscape (each keeps its best).

Last, the engine's control step with and without its state layout (``MujocoClosedLoop._slices``), side by side.

Usage: ``python scripts/profile_closed_loop.py [--grid 14] [--horizon 100] [--threads 2] [--rounds 3]``.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=14)
    parser.add_argument("--horizon", type=int, default=100)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--rounds", type=int, default=3)
    return parser.parse_args(argv)


class Timers:
    """Seconds per phase of the last landscape, from wrappers around the engine's and objective's methods."""

    def __init__(self, objective: Any) -> None:
        import landscape_gym.engines.mujoco_closed_loop as closed_loop

        self.t = {"actor forward": 0.0, "physics phase": 0.0, "observations and rewards": 0.0}
        engine = objective.rollout_engine()
        self._wrap(engine, "_step", "physics phase")
        self._wrap(objective, "_actions", "actor forward")
        rewards = engine.rewards
        engine.rewards = lambda *a: self._timed("observations and rewards", rewards, *a)
        observations = closed_loop.observations
        closed_loop.observations = lambda *a: self._timed("observations and rewards", observations, *a)

    def _timed(self, key: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        self.t[key] += time.perf_counter() - t0
        return out

    def _wrap(self, obj: Any, name: str, key: str) -> None:
        fn = getattr(obj, name)
        setattr(obj, name, lambda *a, **k: self._timed(key, fn, *a, **k))

    def reset(self) -> None:
        self.t = dict.fromkeys(self.t, 0.0)


def _replay(engine: Any, s0: np.ndarray, actions: np.ndarray, rows: range, data: Any, swaps: bool) -> None:
    """The rows' episodes replayed from ``s0`` with their recorded actions (``swaps``: with the closed loop's
    ``mj_setState``/``mj_getState`` around every control step): the same simulations as the landscape's."""
    import mujoco

    model, spec, fs = engine.model, engine._spec, engine.frame_skip
    for i in rows:
        state = s0.copy()
        mujoco.mj_setState(model, data, s0, spec)
        for t in range(actions.shape[1]):
            if swaps:
                mujoco.mj_setState(model, data, state, spec)
            data.ctrl[:] = actions[i, t]
            mujoco.mj_step(model, data, nstep=fs)
            if swaps:
                mujoco.mj_getState(model, data, state, spec)


def _micro(engine: Any, s0: np.ndarray, actions: np.ndarray) -> tuple[float, float]:
    """Seconds per row-step on one thread of ``mj_step(nstep=frame_skip)`` alone and of the two state swaps, from
    replays of the recorded episodes without and with the swaps."""
    import mujoco

    data, rows = mujoco.MjData(engine.model), range(min(len(actions), 48))
    n = len(rows) * actions.shape[1]
    times = []
    for swaps in (False, True):
        t0 = time.perf_counter()
        _replay(engine, s0, actions, rows, data, swaps)
        times.append((time.perf_counter() - t0) / n)
    return times[0], max(0.0, times[1] - times[0])


def _physics_limit(engine: Any, s0: np.ndarray, actions: np.ndarray, threads: int) -> float:
    """(d): control steps per second of the tight ``mj_step`` loop replaying the landscape's own episodes on
    ``threads`` threads (the same simulations, so the same contacts and solver work)."""
    import mujoco

    n, horizon = actions.shape[:2]
    datas = [mujoco.MjData(engine.model) for _ in range(threads)]
    with ThreadPoolExecutor(threads) as pool:
        t0 = time.perf_counter()
        list(pool.map(lambda j: _replay(engine, s0, actions, range(j, n, threads), datas[j], False), range(threads)))
        return n * horizon / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    from landscape_gym.common.threads import pin_threads

    pin_threads(1)  # one torch/BLAS thread: the physics threads are the parallelism (see bench_landscape)
    from bench_envs import hopper
    from bench_landscape import policy_actions  # scripts/, this script's folder
    from stable_baselines3 import PPO

    from landscape_gym.grid.landscape import grid_coordinates
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.policy import SB3PolicyObjective

    factory = hopper(args.horizon)
    model = PPO("MlpPolicy", factory(), device="cpu", seed=0)
    f = SB3PolicyObjective(model, factory, engine="mujoco", threads=args.threads, n_episodes=10,
                           max_steps=args.horizon, check_determinism=False)
    X = random_plane(f.center, seed=0, normalization="filter", shapes=f.shapes).points(
        *grid_coordinates(0.5, args.grid))
    f(X[:2])  # the threads and their MjData exist before anything is timed
    engine = f.rollout_engine()
    actions = policy_actions(f, X)  # what the policies did: (d) replays the same simulations
    s0 = engine._initial(0)[0]
    timers = Timers(f)
    best, limit, phases = 0.0, 0.0, {}
    load = os.getloadavg()[0]
    for _ in range(args.rounds):
        timers.reset()
        t0 = time.perf_counter()
        f(X)
        wall = time.perf_counter() - t0
        if len(X) * args.horizon / wall > best:
            best, phases, total = len(X) * args.horizon / wall, dict(timers.t), wall
        limit = max(limit, _physics_limit(engine, s0, actions, args.threads))
    step, swap = _micro(engine, s0, actions)
    physics = phases.pop("physics phase")
    row_steps = len(X) * args.horizon / args.threads  # per thread
    rows = {"mj_step (per thread, from the micro-benchmark)": step * row_steps,
            "state swaps (mj_setState + mj_getState)": swap * row_steps,
            "thread pool, row loop, waiting": physics - (step + swap) * row_steps}
    print(f"Hopper-v5 20 Hz, 64-64 actor, {len(X)} points x {args.horizon} steps, {args.threads} physics threads; "
          f"best of {args.rounds} rounds; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"closed loop {best:,.0f} steps/s, physics limit (d) {limit:,.0f} steps/s: {best / limit:.2f} x (d)")
    print(f"{'phase':<52} {'seconds':>8} {'share':>7}")
    print(f"{'physics phase (wall, all threads)':<52} {physics:>8.3f} {physics / total:>7.1%}")
    for name, seconds in rows.items():
        print(f"  {name:<50} {seconds:>8.3f} {seconds / total:>7.1%}")
    for name, seconds in phases.items():
        print(f"{name:<52} {seconds:>8.3f} {seconds / total:>7.1%}")
    other = total - physics - sum(phases.values())
    print(f"{'other (live rows, returns, Python of the loop)':<52} {other:>8.3f} {other / total:>7.1%}")
    print(f"{'total':<52} {total:>8.3f} {1:>7.1%}")
    print(f"per row and control step, one thread: mj_step {step * 1e6:,.0f} µs, "
          f"the two state swaps {swap * 1e6:.1f} µs")
    _compare_layouts(f, X, args)
    f.close()
    return 0


def _compare_layouts(f: Any, X: np.ndarray, args: argparse.Namespace) -> None:
    """The engine's control step with the state's layout (the action into the state's ``ctrl``, ``qpos``/``qvel``
    read for all rows at once) and without it (through ``MjData`` row by row), in interleaved rounds: same values."""
    engine = f.rollout_engine()
    layout, best, values = engine._slices, {}, []
    mjdata, with_layout = "through MjData row by row", "with the state's layout"
    for _ in range(args.rounds):
        for name, slices in ((mjdata, None), (with_layout, layout)):
            engine._slices = slices
            t0 = time.perf_counter()
            values.append(f(X))
            best[name] = max(best.get(name, 0.0), len(X) * args.horizon / (time.perf_counter() - t0))
    engine._slices = layout
    assert all(np.array_equal(v, values[0]) for v in values), "the two control steps gave different values"
    for name, rate in best.items():
        print(f"control step {name:<28} {rate:>8,.0f} steps/s")
    print(f"with the layout / through MjData: {best[with_layout] / best[mjdata]:.3f} (values bit for bit the same)")


if __name__ == "__main__":
    raise SystemExit(main())
