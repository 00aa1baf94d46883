"""The fingerprint of a chunk store is ``objective.metadata()``: it must tell apart every setting the values depend on.

Each row of :data:`DIFFERENT` builds two objectives that differ in one setting (env ``gym.make`` arguments, physics
parameters, PD gains, spline knots, clipping, seeds, episodes, wrapper arguments, ...): their metadata must differ,
and two objectives built alike must have equal metadata (no object ids or clocks in it). That metadata does not
change while an objective runs is part of the contract test (``tests/test_objective_contract.py``).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable

import numpy as np
import pytest

from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic, Rastrigin

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


def _pendulum_ppo() -> object:
    import torch
    from stable_baselines3 import PPO

    torch.manual_seed(0)
    return PPO("MlpPolicy", PENDULUM_ID, policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu",
               seed=0)


def _ppo_objective(**kwargs) -> Objective:
    from landscape_gym.objectives.policy import SB3PolicyObjective

    return SB3PolicyObjective(_pendulum_ppo(), PENDULUM_ID, **{"max_steps": 5, "check_determinism": False, **kwargs})


def _trajectory(**kwargs) -> Objective:
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    return TrajectoryObjective(kwargs.pop("make_env", PENDULUM_ID), **{"horizon_steps": 4, **kwargs})


def _pendulum(cls_name: str, **kwargs) -> Objective:
    from landscape_gym.objectives import pendulum

    return getattr(pendulum, cls_name)(**kwargs)


def _stack(bonus: float) -> object:
    from landscape_gym.envs.factory import EnvFactory, WrapperSpec, deterministic_reset

    return EnvFactory(PENDULUM_ID, wrappers=(deterministic_reset(0),
                                             WrapperSpec("landscape_gym.wrappers:AliveBonus", {"bonus": bonus})))


def _pendulum_env(initial_angle: float) -> object:
    """A user env factory (used through functools.partial below)."""
    import gymnasium as gym

    from landscape_gym.wrappers import DeterministicReset

    return DeterministicReset(gym.make(PENDULUM_ID, initial_angle=initial_angle))


def _params(**changes) -> object:
    from landscape_gym.envs.pendulum import PendulumParams

    return PendulumParams(**changes)


# (what differs, build one, build the other): the two differ in that one setting and nothing else.
DIFFERENT: list[tuple[str, Callable[[], Objective], Callable[[], Objective]]] = [
    ("quadratic k", lambda: IllConditionedQuadratic(4, k=1), lambda: IllConditionedQuadratic(4, k=2)),
    ("quadratic eps", lambda: IllConditionedQuadratic(4, eps=0.1), lambda: IllConditionedQuadratic(4, eps=0.2)),
    ("bimodal center_on", lambda: Bimodal(2), lambda: Bimodal(2, center_on="origin")),
    ("rastrigin dim", lambda: Rastrigin(2), lambda: Rastrigin(3)),
    ("pendulum params", lambda: _pendulum("PendulumTrajectory", horizon=6),
     lambda: _pendulum("PendulumTrajectory", horizon=6, params=_params(length=0.3))),
    ("pendulum PD gain", lambda: _pendulum("PendulumTrajectory", horizon=6, action_mode="target_angle"),
     lambda: _pendulum("PendulumTrajectory", horizon=6, action_mode="target_angle", params=_params(kp=2.0))),
    ("pendulum knots", lambda: _pendulum("PendulumTrajectory", horizon=6, n_knots=3),
     lambda: _pendulum("PendulumTrajectory", horizon=6, n_knots=4)),
    ("pendulum w", lambda: _pendulum("PendulumTrajectory", horizon=6),
     lambda: _pendulum("PendulumTrajectory", horizon=6, w=0.5)),
    ("pendulum termination", lambda: _pendulum("PendulumTrajectory", horizon=6, termination=2.0),
     lambda: _pendulum("PendulumTrajectory", horizon=6, termination=1.0)),
    ("pendulum action_cost_on", lambda: _pendulum("PendulumTrajectory", horizon=6, action_mode="target_angle"),
     lambda: _pendulum("PendulumTrajectory", horizon=6, action_mode="target_angle", action_cost_on="action")),
    ("policy angles", lambda: _pendulum("PendulumPolicy", horizon=6, initial_angles=[0.1]),
     lambda: _pendulum("PendulumPolicy", horizon=6, initial_angles=[0.2])),
    ("policy params", lambda: _pendulum("PendulumPolicy", horizon=6),
     lambda: _pendulum("PendulumPolicy", horizon=6, params=_params(gravity=1.0))),
    ("trajectory env_kwargs", lambda: _trajectory(), lambda: _trajectory(env_kwargs={"initial_angle": 0.3})),
    ("trajectory seed", lambda: _trajectory(), lambda: _trajectory(seed=1)),
    ("trajectory clipping", lambda: _trajectory(), lambda: _trajectory(clip_actions=True)),
    ("trajectory horizon", lambda: _trajectory(), lambda: _trajectory(horizon_steps=5)),
    ("trajectory knots", lambda: _trajectory(parameterization="spline", n_knots=2),
     lambda: _trajectory(parameterization="spline", n_knots=3)),
    ("trajectory wrapper arguments", lambda: _trajectory(make_env=_stack(1.0)),
     lambda: _trajectory(make_env=_stack(2.0))),
    ("trajectory partial arguments", lambda: _trajectory(make_env=functools.partial(_pendulum_env, 0.1)),
     lambda: _trajectory(make_env=functools.partial(_pendulum_env, 0.2))),
    ("trajectory control rate", lambda: _trajectory(make_env="HalfCheetah-v5", control_hz=20, threads=1),
     lambda: _trajectory(make_env="HalfCheetah-v5", control_hz=10, threads=1)),
    ("trajectory PD gains", lambda: _trajectory(make_env="Hopper-v5", parameterization="pd", threads=1),
     lambda: _trajectory(make_env="Hopper-v5", parameterization="pd", pd_kwargs={"kp": 2.0}, threads=1)),
    ("sb3 episodes", lambda: _ppo_objective(), lambda: _ppo_objective(n_episodes=2)),
    ("sb3 max_steps", lambda: _ppo_objective(), lambda: _ppo_objective(max_steps=6)),
    ("sb3 seed", lambda: _ppo_objective(), lambda: _ppo_objective(seed=1)),
    ("sb3 stochastic", lambda: _ppo_objective(), lambda: _ppo_objective(deterministic=False)),
    ("sb3 noise seed", lambda: _ppo_objective(deterministic=False), lambda: _ppo_objective(deterministic=False,
                                                                                          noise_seed=5)),
    ("sb3 env_kwargs", lambda: _ppo_objective(), lambda: _ppo_objective(env_kwargs={"initial_angle": 0.2})),
]


@pytest.mark.parametrize(("what", "one", "other"), DIFFERENT, ids=[d[0] for d in DIFFERENT])
def test_metadata_tells_apart_every_setting_the_values_depend_on(what, one, other):
    a, again, b = one(), one(), other()
    try:
        text = [json.dumps(f.metadata(), sort_keys=True) for f in (a, again, b)]
        assert text[0] == text[1], f"two equal {what} objectives have different metadata"  # no ids, no clocks
        assert text[0] != text[2], f"objectives that differ in {what} have the same metadata"
    finally:
        for f in (a, again, b):
            getattr(f, "close", lambda: None)()


def test_sb3_metadata_follows_the_frozen_statistics_and_noise_scales():
    """Normalization statistics and (stochastic) noise scales: frozen at a snapshot, and in the metadata."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from landscape_gym.objectives.policy import SB3PolicyObjective

    venv = VecNormalize(DummyVecEnv([lambda: gym.make(PENDULUM_ID)]))
    model = PPO("MlpPolicy", venv, policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu", seed=0)
    f = SB3PolicyObjective(model, PENDULUM_ID, max_steps=8, deterministic=False, check_determinism=False)
    X = f.center + 0.1 * np.random.default_rng(0).standard_normal((3, f.dim))
    meta, values = f.metadata(), f(X)
    venv.obs_rms.mean = venv.obs_rms.mean + 1.0  # training goes on after the snapshot ...
    with torch.no_grad():
        model.policy.log_std += 0.5
    assert f.metadata() == meta and np.array_equal(f(X), values)  # ... the snapshot holds
    f.snapshot()
    after = f.metadata()
    assert after["obs_statistics"]["sha256"] != meta["obs_statistics"]["sha256"]
    assert after["action_noise"]["sha256"] != meta["action_noise"]["sha256"]
    assert not np.array_equal(f(X), values)
    f.close()
