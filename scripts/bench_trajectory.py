"""Benchmark: control steps per second of trajectory evaluation, side by side, Hopper-v5 at 20 Hz.

Measured in one run on the same K action sequences (H control steps of frame_skip = 25 physics steps):

1. ``generic``: :class:`~landscape_gym.objectives.trajectory.TrajectoryObjective` on the
   generic engine, :class:`~landscape_gym.engines.env_pool.EnvPool` (K env copies stepped together from Python);
2. ``fast, 1 thread`` and ``fast, N threads``: the ``mujoco.rollout`` engine,
   :class:`~landscape_gym.engines.mujoco_open_loop.MujocoOpenLoop` (returns recomputed from states);
3. ``mj_step loop, 1 thread`` and ``mj_step loop, N threads``: raw physics, ``data.ctrl[:] = a;
   mj_step(model, data, nstep=frame_skip)`` per control step in a tight loop (the N-thread version runs N such
   loops on their own ``MjData`` in Python threads; the bindings release the GIL inside ``mj_step``). This is
   the physics limit the fast path is compared with.

Termination is switched off (``terminate_when_unhealthy=False``) so every method simulates exactly K·H control
steps; with termination the generic path stops early while the fast path always simulates the full horizon
(its returns are still exact). Each timing is the best of ``--repeats`` after a warm-up.

Measured on the 2-core reference machine (K=128, H=20, ``--repeats 5``) while other jobs kept its load average
at 5-7, so absolute rates are low and two threads hardly scale (docs/trajectory.md has a second run)::

    method                        control steps/s  vs 1-thread limit  vs N-thread limit
    generic (EnvPool)                         466               0.82               0.64
    fast, 1 thread                            880               1.54               1.21
    fast, 2 threads                           632               1.11               0.87
    mj_step loop, 1 thread                    570               1.00               0.78
    mj_step loop, 2 threads                   726               1.27               1.00
    fast path, 2 threads: 82% of its time inside mujoco.rollout
    target fast / multi-threaded physics limit >= 0.8: 0.87 met

Profile findings: a raw ``mj_step(nstep=20000)`` of Hopper ran at ~10k physics steps/s here (~100 µs a step,
load included), so physics dominates every method; the fast path's time is inside ``mujoco.rollout`` apart from
repeating the controls to substeps and the vectorized return (a few % of it; the "% inside" line is noisy under
load). The state buffer (K x H*frame_skip x 13 doubles) written for every substep is negligible against a step.
The generic path adds Python per env step (wrapper stack, observation building), which matters more on a fast CPU.
With termination on, the generic path stops early while ``mujoco.rollout`` simulates the whole horizon; the
second table (Hopper and Walker2d only) times that case, with the closed loop that the ``mujoco`` engine uses
for envs that terminate. Quiet-machine run (``--horizon 100 --k 64``, mean episode length 3.9 of 100 steps)::

    generic (EnvPool)                   0.226 s per batch   1.00x
    mujoco.rollout, 2 threads           2.895 s per batch   0.08x
    closed loop, 2 threads              0.114 s per batch   1.98x
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np


def best_time(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--k", type=int, default=128, help="sequences per batch")
    parser.add_argument("--horizon", type=int, default=20, help="control steps per sequence")
    parser.add_argument("--control-hz", type=float, default=20.0)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--repeats", type=int, default=3)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    import mujoco

    from landscape_gym.envs.factory import make_env
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    env_kwargs = {"terminate_when_unhealthy": False} if args.env in ("Hopper-v5", "Walker2d-v5") else {}
    common = {"horizon_steps": args.horizon, "control_hz": args.control_hz, "env_kwargs": env_kwargs}
    generic = TrajectoryObjective(args.env, engine="generic", **common)
    fast1 = TrajectoryObjective(args.env, engine="mujoco", threads=1, **common)
    fastn = TrajectoryObjective(args.env, engine="mujoco", threads=args.threads, **common)
    X = np.random.default_rng(0).normal(0.0, 0.3, (args.k, generic.dim))
    steps = args.k * args.horizon

    # The raw physics loop, on the same initial state and controls.
    env = make_env(args.env, control_hz=args.control_hz, **env_kwargs)
    env.reset()
    model = env.unwrapped.model
    fs = env.unwrapped.frame_skip
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, env.unwrapped.data, s0, spec)
    ws0 = env.unwrapped.data.qacc_warmstart.copy()
    ctrl = generic.actions(X).astype(np.float32).astype(np.float64)

    def physics_loop(rows: range, data: mujoco.MjData) -> None:
        for i in rows:
            mujoco.mj_setState(model, data, s0, spec)
            data.qacc_warmstart[:] = ws0
            for t in range(args.horizon):
                data.ctrl[:] = ctrl[i, t]
                mujoco.mj_step(model, data, nstep=fs)

    data1 = mujoco.MjData(model)
    datas = [mujoco.MjData(model) for _ in range(args.threads)]
    pool = ThreadPoolExecutor(max_workers=args.threads)

    def physics_threads() -> None:
        shares = [range(j, args.k, args.threads) for j in range(args.threads)]
        list(pool.map(physics_loop, shares, datas))

    # Sanity: all three evaluate the same returns.
    np.testing.assert_allclose(fastn(X), generic(X), atol=1e-9)

    timings = {
        "generic (EnvPool)": best_time(lambda: generic(X), args.repeats),
        "fast, 1 thread": best_time(lambda: fast1(X), args.repeats),
        f"fast, {args.threads} threads": best_time(lambda: fastn(X), args.repeats),
        "mj_step loop, 1 thread": best_time(lambda: physics_loop(range(args.k), data1), args.repeats),
        f"mj_step loop, {args.threads} threads": best_time(physics_threads, args.repeats),
    }
    # Where the fast path spends its time.
    fast = fastn.rollout_engine()
    seqs = fastn.actions(X).astype(np.float32).astype(np.float64)
    start, warmstart = fast._initial([fastn.seed])
    t_phys = best_time(lambda: fast._physics(seqs, start, warmstart), args.repeats)
    pool.shutdown()

    limit1 = steps / timings["mj_step loop, 1 thread"]
    limitn = steps / timings[f"mj_step loop, {args.threads} threads"]
    print(f"{args.env} at {args.control_hz:g} Hz (frame_skip {fs}), K={args.k}, H={args.horizon}: {steps} control "
          f"steps per batch, {os.cpu_count()} cores")
    print(f"{'method':<28} {'control steps/s':>16} {'vs 1-thread limit':>18} {'vs N-thread limit':>18}")
    for name, t in timings.items():
        rate = steps / t
        print(f"{name:<28} {rate:>16,.0f} {rate / limit1:>18.2f} {rate / limitn:>18.2f}")
    total = timings[f"fast, {args.threads} threads"]
    print(f"fast path, {args.threads} threads: {100 * t_phys / total:.0f}% of its time inside mujoco.rollout")
    target = (steps / total) / limitn
    print(f"target fast / multi-threaded physics limit >= 0.8: {target:.2f} {'met' if target >= 0.8 else 'NOT met'}")
    if env_kwargs:
        with_termination(args, X)
    return 0


def with_termination(args: argparse.Namespace, X: np.ndarray) -> None:
    """The env's own termination on: seconds per batch of the generic path and both MuJoCo engines.

    ``mujoco.rollout`` simulates every sequence to the horizon; the closed loop (what the ``mujoco`` engine
    uses for envs that terminate) stops a sequence at its termination, as the generic path does.
    """
    from landscape_gym.engines import MujocoOpenLoop, OpenLoop
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    common = {"horizon_steps": args.horizon, "control_hz": args.control_hz}
    generic = TrajectoryObjective(args.env, engine="generic", **common)
    closed = TrajectoryObjective(args.env, engine="mujoco", threads=args.threads, **common)
    open_loop = MujocoOpenLoop(generic.make_env, threads=args.threads)
    seqs = OpenLoop(generic.actions(X))

    def run_open_loop() -> np.ndarray:
        return open_loop.rollout(len(X), seqs, max_steps=args.horizon).returns

    np.testing.assert_allclose(closed(X), generic(X), atol=1e-9)
    np.testing.assert_allclose(run_open_loop(), generic(X), atol=1e-9)
    mean_len = float(generic.rollout(X).lengths.mean())
    timings = {
        "generic (EnvPool)": best_time(lambda: generic(X), args.repeats),
        f"mujoco.rollout, {args.threads} threads": best_time(run_open_loop, args.repeats),
        f"closed loop, {args.threads} threads": best_time(lambda: closed(X), args.repeats),
    }
    print(f"\nwith the env's termination: mean episode length {mean_len:.1f} of {args.horizon} steps")
    print(f"{'method':<28} {'s per batch':>12} {'vs generic':>11}")
    for name, t in timings.items():
        print(f"{name:<28} {t:>12.3f} {timings['generic (EnvPool)'] / t:>10.2f}x")
    open_loop.close()


if __name__ == "__main__":
    raise SystemExit(main())
