"""Benchmark: what a landscape costs, side by side in one run, Hopper-v5 at 20 Hz (frame_skip 25).

Methods (every rate in control steps per second; one control step = 25 physics steps):

(a) ``naive``: the loop a user writes today: for each grid point load the flat vector into the SB3 model
    (``vector_to_parameters``) and call ``evaluate_policy`` with N episodes; measured twice, at the benchmark's
    horizon and at the paper's (400 steps, 10 episodes per point, ``--paper-naive-points`` points), which is the
    baseline of the paper-scale columns;
(b) ``policy``: :func:`landscape_gym.grid.landscape.evaluate` of an
    :class:`~landscape_gym.objectives.policy.SB3PolicyObjective`, three ways: the generic engine
    :class:`~landscape_gym.engines.env_pool.EnvPool` in one process; the MuJoCo closed loop
    (:class:`~landscape_gym.engines.mujoco_closed_loop.MujocoClosedLoop`) on all cores as threads; the closed loop in
    the ``"processes"`` backend, one single-threaded worker per core (end to end: worker start-up included);
(c) ``trajectory``: the open-loop fast path (``mujoco.rollout`` on all cores,
    :class:`~landscape_gym.engines.mujoco_open_loop.MujocoOpenLoop`) of a
    :class:`~landscape_gym.objectives.trajectory.TrajectoryObjective`;
(d) ``mj_step``: the physics limit, ``data.ctrl[:] = a; mj_step(nstep=25)`` per control step in a tight loop, on
    one core and on all cores (one Python thread and ``MjData`` per core; ``mj_step`` releases the GIL), replaying
    the very episodes of (b) (its policies' actions, recorded on its grid) and of (c) from the same initial state:
    the physics of different episodes costs differently (contacts), so a limit is of the same simulations;
(e) ``pendulum``: the paper-scale pendulum trajectory grid (100 x 100 points, T = 200), really run.

Rates (a)-(d) are per simulated control step with early termination off (``terminate_when_unhealthy=False``), so
every method simulates the same steps. Methods run in interleaved rounds (a, b, c, d, a, b, ...) and each keeps
its best round, so a background job slows all of them alike. The paper-scale column extrapolates a 100 x 100 grid,
10 episodes of 400 control steps (20 s) per point: (a) and (d) simulate all 10 episodes (4e7 steps); the project's
policy evaluation (b) simulates one, since with a fixed initial state and a deterministic policy the 10 episodes
are identical (4e6 steps), and stops each at termination: ``paper, term.`` scales (b) by the mean episode length
measured on the grid with termination on (for this model; a trained hopper falls later, a random one at once).

Profile (pyinstrument, generic policy path, K = 32 points x 100 steps, load average ~3 on 2 cores)::

    EnvPool.rollout                        7.54 s  100 %
      env.step (wrapper stack)             7.40 s   98 %
        mj_step (the physics)              6.87 s   91 %
      batched actor forward (32 actors)    0.08 s    1 %
    first call only: 32 x gym.make         0.34 s  (env copies are kept between calls)

Findings: the physics is 91 % of the time; Gymnasium's Python per step (wrappers, ``_get_obs``, the reward, info
dicts) is ~7 % and the batched actor forward ~1 %, so shaving Python buys little. The win is (1) doing less work:
one episode instead of N identical ones and none after termination, and (2) using every core: one process runs
the physics of one core; the closed loop puts every live episode's ``mj_step`` on a pool of threads (one
``MjData`` per thread, each episode's ``mjSTATE_INTEGRATION`` state, warmstart included, swapped in and out,
which is what makes it bitwise equal to the env), and the ``"processes"``/``"ray"`` backends split the grid into
chunks over single-threaded workers. ``mujoco.rollout`` cannot carry the closed loop: it returns
``mjSTATE_FULLPHYSICS`` states, which exclude ``mjSTATE_WARMSTART``, so cutting it at every control step would
restart the solver from another warmstart and drift from the env.

Measured on the 2-core reference machine with the defaults (load average 0.75-1.2; docs/performance.md has the
whole output and what changed)::

    method                                       steps/s  vs (d)  paper scale paper, term.  vs (a)
    (a) naive at 400 steps x 10 episodes           1,324    0.31        8.4 h        8.4 h     1.0
    (a) naive: load + evaluate_policy              1,337    0.31        8.3 h        8.3 h     1.0
    (b) policy, EnvPool, 1 process                 1,912    0.45     34.9 min      1.4 min   358.7
    (b) policy, closed loop, 2 threads             3,987    0.94     16.7 min      40.38 s   748.1
    (b) policy, processes x2 (end to end)          4,100    0.96     16.3 min      39.28 s   769.1
    (c) trajectory fast path, 2 threads            4,828    1.14        2.3 h        2.3 h     3.6
    (d) mj_step loop, (b)'s actions, 1 core        2,234    0.53        5.0 h        5.0 h     1.7
    (d) mj_step loop, (b)'s actions, 2 threads     4,253    1.00        2.6 h        2.6 h     3.2
    (d) mj_step loop, (c)'s actions, 2 threads     4,912    1.16        2.3 h        2.3 h     3.7
    (e) pendulum 100x100, T=200, really run    14,214,264               0.14 s

``vs (d)`` is over the ``mj_step`` loop replaying (b)'s own episodes (the policies' recorded actions from the same
initial state); (c) is also compared with the replay of its own sequences (0.98 here). The paper-scale columns
and ``vs (a)`` extrapolate from the naive loop at the paper's 400 steps and 10 episodes per point.

Usage: ``python scripts/bench_landscape.py`` (3-5 minutes on 2 cores), ``--full`` for a real paper-scale (b).
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

PAPER_POINTS, PAPER_EPISODES, PAPER_STEPS = 100 * 100, 10, 400
NAIVE_PAPER = "(a) naive at 400 steps x 10 episodes"
"""The baseline of the paper-scale columns: the naive loop at the paper's horizon and episodes per point."""


def _hms(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.2f} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=14, help="grid points per axis of (b)")
    parser.add_argument("--horizon", type=int, default=100, help="control steps per episode of (a)-(d)")
    parser.add_argument("--naive-grid", type=int, default=3, help="grid points per axis of (a)")
    parser.add_argument("--naive-episodes", type=int, default=2, help="episodes per point of (a)")
    parser.add_argument("--paper-naive-points", type=int, default=2,
                        help="points of (a) at the paper's horizon (400 steps, 10 episodes per point)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds; each method keeps its best")
    parser.add_argument("--full", action="store_true", help="(b): 100 x 100 points, 10 episodes, 400 steps")
    args = parser.parse_args(argv)
    if args.full:
        args.grid, args.horizon, args.repeats = 100, PAPER_STEPS, 1
    return args


@dataclass
class Bench:
    """What every method shares: the model, the env factory, the plane and the grid of (b)-(d)."""

    args: argparse.Namespace
    model: Any
    factory: Any
    plane: Any
    objectives: dict[str, Any]
    extent: float = 0.5
    closers: list[Callable[[], None]] = field(default_factory=list)

    @property
    def n_points(self) -> int:
        return self.args.grid**2

    @property
    def batch(self) -> int:
        return max(1, -(-self.n_points // (2 * self.args.workers)))  # two chunks per worker

    def close(self) -> None:
        for close in self.closers:
            close()
        for f in self.objectives.values():
            f.close()


def _setup(args: argparse.Namespace) -> Bench:
    from bench_envs import hopper
    from stable_baselines3 import PPO

    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.policy import SB3PolicyObjective

    factory = hopper(args.horizon)
    model = PPO("MlpPolicy", factory(), device="cpu", seed=0)  # default net_arch: 64-64 tanh
    common = dict(n_episodes=PAPER_EPISODES, max_steps=args.horizon, check_determinism=False)
    objectives = {
        "generic": SB3PolicyObjective(model, factory, engine="generic", **common),
        "fast": SB3PolicyObjective(model, factory, engine="mujoco", threads=args.workers, **common),
        "workers": SB3PolicyObjective(model, factory, engine="mujoco", **common),  # 1 thread in each worker
    }
    fast = objectives["fast"]
    assert fast.effective_episodes == 1  # fixed initial state + deterministic policy: 10 episodes are one
    plane = random_plane(fast.center, seed=0, normalization="filter", shapes=fast.shapes)
    return Bench(args=args, model=model, factory=factory, plane=plane, objectives=objectives)


def _naive_method(b: Bench, horizon: int, episodes: int, points: np.ndarray) -> Callable[[], int]:
    """(a): load each point into the model and call ``evaluate_policy`` with ``episodes`` episodes of ``horizon``
    control steps (early termination off, so every episode runs the horizon)."""
    import torch
    from bench_envs import hopper
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    model = b.model
    params = list(model.policy.mlp_extractor.policy_net.parameters()) + list(model.policy.action_net.parameters())
    factory = hopper(horizon)
    vec_env = DummyVecEnv([factory])
    center = b.objectives["fast"].center

    def naive() -> int:
        for x in points:
            torch.nn.utils.vector_to_parameters(torch.as_tensor(x, dtype=torch.float32), params)
            evaluate_policy(model, vec_env, n_eval_episodes=episodes, deterministic=True)
        torch.nn.utils.vector_to_parameters(torch.as_tensor(center, dtype=torch.float32), params)
        return len(points) * episodes * horizon

    return naive


def _policy_method(b: Bench, f: Any, backend: str = "inprocess") -> Callable[[], int]:
    """(b): the project's landscape of the policy objective ``f`` on one chunk backend."""
    from landscape_gym.grid.landscape import evaluate

    size = b.batch if backend != "inprocess" else max(b.batch, 1024)  # one process: the fewer chunks the better

    def run() -> int:
        s0 = f.simulated_steps
        evaluate(f, b.plane, b.extent, b.args.grid, batch_size=size, backend=backend, workers=b.args.workers)
        return f.simulated_steps - s0 if backend == "inprocess" else b.n_points * b.args.horizon

    return run


def policy_actions(f: Any, points: np.ndarray) -> np.ndarray:
    """The actions the policy objective ``f``'s controller gave at every control step of ``points``' episodes,
    ``(K, H, action_dim)`` as the env got them (its action dtype), recorded around its rollout engine."""
    engine = f.rollout_engine()
    rollout, steps = engine.rollout, []

    def recording(k: int, act: Callable[..., Any], max_steps: int, seed: Any = 0) -> Any:
        def act_and_keep(obs: np.ndarray, t: int) -> np.ndarray:
            actions = act(obs, t)
            steps.append(np.asarray(actions).astype(engine.action_dtype))
            return actions
        return rollout(k, act_and_keep, max_steps, seed)

    engine.rollout = recording
    try:
        f(points)
    finally:
        engine.rollout = rollout
    return np.stack(steps, axis=1)


def _trajectory_and_physics(b: Bench) -> dict[str, Callable[[], int]]:
    """(c) the open-loop fast path, and (d) the ``mj_step`` limit of the very same simulations: from the same
    initial state, (b)'s policy actions (recorded on (b)'s grid) and (c)'s action sequences, replayed."""
    import mujoco
    from bench_envs import NO_TERMINATION

    from landscape_gym.grid.landscape import grid_coordinates
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    H, W, n = b.args.horizon, b.args.workers, b.n_points
    traj = TrajectoryObjective("Hopper-v5", horizon_steps=H, control_hz=20, engine="mujoco", threads=W,
                               env_kwargs=NO_TERMINATION)
    b.objectives["trajectory"] = traj
    X_traj = np.random.default_rng(0).normal(0.0, 0.3, (n, traj.dim))
    env = b.factory()
    env.reset()
    mjm, fs = env.unwrapped.model, env.unwrapped.frame_skip
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    s0 = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, env.unwrapped.data, s0, spec)
    ctrl = {"b": policy_actions(b.objectives["fast"], b.plane.points(*grid_coordinates(b.extent, b.args.grid))),
            "c": traj.actions(X_traj)}
    datas = [mujoco.MjData(mjm) for _ in range(W)]
    threads = ThreadPoolExecutor(max_workers=W)
    b.closers.append(threads.shutdown)

    def trajectory() -> int:
        traj(X_traj)
        return n * H

    def physics_rows(rows: range, data: Any, actions: np.ndarray) -> None:
        for i in rows:
            mujoco.mj_setState(mjm, data, s0, spec)
            for t in range(H):
                data.ctrl[:] = actions[i, t]
                mujoco.mj_step(mjm, data, nstep=fs)

    def physics(which: str, cores: int) -> Callable[[], int]:
        def run() -> int:
            parts = [range(j, n, cores) for j in range(cores)]
            list(threads.map(physics_rows, parts, datas[:cores], [ctrl[which]] * cores))
            return n * H
        return run

    return {f"(c) trajectory fast path, {W} threads": trajectory,
            "(d) mj_step loop, (b)'s actions, 1 core": physics("b", 1),
            f"(d) mj_step loop, (b)'s actions, {W} threads": physics("b", W),
            f"(d) mj_step loop, (c)'s actions, {W} threads": physics("c", W), "_frame_skip": lambda: fs}


def _race(methods: dict[str, Callable[[], int]], repeats: int) -> dict[str, float]:
    """Interleaved rounds (a, b, c, d, a, b, ...); each method keeps its best rate in control steps per second."""
    best: dict[str, float] = {}
    for _ in range(repeats):
        for name, fn in methods.items():
            t0 = time.perf_counter()
            steps = fn()
            best[name] = max(best.get(name, 0.0), steps / (time.perf_counter() - t0))
    return best


def _termination_length(b: Bench) -> tuple[float, int]:
    """Mean episode length of (b) on the grid with termination on, and the number of points measured."""
    from bench_envs import hopper

    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.objectives.policy import SB3PolicyObjective

    factory = hopper(PAPER_STEPS, termination=True)
    f = SB3PolicyObjective(b.model, factory, engine="mujoco", threads=b.args.workers, n_episodes=PAPER_EPISODES,
                           max_steps=None, check_determinism=False)
    b.objectives["termination"] = f
    side = b.args.naive_grid * 2 + 1
    evaluate(f, b.plane, b.extent, side, batch_size=1024)
    return f.simulated_steps / side**2, side**2


def _pendulum_seconds() -> float:
    """(e): the pendulum trajectory grid at paper scale (100 x 100 points, T = 200), really run."""
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.pendulum import PendulumTrajectory

    pend = PendulumTrajectory(horizon=200)
    plane = random_plane(pend.center, seed=0)
    evaluate(pend, plane, 1.0, 11, batch_size=121)  # warm-up
    t0 = time.perf_counter()
    evaluate(pend, plane, 1.0, 100, batch_size=10_000)
    return time.perf_counter() - t0


def _report(b: Bench, best: dict[str, float], fs: int, n_naive: int, mean_length: float, n_term: int,
            t_pend: float) -> None:
    args, W, cores = b.args, b.args.workers, os.cpu_count() or 1
    limit = best[f"(d) mj_step loop, (b)'s actions, {W} threads"]
    limit_c = best[f"(d) mj_step loop, (c)'s actions, {W} threads"]
    naive_paper = PAPER_POINTS * PAPER_EPISODES * PAPER_STEPS / best[NAIVE_PAPER]
    print(f"Hopper-v5 at 20 Hz (frame_skip {fs}), PPO default net_arch, {cores} cores, {W} workers/threads; "
          f"(b)-(d): {b.n_points} points x {args.horizon} steps, (a): {n_naive} points x {args.naive_episodes} "
          f"episodes x {args.horizon} steps, and {args.paper_naive_points} points x {PAPER_EPISODES} x {PAPER_STEPS} "
          f"at the paper's horizon; best of {args.repeats} interleaved rounds; paper scale and vs (a): from "
          f"{NAIVE_PAPER!r}")
    print(f"{'method':<42} {'steps/s':>9} {'vs (d)':>7} {'paper scale':>12} {'paper, term.':>12} {'vs (a)':>7}")
    for name, rate in best.items():
        episodes = 1 if name.startswith("(b)") else PAPER_EPISODES
        paper = PAPER_POINTS * episodes * PAPER_STEPS / rate
        with_term = paper * mean_length / PAPER_STEPS if name.startswith("(b)") else paper
        print(f"{name:<42} {rate:>9,.0f} {rate / limit:>7.2f} {_hms(paper):>12} {_hms(with_term):>12} "
              f"{naive_paper / with_term:>7.1f}")
    print(f"{'(e) pendulum 100x100, T=200, really run':<42} {PAPER_POINTS * 200 / t_pend:>9,.0f} {'':>7} "
          f"{_hms(t_pend):>12}")
    print(f"effective episodes per point of (b): {b.objectives['fast'].effective_episodes} of {PAPER_EPISODES}; "
          f"mean episode length with termination on: {mean_length:.1f} of {PAPER_STEPS} steps ({n_term} points "
          "of this plane)")
    b_rate = max(r for n, r in best.items() if n.startswith("(b)"))
    c_rate = best[f"(c) trajectory fast path, {W} threads"]
    print(f"vs (d): over the mj_step loop of the same simulations, (b) and the other rows over (b)'s, (c) over "
          f"(c)'s: (c) {c_rate / limit_c:.2f} x its own (d)")
    b_paper = PAPER_POINTS * PAPER_STEPS / b_rate
    checks = [
        ("(b) per step >= 0.9 x (d) of the same simulations", b_rate / limit, 0.9),
        ("(c) per step >= 0.9 x (d) of the same simulations", c_rate / limit_c, 0.9),
        ("(b) paper scale >= 25 x (a), no termination savings", naive_paper / b_paper, 25.0),
        ("(b) paper scale >= 25 x (a), with this model's termination",
         naive_paper / (b_paper * mean_length / PAPER_STEPS), 25.0),
    ]
    for what, value, target in checks:
        print(f"target {what}: {value:.2f} {'met' if value >= target else 'NOT met'}")
    print(f"target (e) paper scale well under a second: {t_pend:.3f} s {'met' if t_pend < 1.0 else 'NOT met'}")


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    # One torch/BLAS thread: torch's default thread count on this 2-core machine made PPO training 8x slower and
    # batched forwards up to 100x slower; parallelism comes from processes and physics threads instead.
    from landscape_gym.common.threads import pin_threads
    from landscape_gym.grid.landscape import grid_coordinates

    pin_threads(1)
    b = _setup(args)
    W, f = args.workers, b.objectives
    naive_points = b.plane.points(*grid_coordinates(b.extent, args.naive_grid))
    n_naive = len(naive_points)
    naive = _naive_method(b, args.horizon, args.naive_episodes, naive_points)
    paper_naive = _naive_method(b, PAPER_STEPS, PAPER_EPISODES, naive_points[:args.paper_naive_points])
    other = _trajectory_and_physics(b)
    fs = other.pop("_frame_skip")()
    # Sanity: the closed loop and the env pool agree on this grid.
    probe = b.plane.points(*grid_coordinates(b.extent, 2))
    np.testing.assert_allclose(f["fast"](probe), f["generic"](probe), rtol=0, atol=1e-9)
    methods: dict[str, Callable[[], int]] = {
        NAIVE_PAPER: paper_naive,
        "(a) naive: load + evaluate_policy": naive,
        "(b) policy, EnvPool, 1 process": _policy_method(b, f["generic"]),
        f"(b) policy, closed loop, {W} threads": _policy_method(b, f["fast"]),
        f"(b) policy, processes x{W} (end to end)": _policy_method(b, f["workers"], "processes"),
        **other,
    }
    if args.full:  # (b) really at paper scale, once
        methods = {k: v for k, v in methods.items() if not k.startswith("(b) policy, EnvPool")}
    best = _race(methods, args.repeats)
    mean_length, n_term = _termination_length(b)
    t_pend = _pendulum_seconds()
    b.close()
    _report(b, best, fs, n_naive, mean_length, n_term, t_pend)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
