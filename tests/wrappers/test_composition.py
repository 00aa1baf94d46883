"""Nested wrappers in every order: the valid orders agree with the hand-computed result, the others refuse."""

import importlib
import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

import landscape_gym.wrappers as W

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"

PENDULUM_STACK = {
    "D": lambda e: W.DeterministicReset(e, seed=0),
    "T": lambda e: W.ObservationBoundsTermination(e, indices=[0], low=-2.0, high=2.0),
    "E": lambda e: W.ExponentiatedReward(e, weights={"angle": 1.0, "torque": 0.5}),
    "B": lambda e: W.AliveBonus(e, bonus=0.2, termination_penalty=3.0),
}


def valid(order):
    """The documented rule: AliveBonus outside (after) every termination wrapper and ExponentiatedReward."""
    return all(order.index("B") > order.index(x) for x in ("T", "E") if x in order)


def episode(env, action, n=300):
    env.reset(seed=123)
    out = []
    for _ in range(n):
        _, r, terminated, truncated, _ = env.step(action)
        out.append((r, terminated, truncated))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("order", list(itertools.permutations("DTEB")), ids="".join)
def test_pendulum_stack_in_every_order(order, simulate):
    def build():
        env = gym.make(PENDULUM_ID, initial_angle=1.0, max_episode_steps=300)
        for name in order:
            env = PENDULUM_STACK[name](env)
        return env

    if not valid(order):
        with pytest.raises(ValueError, match="AliveBonus"):
            build()
        return
    states = simulate(1.0, [0.0] * 300)
    k = next(t for t, (a, _) in enumerate(states) if abs(a) > 2.0)
    expected = [
        (math.exp(-(a**2)) + 0.5 * math.exp(-0.0) + (0.2 if t < k else -3.0), t == k, False)
        for t, (a, _) in enumerate(states[: k + 1])
    ]
    got = episode(build(), np.array([0.0]))
    assert [g[1:] for g in got] == [e[1:] for e in expected]
    assert [g[0] for g in got] == pytest.approx([e[0] for e in expected], rel=1e-12)


HOPPER_STACK = {
    "P": lambda e: W.TargetStateActions(e, kp=2.0, kd=0.1, update="control_step", env_action="torque"),
    "D": lambda e: W.DeterministicReset(e, zero_reset_noise=True),
    "T": lambda e: W.HealthyRangeTermination(e, qpos_ranges={"rooty": (-0.2, 0.2)}),
    "E": lambda e: W.ExponentiatedReward(e, cost_terms="locomotion", mode="cost"),
    "B": lambda e: W.AliveBonus(e, bonus=1.0, termination_penalty=5.0),
}


def test_hopper_stack_in_every_order():
    target = np.array([-1.2, -0.4, 0.3])
    results = {}
    for order in itertools.permutations("PDTEB"):
        env = gym.make("Hopper-v5", terminate_when_unhealthy=False)
        if not valid(order):
            with pytest.raises(ValueError, match="AliveBonus"):
                for name in order:
                    env = HOPPER_STACK[name](env)
            continue
        for name in order:
            env = HOPPER_STACK[name](env)
        results["".join(order)] = episode(env, target, n=100)
    assert len(results) == 40  # 120 orders, B after T and E in a third of them
    reference = results["PDTEB"]
    assert all(r == reference for r in results.values())  # PD control_step + env_action="torque": order-free

    # the canonical order by hand: cost terms from info, bonus on non-terminal steps, penalty on the terminal one
    env = gym.make("Hopper-v5", terminate_when_unhealthy=False)
    for name in "PDTEB":
        env = HOPPER_STACK[name](env)
    env.reset()
    for r, terminated, _ in reference:
        _, _, _, _, info = env.step(target)
        pitch = env.unwrapped.data.qpos[2]
        assert terminated == (not -0.2 < pitch < 0.2)
        cost = (info["x_velocity"] - 1.0) ** 2 + float(np.sum(info["pd_torque"] ** 2))
        assert r == pytest.approx(-cost + (-5.0 if terminated else 1.0), rel=1e-12)
    assert reference[-1][1] and len(reference) < 100  # it did terminate, at the last step only


def test_exp_reward_inside_pd_substep_sees_the_first_substep_torque():
    def run(outer_pd):
        env = gym.make("Hopper-v5")
        pd = lambda e: W.TargetStateActions(e, kp=2.0, update="substep")  # noqa: E731
        exp = lambda e: W.ExponentiatedReward(e, cost_terms="locomotion", cost_kwargs={"terms": ["control"]})  # noqa: E731
        env = pd(exp(env)) if outer_pd else exp(pd(env))
        env.reset(seed=0)
        return env.step(np.array([-1.0, -1.0, 0.5]))

    _, r_outer, _, _, info = run(outer_pd=True)
    _, r_inner, *_ = run(outer_pd=False)
    tau = info["pd_torque_substeps"]
    assert r_outer == pytest.approx(math.exp(-np.sum(tau[0] ** 2)))  # the torque passed to the env's step
    assert r_inner == pytest.approx(math.exp(-np.mean(np.sum(tau**2, axis=1))))  # all applied substeps


def test_full_stack_spec_round_trip_sb3_and_vector_env():
    def build():
        env = gym.make(PENDULUM_ID, initial_angle=1.0)
        for name in "DTEB":
            env = PENDULUM_STACK[name](env)
        return env

    env = build()
    rebuilt = gym.make(env.spec)
    assert [w.name for w in rebuilt.spec.additional_wrappers] == [w.name for w in env.spec.additional_wrappers]
    assert episode(env, np.array([0.1])) == episode(rebuilt, np.array([0.1]))

    kwargs = {"weights": {"angle": 1.0, "torque": 0.5}}
    venv = make_vec_env(
        lambda: W.ExponentiatedReward(gym.make(PENDULUM_ID), **kwargs),
        n_envs=2,
        wrapper_class=W.AliveBonus,
        wrapper_kwargs={"bonus": 0.2},
    )
    venv.reset()
    assert venv.step(np.zeros((2, 1)))[1] == pytest.approx([1.7, 1.7])  # upright at rest: 1 + 0.5 + 0.2

    sync = gym.vector.SyncVectorEnv([build] * 2)
    sync.reset(seed=0)
    for _ in range(48):
        _, rewards, terminated, _, infos = sync.step(np.zeros((2, 1)))
    assert terminated.all() and infos["early_termination"].all()
    assert rewards == pytest.approx([np.exp(-infos["cost_terms"]["angle"][0]) + 0.5 - 3.0] * 2)


@pytest.mark.parametrize(
    "name, kwargs, env_id",
    [
        ("DeterministicReset", {"seed": 1, "zero_reset_noise": True}, "Hopper-v5"),
        ("ObservationBoundsTermination", {"indices": [0], "low": -2.0, "high": 2.0}, PENDULUM_ID),
        ("EarlyTermination", {"predicate": "math:isnan"}, PENDULUM_ID),
        ("HealthyRangeTermination", {"qpos_ranges": {"rootz": [0.7, float("inf")]}}, "Hopper-v5"),
        ("ContactTermination", {"allowed_bodies": ["foot"]}, "Hopper-v5"),
        ("AliveBonus", {"bonus": 1.0, "termination_penalty": 2.0}, PENDULUM_ID),
        ("ExponentiatedReward", {"cost_terms": "locomotion", "cost_kwargs": {"target_velocity": 1.0}}, "Hopper-v5"),
        ("TargetStateActions", {"kp": [1.0, 1.0, 0.5], "kd": 0.1, "update": "control_step"}, "Hopper-v5"),
    ],
)
def test_zoo_style_dotted_path_and_keyword_construction(name, kwargs, env_id):
    # rl-baselines3-zoo: `env_wrapper: [{landscape_gym.wrappers.<Name>: {kwargs}}]`, resolved by module + class
    module_name, class_name = f"landscape_gym.wrappers.{name}".rsplit(".", 1)
    cls = getattr(importlib.import_module(module_name), class_name)
    env = cls(env=gym.make(env_id), **kwargs)
    saved = env.spec.additional_wrappers[-1].kwargs
    assert all(saved[key] == value for key, value in kwargs.items())
    assert type(gym.make(env.spec)) is cls and name in W.__all__
