"""skrl (the ``skrl`` extra): a trained skrl PPO agent's policy sliced through the generic torch path.

- :class:`SkrlPolicy` gives skrl's own deterministic action: on every observation its forward pass equals the
  agent's policy ``act(...)`` ``mean_actions`` behind the agent's observation preprocessor;
- a slice's center value equals an episode rolled out by hand with that action, and every grid point equals
  the same hand rollout of the policy with the plane's parameters loaded into it;
- a :class:`~landscape_gym.callbacks.LandscapeLogger` follows skrl's ``StepTrainer`` loop, slicing the live
  policy at the start, on the cadence and at the end;
- a categorical policy is sliced by its greedy action (``output="q_values"``), and what is not an skrl policy is
  refused by name.
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

pytest.importorskip("skrl")  # the `skrl` extra (installed by the Makefile and CI)

from skrl.agents.torch.ppo import PPO, PPO_CFG  # noqa: E402
from skrl.envs.wrappers.torch import wrap_env  # noqa: E402
from skrl.memories.torch import RandomMemory  # noqa: E402
from skrl.models.torch import CategoricalMixin, DeterministicMixin, GaussianMixin, Model  # noqa: E402
from skrl.resources.preprocessors.torch import RunningStandardScaler  # noqa: E402
from skrl.trainers.torch import StepTrainer  # noqa: E402

from landscape_gym.callbacks import LandscapeLogger  # noqa: E402
from landscape_gym.callbacks.skrl import SkrlPolicy  # noqa: E402
from landscape_gym.grid.planes import random_plane  # noqa: E402
from landscape_gym.objectives.torch_policy import TorchPolicyObjective  # noqa: E402

HORIZON = 30


class Policy(GaussianMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        GaussianMixin.__init__(self, clip_actions=True)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 16), nn.Tanh(), nn.Linear(16, self.num_actions))
        self.log_std_parameter = nn.Parameter(torch.zeros(self.num_actions))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {"log_std": self.log_std_parameter}


class Value(DeterministicMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        DeterministicMixin.__init__(self)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 16), nn.Tanh(), nn.Linear(16, 1))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {}


def make_eval_env() -> gym.Env:
    return gym.make("Pendulum-v1", max_episode_steps=HORIZON)


def ppo_agent(seed: int = 0, preprocess: bool = True) -> tuple[PPO, object]:
    torch.manual_seed(seed)
    env = wrap_env(gym.make("Pendulum-v1"))
    models = {"policy": Policy(env.observation_space, env.action_space, env.device),
              "value": Value(env.observation_space, env.action_space, env.device)}
    cfg = PPO_CFG(rollouts=128, learning_epochs=2, mini_batches=2)
    if preprocess:
        cfg.observation_preprocessor = RunningStandardScaler
        cfg.observation_preprocessor_kwargs = {"size": env.observation_space, "device": env.device}
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    agent = PPO(models=models, memory=RandomMemory(memory_size=128, num_envs=env.num_envs, device=env.device),
                observation_space=env.observation_space, action_space=env.action_space, device=env.device, cfg=cfg)
    return agent, env


def hand_rollout(policy: SkrlPolicy, steps: int = HORIZON, seed: int = 0) -> float:
    """The return of one episode of ``make_eval_env`` acting on ``policy``'s output, clipped to the bounds."""
    env = make_eval_env()
    obs, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(steps):
        with torch.no_grad():
            action = policy(torch.as_tensor(obs, dtype=torch.float32)[None])[0].numpy().astype(np.float64)
        obs, reward, terminated, truncated, _ = env.step(np.clip(action, env.action_space.low, env.action_space.high))
        total += float(reward)
        if terminated or truncated:
            break
    return total


def with_parameters(policy: SkrlPolicy, names: list[str], shapes: list[tuple[int, ...]], x: np.ndarray) -> SkrlPolicy:
    """A copy of ``policy`` with the named parameters set from the flat vector ``x`` (in that order)."""
    moved = copy.deepcopy(policy)
    by_name, offset = dict(moved.named_parameters()), 0
    with torch.no_grad():
        for name, shape in zip(names, shapes, strict=True):
            n = int(np.prod(shape))
            by_name[name].copy_(torch.as_tensor(x[offset:offset + n].reshape(shape)))
            offset += n
    assert offset == x.size
    return moved


def _train(agent, env, timesteps: int, logger: LandscapeLogger | None = None, policy: SkrlPolicy | None = None):
    trainer = StepTrainer(env=env, agents=agent, cfg={"timesteps": timesteps, "disable_progressbar": True,
                                                       "close_environment_at_exit": False})
    for t in range(timesteps):
        trainer.train(timestep=t)
        if logger is not None:
            logger.step(t + 1, policy)


@pytest.mark.slow
def test_a_trained_skrl_agent_is_sliced_at_its_own_deterministic_action():
    agent, env = ppo_agent()
    _train(agent, env, 256)  # two PPO updates: the preprocessor has statistics, the policy has moved
    policy = SkrlPolicy(agent)
    assert policy.output == "action" and "model.log_std_parameter" not in policy.params
    obs = torch.randn(7, 3)
    with torch.no_grad():
        inputs = {"observations": agent.checkpoint_modules["observation_preprocessor"](obs), "states": None}
        _, outputs = agent.models["policy"].act(inputs, role="policy")
        np.testing.assert_array_equal(policy(obs).numpy(), outputs["mean_actions"].numpy())

    f = TorchPolicyObjective(policy, make_eval_env, output=policy.output, params=policy.params, max_steps=HORIZON)
    assert f.batching_used == "vmap"  # a module of another library: the generic path
    plane = random_plane(f.center, seed=3)
    X = np.concatenate([f.center[None], plane.points(np.array([-0.5, 0.5]), np.array([0.25])).reshape(-1, f.dim)])
    values = f(X)
    assert values[0] == pytest.approx(hand_rollout(policy), rel=1e-5)
    for x, value in zip(X[1:], values[1:], strict=True):  # the same hand rollout with the point loaded
        assert value == pytest.approx(hand_rollout(with_parameters(policy, f.names, f.shapes, x)), rel=1e-5)
    env.close()


@pytest.mark.slow
def test_a_landscape_logger_follows_an_skrl_step_trainer(tmp_path):
    agent, env = ppo_agent(preprocess=False)
    policy = SkrlPolicy(agent)
    with LandscapeLogger(make_eval_env, log_dir=tmp_path, every_timesteps=128, total_timesteps=256,
                         output=policy.output, params=policy.params, resolution=3, algorithm="skrl PPO") as logger:
        _train(agent, env, 256, logger, policy)
    assert [p.name for p in logger.snapshots] == ["step-000000001", "step-000000128", "step-000000256"]
    centers = [np.load(p / "actor_parameters.npy") for p in logger.snapshots]
    assert not np.array_equal(centers[0], centers[-1])  # the live policy, as skrl trained it
    final = TorchPolicyObjective(policy, make_eval_env, output="action", params=policy.params, max_steps=HORIZON)
    np.testing.assert_array_equal(final.center, centers[-1])
    env.close()


class Discrete(CategoricalMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        CategoricalMixin.__init__(self)
        self.net = nn.Linear(self.num_observations, self.num_actions)

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {}


def test_a_categorical_policy_is_sliced_by_its_greedy_action():
    env = gym.make("CartPole-v1")
    model = Discrete(env.observation_space, env.action_space, "cpu")
    policy = SkrlPolicy(model)
    assert policy.output == "q_values" and policy.params == ["model.net.weight", "model.net.bias"]
    f = TorchPolicyObjective(policy, "CartPole-v1", output=policy.output, max_steps=50)
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done and total < 50:  # the greedy action of the logits, by hand
        with torch.no_grad():
            action = int(model.net(torch.as_tensor(obs, dtype=torch.float32)).argmax())
        obs, reward, terminated, truncated, _ = env.step(action)
        total, done = total + float(reward), terminated or truncated
    assert f(f.center[None])[0] == total


def test_what_is_not_an_skrl_policy_is_refused():
    with pytest.raises(ValueError, match="`agent` should be an skrl agent with a 'policy' model or an skrl Model"):
        SkrlPolicy(nn.Linear(3, 1))
