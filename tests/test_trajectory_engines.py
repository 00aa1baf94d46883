"""Which MuJoCo engine the trajectory objective's `mujoco` engine choice runs, and that both equal the env."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.engines import MujocoClosedLoop, MujocoOpenLoop, RolloutEngine
from landscape_gym.objectives.trajectory import TrajectoryObjective


@pytest.mark.parametrize("env_id,kwargs,engine", [
    ("Hopper-v5", {}, MujocoClosedLoop),  # terminates: stop stepping a sequence when it falls
    ("Hopper-v5", {"terminate_when_unhealthy": False}, MujocoOpenLoop),
    ("HalfCheetah-v5", {}, MujocoOpenLoop),  # never terminates: mujoco.rollout over whole sequences
])
def test_engine_choice_and_equality_with_the_env(env_id, kwargs, engine):
    common = {"horizon_steps": 30, "control_hz": 20, "env_kwargs": kwargs, "threads": 1}
    fast = TrajectoryObjective(env_id, engine="mujoco", **common)
    generic = TrajectoryObjective(env_id, engine="generic", **common)
    X = np.random.default_rng(0).normal(0.0, 0.8, (6, fast.dim))
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)
    assert isinstance(fast.rollout_engine(), engine) and isinstance(fast.rollout_engine(), RolloutEngine)
    np.testing.assert_array_equal(fast.last_result.lengths, generic.last_result.lengths)
    assert fast.simulated_steps == generic.simulated_steps


def test_closed_loop_respects_clipping():
    common = {"horizon_steps": 10, "control_hz": 20, "threads": 1, "clip_actions": True}
    fast = TrajectoryObjective("Hopper-v5", engine="mujoco", **common)
    generic = TrajectoryObjective("Hopper-v5", engine="generic", **common)
    X = np.full((2, fast.dim), 5.0)  # far outside [-1, 1]
    X[1] *= -1
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)


class _EngineThreads:
    """Evaluates the objective, then reports its engine's thread count (run inside worker processes)."""

    def __init__(self, objective):
        self.objective = objective

    def __call__(self, X):
        self.objective(X)
        return np.full(len(X), float(self.objective.rollout_engine().nthread))


@pytest.mark.parametrize("env_id", ["Hopper-v5", "HalfCheetah-v5"])
def test_forked_workers_use_one_physics_thread_each(env_id):
    from landscape_gym.grid.execution import run_chunks

    f = TrajectoryObjective(env_id, horizon_steps=5, control_hz=20, engine="mujoco")
    X = np.zeros((2, f.dim))
    f(X)  # the parent builds its engine (all cores) before the workers fork
    seen = {}
    run_chunks(_EngineThreads(f), [(0, X), (1, X)], lambda i, v: seen.setdefault(i, v), backend="processes",
               workers=2)
    assert all((v == 1.0).all() for v in seen.values())


def _engines():
    from landscape_gym.engines import EnvPool

    return [EnvPool, lambda make: MujocoClosedLoop(make, threads=2), lambda make: MujocoOpenLoop(make, threads=2)]


@pytest.mark.parametrize("seed", [0, [0, 1, 0, 2]])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_every_engine_follows_the_protocol_with_an_open_loop_controller(which, seed):
    """One contract, three engines: the same OpenLoop sequences give EnvPool's results to 1e-9.

    Plain Hopper-v5 (reset noise, no termination): a sequence of seeds gives each episode its own initial state.
    """
    import gymnasium as gym

    from landscape_gym.engines import EnvPool, OpenLoop

    def make():
        return gym.make("Hopper-v5", terminate_when_unhealthy=False, max_episode_steps=12)

    seqs = np.random.default_rng(4).normal(0.0, 0.5, (4, 15, 3))
    seqs[1] = seqs[2] = seqs[0]  # the same actions: only the initial states differ
    reference = EnvPool(make).rollout(4, OpenLoop(seqs), max_steps=15, seed=seed)
    engine = _engines()[which](make)
    assert isinstance(engine, RolloutEngine)
    result = engine.rollout(4, OpenLoop(seqs), max_steps=15, seed=seed)
    engine.close()
    np.testing.assert_allclose(result.returns, reference.returns, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(result.lengths, reference.lengths)
    assert result.lengths.tolist() == [12] * 4  # the env's TimeLimit truncates before max_steps
    if not isinstance(seed, int):
        assert reference.returns[0] == reference.returns[2] != reference.returns[1]


class _CountingPool:
    """Counts the ``mujoco.rollout`` calls of the open-loop engine."""

    def __init__(self, pool):
        self.pool, self.calls = pool, 0

    def rollout(self, *args, **kwargs):
        self.calls += 1
        return self.pool.rollout(*args, **kwargs)


def test_open_loop_engine_runs_whole_sequences_in_one_mujoco_rollout_call():
    f = TrajectoryObjective("HalfCheetah-v5", horizon_steps=20, control_hz=20, engine="mujoco", threads=2)
    engine = f.rollout_engine()
    assert isinstance(engine, MujocoOpenLoop)
    counting = _CountingPool(engine._rollout_pool())
    engine._rollout_pool = lambda: counting
    f(np.random.default_rng(5).normal(0.0, 0.5, (16, f.dim)))
    assert counting.calls == 1
    assert f.engine_reason.startswith("mujoco.rollout over whole sequences")


def test_engine_choice_is_pickled_without_its_engine_and_checks_its_arguments():
    import pickle

    from landscape_gym.engines import EngineChoice
    from landscape_gym.envs.factory import EnvFactory, deterministic_reset

    make = EnvFactory("Hopper-v5", control_hz=20, wrappers=(deterministic_reset(),))
    choice = EngineChoice("auto", make, threads=1)
    assert (choice.name, type(choice.get())) == ("mujoco", MujocoClosedLoop)
    assert choice.reason.startswith("closed loop")
    copy = pickle.loads(pickle.dumps(choice))
    assert copy._engine is None and (copy.name, copy.reason, copy.threads) == (choice.name, choice.reason, 1)
    assert isinstance(copy.get(), MujocoClosedLoop) and copy.get() is not choice.get()
    choice.close()
    copy.close()
    assert choice._engine is None
    generic = EngineChoice("generic", make)
    assert (generic.name, generic.reason) == ("generic", "requested")
    with pytest.raises(ValueError, match="`engine` should be one of"):
        EngineChoice("fast", make)
    with pytest.raises(ValueError, match="`threads` should be None or an int >= 1"):
        EngineChoice("auto", make, threads=0)
