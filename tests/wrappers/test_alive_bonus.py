import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from landscape_gym.wrappers import AliveBonus, ObservationBoundsTermination

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


def test_bonus_on_non_terminal_steps_penalty_on_terminal(scripted):
    rewards = [0.5, -1.0, 2.0, 0.25]
    env = scripted([[0]] * 5, rewards, terminated=[False, False, False, True])
    env = AliveBonus(env, bonus=3.0, termination_penalty=10.0)
    env.reset(seed=0)
    got = [env.step(np.zeros(1))[1] for _ in range(4)]
    assert got == [3.5, 2.0, 5.0, 0.25 - 10.0]
    # sums to the inner return + bonus x (non-terminal steps) - penalty
    assert sum(got) == pytest.approx(sum(rewards) + 3.0 * 3 - 10.0)


def test_truncation_is_not_termination(scripted):
    env = AliveBonus(scripted([[0]] * 3, [1.0, 1.0], truncated=[False, True]), bonus=2.0, termination_penalty=7.0)
    env.reset()
    assert [env.step(np.zeros(1))[1] for _ in range(2)] == [3.0, 3.0]
    both = AliveBonus(
        scripted([[0]] * 2, [1.0], terminated=[True], truncated=[True]), bonus=2.0, termination_penalty=7.0
    )
    both.reset()
    assert both.step(np.zeros(1))[1] == -6.0


def test_pendulum_with_termination_sums_to_bonus_times_non_terminal_steps(simulate):
    # Falling pendulum (cost sense): reward_t = -(α_t² + τ_t²) with τ = 0, terminated when |α| > 2.
    states = simulate(1.0, [0.0] * 100)
    k = next(t for t, (a, _) in enumerate(states) if abs(a) > 2.0)  # 0-based terminal step
    inner = [-(a**2) for a, _ in states[: k + 1]]
    env = gym.make(PENDULUM_ID, initial_angle=1.0)
    env = AliveBonus(
        ObservationBoundsTermination(env, indices=[0], low=-2, high=2), bonus=5.0, termination_penalty=50.0
    )
    env.reset(seed=0)
    got = []
    while True:
        _, r, terminated, truncated, _ = env.step(np.array([0.0]))
        got.append(r)
        if terminated or truncated:
            break
    assert terminated and len(got) == k + 1
    assert sum(got) == pytest.approx(sum(inner) + 5.0 * k - 50.0, rel=1e-12)


def test_hopper_with_its_own_termination():
    base = gym.make("Hopper-v5")
    env = AliveBonus(gym.make("Hopper-v5"), bonus=2.0, termination_penalty=1.5)
    base.reset(seed=3)
    env.reset(seed=3)
    diffs, terminal = [], None
    for t in range(1000):
        _, r0, term0, trunc0, _ = base.step(np.ones(3))
        _, r1, term1, _, _ = env.step(np.ones(3))
        diffs.append(r1 - r0)
        if term0 or trunc0:
            terminal = t
            break
    assert term1 and terminal is not None
    assert diffs[:-1] == pytest.approx([2.0] * terminal) and diffs[-1] == pytest.approx(-1.5)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"bonus": float("inf")}, "`bonus` should be a finite number. Received inf"),
        ({"bonus": float("nan")}, "`bonus` should be a finite number"),
        ({"termination_penalty": -1.0}, r"`termination_penalty` should be a finite number >= 0. Received -1.0"),
    ],
)
def test_invalid_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AliveBonus(gym.make(PENDULUM_ID), **kwargs)


def test_spec_round_trip_and_vector_envs():
    env = AliveBonus(gym.make(PENDULUM_ID, initial_angle=0.5), bonus=1.5, termination_penalty=2.0)
    rebuilt = gym.make(env.spec)
    assert isinstance(rebuilt, AliveBonus) and (rebuilt.bonus, rebuilt.termination_penalty) == (1.5, 2.0)
    env.reset(seed=0)
    rebuilt.reset(seed=0)
    assert env.step(np.array([0.2]))[1] == rebuilt.step(np.array([0.2]))[1]

    venv = make_vec_env(
        PENDULUM_ID,
        n_envs=2,
        wrapper_class=AliveBonus,
        wrapper_kwargs={"bonus": 1.5},
        env_kwargs={"initial_angle": 0.5},
    )
    venv.reset()
    _, rewards, _, _ = venv.step(np.zeros((2, 1)))
    alpha = 0.5 + 0.1 * (0.1 * 0.5 * 0.2 * 0.981 * np.sin(0.5))  # eqs 1-2, one step from rest
    assert rewards == pytest.approx([1.5 - alpha**2] * 2)

    sync = gym.vector.SyncVectorEnv([lambda: AliveBonus(gym.make(PENDULUM_ID, initial_angle=0.5), bonus=1.5)] * 2)
    sync.reset(seed=0)
    _, rewards, *_ = sync.step(np.zeros((2, 1)))
    assert rewards == pytest.approx([1.5 - alpha**2] * 2)
