"""The policy objective's MuJoCo closed loop equals the env-pool path; the objective pickles for worker processes."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC

import landscape_gym  # noqa: F401  (registers the pendulum)
from landscape_gym.engines import EnvPool, MujocoClosedLoop, observations
from landscape_gym.envs.factory import EnvFactory, deterministic_reset
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.policy import SB3PolicyObjective


def _fixed(env_id, **kwargs):
    """``env_id`` at 20 Hz from a fixed initial state (zero reset noise)."""
    return EnvFactory(env_id, control_hz=20, wrappers=(deterministic_reset(0),), **kwargs)


def _pair(env, n_episodes=1, max_steps=40, deterministic=True, **kwargs):
    """The same objective on both engines, for a PPO model with the default net_arch."""
    probe = env()
    model = PPO("MlpPolicy", probe, device="cpu", seed=0)
    probe.close()
    common = dict(n_episodes=n_episodes, max_steps=max_steps, deterministic=deterministic, check_determinism=False,
                  **kwargs)
    return (SB3PolicyObjective(model, env, engine="generic", **common),
            SB3PolicyObjective(model, env, engine="mujoco", threads=1, **common))


def _points(f, k=5, scale=0.3):
    return f.center + scale * np.random.default_rng(1).standard_normal((k, f.dim))


@pytest.mark.parametrize("env_id", ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"])
def test_closed_loop_equals_env_pool(env_id):
    generic, fast = _pair(_fixed(env_id))
    assert fast.engine == "mujoco" and generic.engine == "generic"
    assert isinstance(fast.rollout_engine(), MujocoClosedLoop) and isinstance(generic.rollout_engine(), EnvPool)
    X = _points(generic)
    np.testing.assert_array_equal(fast(X), generic(X))  # bit for bit
    assert fast.simulated_steps == generic.simulated_steps


def test_closed_loop_terminates_where_the_env_does():
    generic, fast = _pair(_fixed("Hopper-v5"), max_steps=60)
    X = _points(generic, k=6, scale=1.0)
    np.testing.assert_array_equal(fast(X), generic(X))
    assert fast.simulated_steps == generic.simulated_steps < 6 * 60  # some episodes fell


def test_closed_loop_seeded_initial_states_and_noise():
    """Plain Hopper-v5 (reset noise): N seeded initial states per point, stochastic actions, 2 threads."""
    generic, fast = _pair(EnvFactory("Hopper-v5"), n_episodes=3, max_steps=30, deterministic=False)
    threaded = pickle.loads(pickle.dumps(fast))
    threaded.engine_choice.threads = 2
    assert fast.effective_episodes == 3
    X = _points(generic, k=3, scale=0.1)
    ref = generic(X)
    np.testing.assert_array_equal(fast(X), ref)
    np.testing.assert_array_equal(threaded(X), ref)
    assert threaded.rollout_engine().nthread == 2


def test_observations_follow_get_obs():
    for env_id in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"):
        env = gym.make(env_id)
        env.reset(seed=3)
        u = env.unwrapped
        u.data.qvel[:] = np.linspace(-20, 20, u.model.nv)  # beyond the clip range
        np.testing.assert_array_equal(observations(u, u.data.qpos[None], u.data.qvel[None])[0], u._get_obs())
        env.close()


def test_closed_loop_refuses_unsupported_envs():
    model = SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    with pytest.raises(ValueError, match="engine='mujoco'"):
        SB3PolicyObjective(model, "Pendulum-v1", max_steps=5, engine="mujoco")
    f = SB3PolicyObjective(model, "Pendulum-v1", max_steps=5)
    assert f.engine == "generic" and "not one of the envs" in f.engine_reason
    assert f.metadata()["engine"] == "generic" and f.metadata()["engine_reason"] == f.engine_reason
    with pytest.raises(ValueError, match="threads"):
        MujocoClosedLoop(_fixed("Hopper-v5"), threads=0)
    with pytest.raises(ValueError, match="`engine` should be one of"):
        SB3PolicyObjective(model, "Pendulum-v1", max_steps=5, engine="fast")


def test_pickled_copy_evaluates_the_same_and_cannot_snapshot():
    model = SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    f = SB3PolicyObjective(model, "Pendulum-v1", n_episodes=2, max_steps=20, deterministic=False)
    X = _points(f, k=3)
    copy = pickle.loads(pickle.dumps(f))
    before = f(X)
    np.testing.assert_array_equal(copy(X), before)
    with torch.no_grad():  # the copy does not follow later changes of the model (here: SAC's log_std head)
        for p in model.policy.actor.parameters():
            p.add_(1.0)
    np.testing.assert_array_equal(copy(X), before)
    with pytest.raises(RuntimeError, match="pickled copy"):
        copy.snapshot()


def test_processes_backend_equals_inprocess():
    factory = _fixed("Hopper-v5")
    model = PPO("MlpPolicy", factory(), policy_kwargs=dict(net_arch=[16]), device="cpu", seed=0)
    f = SB3PolicyObjective(model, factory, max_steps=15, check_determinism=False)
    plane = random_plane(f.center, seed=0)
    a = evaluate(f, plane, extent=0.5, resolution=3, batch_size=3)
    b = evaluate(f, plane, extent=0.5, resolution=3, batch_size=3, backend="processes", workers=2)
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_ray_backend_runs_the_pickled_policy_objective(tmp_path):
    pytest.importorskip("ray")
    import ray

    factory = _fixed("Hopper-v5")
    model = PPO("MlpPolicy", factory(), policy_kwargs=dict(net_arch=[16]), device="cpu", seed=0)
    f = SB3PolicyObjective(model, factory, max_steps=10, check_determinism=False)
    plane = random_plane(f.center, seed=0)
    a = evaluate(f, plane, extent=0.5, resolution=3, batch_size=3)
    try:
        b = evaluate(f, plane, extent=0.5, resolution=3, batch_size=3, backend="ray", workers=2,
                     chunk_dir=tmp_path / "chunks")
    finally:
        ray.shutdown()
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=1e-9)
    assert len(list((tmp_path / "chunks").glob("chunk-*.npy"))) == 3


def test_closed_loop_without_a_known_state_layout_steps_through_mjdata():
    """Where the state's layout cannot be relied on (``_slices`` None), the rows go through ``MjData``: same bits."""
    from landscape_gym.engines.mujoco_closed_loop import _state_slices

    generic, fast = _pair(_fixed("Hopper-v5"), max_steps=40)
    engine = fast.rollout_engine()
    assert _state_slices(engine.model) is not None  # Hopper's layout is known
    X = _points(generic, k=4, scale=1.0)
    with_layout = fast(X)
    engine._slices = None
    np.testing.assert_array_equal(fast(X), with_layout)
    np.testing.assert_array_equal(with_layout, generic(X))
