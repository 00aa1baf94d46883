"""Which MuJoCo engine the trajectory objective's `mujoco` backend runs, and that both equal the env."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.objectives.mujoco_fast import MujocoClosedLoop, MujocoFastRollout
from landscape_gym.objectives.trajectory import TrajectoryObjective


@pytest.mark.parametrize("env_id,kwargs,engine", [
    ("Hopper-v5", {}, MujocoClosedLoop),  # terminates: stop stepping a sequence when it falls
    ("Hopper-v5", {"terminate_when_unhealthy": False}, MujocoFastRollout),
    ("HalfCheetah-v5", {}, MujocoFastRollout),  # never terminates: mujoco.rollout over whole sequences
])
def test_engine_choice_and_equality_with_the_env(env_id, kwargs, engine):
    common = {"horizon_steps": 30, "control_hz": 20, "env_kwargs": kwargs, "threads": 1}
    fast = TrajectoryObjective(env_id, backend="mujoco", **common)
    generic = TrajectoryObjective(env_id, backend="generic", **common)
    X = np.random.default_rng(0).normal(0.0, 0.8, (6, fast.dim))
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)
    assert isinstance(fast._fast_rollout(), engine)
    np.testing.assert_array_equal(fast.last_result.lengths, generic.last_result.lengths)
    assert fast.simulated_steps == generic.simulated_steps


def test_closed_loop_respects_clipping():
    common = {"horizon_steps": 10, "control_hz": 20, "threads": 1, "clip_actions": True}
    fast = TrajectoryObjective("Hopper-v5", backend="mujoco", **common)
    generic = TrajectoryObjective("Hopper-v5", backend="generic", **common)
    X = np.full((2, fast.dim), 5.0)  # far outside [-1, 1]
    X[1] *= -1
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)


class _EngineThreads:
    """Evaluates the objective, then reports its engine's thread count (run inside worker processes)."""

    def __init__(self, objective):
        self.objective = objective

    def __call__(self, X):
        self.objective(X)
        return np.full(len(X), float(self.objective._fast_rollout().nthread))


@pytest.mark.parametrize("env_id", ["Hopper-v5", "HalfCheetah-v5"])
def test_forked_workers_use_one_physics_thread_each(env_id):
    from landscape_gym.execution import run_chunks

    f = TrajectoryObjective(env_id, horizon_steps=5, control_hz=20, backend="mujoco")
    X = np.zeros((2, f.dim))
    f(X)  # the parent builds its engine (all cores) before the workers fork
    seen = {}
    run_chunks(_EngineThreads(f), [(0, X), (1, X)], lambda i, v: seen.setdefault(i, v), backend="processes",
               workers=2)
    assert all((v == 1.0).all() for v in seen.values())
