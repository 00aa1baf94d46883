"""Naming an eval env as data: a dotted path to a factory, a Gymnasium env spec (object, JSON, dict), a snapshot's
record. Each becomes an ``EnvFactory`` that makes the same env as the original (the same observations and rewards
for the same actions), and what cannot be rebuilt is refused, naming the argument.
"""

from __future__ import annotations

import functools
import json
import pickle

import gymnasium as gym
import numpy as np
import pytest

from landscape_gym.envs.factory import EnvFactory, as_env_factory, describe_env_factory
from landscape_gym.envs.specs import factory_from_spec, is_dotted_path
from landscape_gym.wrappers import AliveBonus, DeterministicReset, TargetStateActions


def rollout(env: gym.Env, n: int = 25) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(1)
    observations, rewards = [obs], []
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-0.5, 0.5, env.action_space.shape))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.asarray(observations), np.asarray(rewards)


@pytest.fixture()
def factory_module(tmp_path, monkeypatch):
    (tmp_path / "my_envs.py").write_text(
        "import gymnasium as gym\n"
        "from landscape_gym.wrappers import AliveBonus\n"
        "def make_eval_env():\n"
        "    return AliveBonus(gym.make('Pendulum-v1', max_episode_steps=30), bonus=0.5)\n"
        "NOT_CALLABLE = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_envs:make_eval_env"


def test_a_dotted_path_names_a_factory_as_plain_data(factory_module):
    make = as_env_factory(factory_module)
    assert isinstance(make, EnvFactory) and make.base == factory_module and make.env_id is None
    assert EnvFactory.from_dict(json.loads(json.dumps(make.to_dict()))) == make
    assert pickle.loads(pickle.dumps(make)) == make
    import my_envs

    ours, theirs = rollout(make()), rollout(my_envs.make_eval_env())
    np.testing.assert_array_equal(ours[0], theirs[0])
    np.testing.assert_array_equal(ours[1], theirs[1])
    # What a snapshot records for a user callable names it back.
    assert as_env_factory(describe_env_factory(my_envs.make_eval_env)) == make


@pytest.mark.parametrize("form", ["object", "json", "dict"])
def test_the_spec_of_a_wrapped_env_rebuilds_the_same_env(form):
    env = TargetStateActions(DeterministicReset(gym.make("Hopper-v5", frame_skip=25, max_episode_steps=40), seed=2),
                             kp=2.0, kd=0.1)
    env = AliveBonus(env, bonus=1.5, termination_penalty=3.0)
    spec = {"object": env.spec, "json": env.spec.to_json(), "dict": json.loads(env.spec.to_json())}[form]
    make = as_env_factory(spec)
    assert isinstance(make, EnvFactory) and make.env_id == "Hopper-v5" and make.max_episode_steps == 40
    assert [w.cls.rpartition(":")[2] for w in make.wrappers] == ["DeterministicReset", "TargetStateActions",
                                                                 "AliveBonus"]
    (obs_a, rew_a), (obs_b, rew_b) = rollout(make()), rollout(env)
    np.testing.assert_array_equal(obs_a, obs_b)  # the same physics, wrappers and arguments
    np.testing.assert_array_equal(rew_a, rew_b)
    assert EnvFactory.from_dict(json.loads(json.dumps(make.to_dict()))) == make


def test_gymnasiums_module_colon_id_form_stays_an_env_id():
    assert not is_dotted_path("gymnasium.envs:Pendulum-v1") and is_dotted_path("a.b:c.d")
    assert as_env_factory("Pendulum-v1") == EnvFactory("Pendulum-v1")
    assert as_env_factory("gymnasium.envs:Pendulum-v1").env_id == "gymnasium.envs:Pendulum-v1"


class Plain(gym.Wrapper):
    """A wrapper that does not record its arguments: its spec cannot rebuild it."""


@pytest.mark.parametrize("make_bad, error, fragment", [
    (lambda fm: "no_such_module_xyz:make_env", ValueError, "`eval_env` could not be imported"),
    (lambda fm: "my_envs:NOT_CALLABLE", ValueError, "not a callable"),
    (lambda fm: '{"id": "Pendulum-v1", ', ValueError, "looks like JSON but is not"),
    (lambda fm: {"id": "NoSuchEnv-v9", "entry_point": "x:y"}, ValueError, "is not registered"),
    (lambda fm: Plain(gym.make("Pendulum-v1")).spec, ValueError, "does not record its arguments"),
    (lambda fm: describe_env_factory(functools.partial(gym.make, "Pendulum-v1")), ValueError, "functools.partial"),
    (lambda fm: 42, TypeError, "`eval_env` should be"),
])
def test_what_cannot_be_rebuilt_is_refused_naming_the_argument(factory_module, make_bad, error, fragment):
    with pytest.raises(error, match=fragment):
        as_env_factory(make_bad(factory_module))


def test_env_kwargs_are_refused_with_anything_but_an_id(factory_module):
    with pytest.raises(ValueError, match="`env_kwargs` is only used with an env id"):
        as_env_factory(factory_module, env_kwargs={"g": 9.81})


def test_factory_from_spec_refuses_what_is_no_spec():
    with pytest.raises(TypeError, match="`eval_env` should be a gymnasium EnvSpec"):
        factory_from_spec(3.5)
