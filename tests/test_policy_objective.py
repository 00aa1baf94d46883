"""SB3PolicyObjective: the batched actor forward equals SB3's, returns equal evaluate_policy, bad input is refused."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from scipy.optimize import minimize
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import landscape_gym  # noqa: F401  (registers the pendulum)
from landscape_gym.engines import EnvPool
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.policy import SB3PolicyObjective
from landscape_gym.objectives.sb3_actor import actor_parameters
from landscape_gym.wrappers import DeterministicReset

PENDULUM = "landscape_gym/InvertedPendulum-v0"



def _load(objective: SB3PolicyObjective, x: np.ndarray) -> None:
    """Write a flat vector into the model's actor (the slow reference path the objective avoids)."""
    offset = 0
    for p in objective._actor.params:
        n = p.numel()
        p.data.copy_(torch.from_numpy(x[offset:offset + n]).reshape(p.shape))
        offset += n


CASES = [
    (PPO, "Pendulum-v1", dict(net_arch=[8]), {}),
    (PPO, "Pendulum-v1", dict(net_arch=[8, 8], squash_output=True), dict(use_sde=True)),
    (SAC, "Pendulum-v1", dict(net_arch=[8]), {}),
    (SAC, "Pendulum-v1", dict(net_arch=[8]), dict(use_sde=True)),
    (TD3, "Pendulum-v1", dict(net_arch=[8]), {}),
    (A2C, "CartPole-v1", dict(net_arch=[8]), {}),
    (PPO, "Hopper-v5", dict(net_arch=[16]), {}),
]


@pytest.mark.parametrize(("algo", "env_id", "policy_kwargs", "kwargs"), CASES,
                         ids=[f"{c[0].__name__}-{c[1]}-{i}" for i, c in enumerate(CASES)])
def test_batched_actions_equal_model_predict(algo, env_id, policy_kwargs, kwargs):
    model = algo("MlpPolicy", env_id, policy_kwargs=policy_kwargs, device="cpu", seed=0, **kwargs)
    f = SB3PolicyObjective(model, env_id, max_steps=5)
    rng = np.random.default_rng(0)
    X = f.center + rng.standard_normal((4, f.dim))
    obs = np.stack([model.observation_space.sample() for _ in range(6)]).astype(np.float64)
    got = f.predict(X, obs)
    for k, x in enumerate(X):
        _load(f, x)
        ref, _ = model.predict(obs, deterministic=True)
        # float32 rounding: the batched product may differ from the single one in the last bit
        np.testing.assert_allclose(got[k], ref, rtol=1e-5, atol=1e-5)


def test_parameter_vector_is_the_actor_only():
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=dict(pi=[4], vf=[16])), device="cpu")
    vec, names, shapes = actor_parameters(model)
    assert names == ["mlp_extractor.policy_net.0.weight", "mlp_extractor.policy_net.0.bias",
                     "action_net.weight", "action_net.bias"]
    assert shapes == [(4, 3), (4,), (1, 4), (1,)] and vec.shape == (21,)
    sac = SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[4]), device="cpu")
    _, names, _ = actor_parameters(sac)
    assert all(n.startswith("actor.") for n in names) and not any("critic" in n for n in names)


def test_returns_equal_evaluate_policy():
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    f = SB3PolicyObjective(model, "Pendulum-v1", n_episodes=2, max_steps=200)
    assert f.effective_episodes == 2
    X = f.center + np.random.default_rng(1).standard_normal((3, f.dim)) * 0.3
    values = f(X)
    for x, value in zip(X, values, strict=True):
        _load(f, x)
        returns = []
        for i in range(2):
            env = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
            env.seed(i)
            with pytest.warns(UserWarning, match="Monitor"):
                mean, _ = evaluate_policy(model, env, n_eval_episodes=1, deterministic=True)
            returns.append(mean)
        assert value == pytest.approx(np.mean(returns), rel=1e-5)


def test_vec_normalize_uses_frozen_statistics():
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), clip_obs=2.0)
    venv.obs_rms.mean = np.array([0.5, -0.2, 1.0])
    venv.obs_rms.var = np.array([0.1, 2.0, 4.0])
    model = PPO("MlpPolicy", venv, policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    f = SB3PolicyObjective(model, "Pendulum-v1", max_steps=5)
    obs = np.stack([model.observation_space.sample() for _ in range(5)]).astype(np.float64) * 3
    ref, _ = model.predict(venv.normalize_obs(obs.astype(np.float32)), deterministic=True)
    np.testing.assert_allclose(f.predict(f.center[None], obs)[0], ref, rtol=1e-5, atol=1e-6)
    venv.obs_rms.mean = np.zeros(3)  # training goes on: the objective keeps its snapshot ...
    np.testing.assert_allclose(f.predict(f.center[None], obs)[0], ref, rtol=1e-5, atol=1e-6)
    f.snapshot()  # ... until the next snapshot
    assert not np.allclose(f.predict(f.center[None], obs)[0], ref)
    assert f.metadata()["obs_normalization"] is True


def test_identical_episodes_are_simulated_once():
    model = PPO("MlpPolicy", PENDULUM, policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    fixed = SB3PolicyObjective(model, lambda: gym.make(PENDULUM, initial_angle=0.3), n_episodes=5)
    assert fixed.effective_episodes == 1
    noisy = SB3PolicyObjective(model, lambda: gym.make(PENDULUM, initial_angle=0.3, reset_noise_scale=0.2),
                               n_episodes=5)
    assert noisy.effective_episodes == 5
    stochastic = SB3PolicyObjective(model, lambda: gym.make(PENDULUM, initial_angle=0.3), n_episodes=3,
                                    deterministic=False)
    assert stochastic.effective_episodes == 3
    X = np.stack([fixed.center, fixed.center * 0.5])
    v = fixed(X)
    assert fixed.simulated_steps == 2 * 100
    np.testing.assert_array_equal(fixed(X), v)  # the same point gives the same value
    s = stochastic(X)
    np.testing.assert_array_equal(stochastic(X), s)  # common random numbers: the noise repeats
    assert not np.array_equal(s, v)


def test_episode_seeds_follow_seed_plus_i():
    pool = EnvPool(lambda: gym.make("Pendulum-v1"))
    res = pool.rollout(3, lambda obs, t: np.zeros((3, 1)), max_steps=3, seed=[5, 6, 5])
    assert res.returns[0] == res.returns[2] != res.returns[1]
    with pytest.raises(ValueError, match="sequence of k=3 seeds"):
        pool.rollout(3, lambda obs, t: np.zeros((3, 1)), max_steps=3, seed=[1, 2])


def test_slice_around_optimal_p_controller_is_best_at_center():
    # A linear policy on the paper's pendulum: action = w_alpha * alpha + w_omega * omega (+ bias, held at 0).
    env = lambda: gym.make(PENDULUM, initial_angle=0.5)  # noqa: E731
    model = PPO("MlpPolicy", PENDULUM, policy_kwargs=dict(net_arch=dict(pi=[], vf=[8])), device="cpu", seed=0)
    f = SB3PolicyObjective(model, env)
    assert f.shapes == [(1, 2), (1,)]
    res = minimize(lambda w: -f(np.array([[w[0], w[1], 0.0]]))[0], x0=[-1.0, -1.0], method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 2000})
    center = np.array([res.x[0], res.x[1], 0.0])
    plane = random_plane(center, seed=0, normalization="filter", shapes=f.shapes)
    ls = evaluate(f, plane, extent=0.05, resolution=5)
    assert ls.best_index == ls.center_index
    assert ls.best_offset == (0.0, 0.0)


def test_a_dqn_is_sliced_through_its_q_network_and_a_policy_without_one_is_refused():
    model = DQN("MlpPolicy", "CartPole-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
    f = SB3PolicyObjective(model, "CartPole-v1")
    assert f.batching_used == "vmap" and f.dim == (4 * 8 + 8) + (8 * 2 + 2)  # q_net only, not q_net_target
    delattr(model.policy, "q_net")  # neither an actor nor a Q-network
    with pytest.raises(ValueError, match="has no actor"):
        SB3PolicyObjective(model, "CartPole-v1")


def test_action_space_the_actor_cannot_serve_is_refused():
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
    with pytest.raises(ValueError, match="action space"):
        SB3PolicyObjective(model, "MountainCarContinuous-v0")  # Box(-1, 1) where the actor serves Box(-2, 2)
    with pytest.raises(ValueError, match="action space"):
        SB3PolicyObjective(model, "CartPole-v1")


class _Unseeded(gym.Env):
    """Ignores the reset seed: every reset starts somewhere else."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    action_space = gym.spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        self._x = np.random.default_rng().standard_normal(3).astype(np.float32)
        return self._x, {}

    def step(self, action):
        return self._x, float(self._x[0]), False, False, {}


def test_nondeterministic_eval_env_is_refused_naming_the_wrapper():
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
    with pytest.raises(ValueError, match="DeterministicReset"):
        SB3PolicyObjective(model, _Unseeded, max_steps=10)
    wrapped = SB3PolicyObjective(model, lambda: DeterministicReset(gym.make("Pendulum-v1"), seed=3), n_episodes=4)
    assert wrapped.effective_episodes == 1


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(n_episodes=0), "n_episodes"), (dict(seed=-1), "seed"), (dict(max_steps=0), "max_steps"),
    (dict(env_kwargs={"g": 9.8}, eval_env=lambda: gym.make("Pendulum-v1")), "env_kwargs"),
])
def test_bad_arguments(kwargs, match):
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
    eval_env = kwargs.pop("eval_env", "Pendulum-v1")
    with pytest.raises(ValueError, match=match):
        SB3PolicyObjective(model, eval_env, **kwargs)


def test_td3_stochastic_evaluation_is_refused():
    model = TD3("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
    with pytest.raises(ValueError, match="deterministic=False"):
        SB3PolicyObjective(model, "Pendulum-v1", deterministic=False)
