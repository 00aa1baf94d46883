import gymnasium as gym
import mujoco
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from landscape_gym.wrappers import (
    AliveBonus,
    ContactTermination,
    DeterministicReset,
    EarlyTermination,
    HealthyRangeTermination,
    ObservationBoundsTermination,
)
from landscape_gym.wrappers._utils import resolve_callable

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


def run(env, action, n=1000):
    flags = []
    for _ in range(n):
        obs, _, terminated, truncated, info = env.step(action)
        flags.append((terminated, truncated, info.get("early_termination")))
        if terminated or truncated:
            break
    return flags


@pytest.mark.parametrize(
    "make",
    [
        lambda e: ObservationBoundsTermination(e, indices=[0], low=-2.0, high=2.0),
        lambda e: EarlyTermination(e, predicate=lambda obs, info, u: abs(u.state[0]) > 2.0),
    ],
)
def test_pendulum_terminates_at_first_step_beyond_bound(make, simulate):
    states = simulate(1.0, [0.0] * 200)
    k = next(t for t, (a, _) in enumerate(states) if abs(a) > 2.0)
    assert abs(states[k - 1][0]) <= 2.0 < abs(states[k][0])
    env = make(gym.make(PENDULUM_ID, initial_angle=1.0, max_episode_steps=200))
    env.reset(seed=0)
    flags = run(env, np.array([0.0]))
    assert len(flags) == k + 1
    assert flags[:-1] == [(False, False, False)] * k and flags[-1] == (True, False, True)


def test_bounds_are_strict_and_inner_termination_and_truncation_pass_through(scripted):
    obs = [[0.0], [2.0], [-2.0], [2.0000001], [0.0]]
    env = ObservationBoundsTermination(scripted(obs, [0.0] * 4), low=-2.0, high=2.0)
    env.reset()
    assert [env.step(np.zeros(1))[2] for _ in range(4)] == [False, False, True, False]  # fires only where > 2
    inner = ObservationBoundsTermination(
        scripted([[0.0]] * 4, [0.0] * 3, terminated=[False, True, False], truncated=[True, False, True]), high=1.0
    )
    inner.reset()
    assert [inner.step(np.zeros(1))[2:4] for _ in range(3)] == [(False, True), (True, False), (False, True)]


def test_pendulum_truncation_kept():
    env = ObservationBoundsTermination(gym.make(PENDULUM_ID, initial_angle=0.0, max_episode_steps=10), low=-2, high=2)
    env.reset()
    flags = run(env, np.array([0.0]))
    assert len(flags) == 10 and flags[-1] == (False, True, False)


@pytest.mark.parametrize(
    "env_id, ranges",
    [
        ("Hopper-v5", {"rootz": (0.7, np.inf), "rooty": (-0.2, 0.2)}),
        ("HalfCheetah-v5", {2: (-0.3, 0.3)}),
    ],
)
def test_healthy_ranges_fire_at_first_unhealthy_step(env_id, ranges):
    kwargs = {"terminate_when_unhealthy": False} if env_id == "Hopper-v5" else {}
    env = DeterministicReset(HealthyRangeTermination(gym.make(env_id, **kwargs), qpos_ranges=ranges))
    env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (1000, env.action_space.shape[0]))
    # the reference: replay the same actions on a plain env and test the ranges on qpos by hand
    ref = gym.make(env_id, **kwargs)
    ref.reset(seed=0)
    model = ref.unwrapped.model
    index = {
        (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or j): model.jnt_qposadr[j] for j in range(model.njnt)
    }
    expected = None
    for t in range(1000):
        ref.step(actions[t])
        q = ref.unwrapped.data.qpos
        if any(not lo < q[index.get(key, key)] < hi for key, (lo, hi) in ranges.items()):
            expected = t
            break
    assert expected is not None and expected > 0
    flags = []
    for t in range(1000):
        _, _, terminated, truncated, _ = env.step(actions[t])
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    assert len(flags) == expected + 1 and flags[-1][0] and not any(f[0] for f in flags[:-1])


def test_healthy_matches_hoppers_own_termination():
    own = gym.make("Hopper-v5")
    ours = HealthyRangeTermination(gym.make("Hopper-v5", terminate_when_unhealthy=False), use_env_is_healthy=True)
    own.reset(seed=1)
    ours.reset(seed=1)
    a, b = run(own, np.array([1.0, -1.0, 0.5])), run(ours, np.array([1.0, -1.0, 0.5]))
    assert len(a) == len(b) and a[-1][0] and b[-1][0]


@pytest.mark.parametrize("env_id, feet", [("Hopper-v5", ("foot",)), ("HalfCheetah-v5", ("bfoot", "ffoot"))])
def test_contact_fires_at_first_non_foot_ground_contact(env_id, feet):
    kwargs = {"terminate_when_unhealthy": False} if env_id == "Hopper-v5" else {}
    env = ContactTermination(gym.make(env_id, **kwargs))
    assert env.allowed_bodies == feet
    env.reset(seed=0)
    ref = gym.make(env_id, **kwargs)
    ref.reset(seed=0)
    m, d = ref.unwrapped.model, ref.unwrapped.data
    action = -np.ones(env.action_space.shape)
    expected = None
    for t in range(1000):
        ref.step(action)
        for i in range(d.ncon):
            names = {m.body(m.geom_bodyid[d.contact[i].geom1]).name, m.body(m.geom_bodyid[d.contact[i].geom2]).name}
            if "world" in names and not names <= {"world", *feet}:
                expected = t
                break
        if expected is not None:
            break
    assert expected is not None, "the reference rollout never touched the ground with a non-foot body"
    flags = run(env, action)
    assert len(flags) == expected + 1 and flags[-1][0] and not any(f[0] for f in flags[:-1])


@pytest.mark.parametrize(
    "cls, kwargs",
    [
        (HealthyRangeTermination, {"qpos_ranges": {0: (-1, 1)}}),
        (ContactTermination, {}),
    ],
)
def test_mujoco_forms_refuse_non_mujoco_env(cls, kwargs):
    with pytest.raises(TypeError, match=rf"`{cls.__name__}` needs a MuJoCo env .*InvertedPendulumEnv"):
        cls(gym.make(PENDULUM_ID), **kwargs)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda e: ObservationBoundsTermination(e, low=1.0, high=-1.0), "`low` should be <= `high`"),
        (lambda e: ObservationBoundsTermination(e, indices=[5]), "`indices` should be non-empty indices"),
        (lambda e: ObservationBoundsTermination(e, indices=[0], low=[0, 1]), "one value per index"),
        (lambda e: ObservationBoundsTermination(e, high=float("nan")), "not NaN"),
        (lambda e: EarlyTermination(e), "`predicate` should be a callable"),
        (lambda e: EarlyTermination(e, predicate="no_such_module:f"), "could not be imported"),
        (lambda e: EarlyTermination(e, predicate=3), "should be a callable or a 'module:attribute' string"),
    ],
)
def test_invalid_arguments(make, match):
    with pytest.raises(ValueError, match=match):
        make(gym.make(PENDULUM_ID))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({}, "nothing would be checked"),
        ({"qpos_ranges": {"no_joint": (0, 1)}}, "Unknown joint 'no_joint'.*rootz"),
        ({"qpos_ranges": {"rootz": (1, 0)}}, "lo < hi"),
        ({"qvel_ranges": {99: (0, 1)}}, "out of range"),
    ],
)
def test_invalid_healthy_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HealthyRangeTermination(gym.make("Hopper-v5"), **kwargs)


def test_invalid_contact_arguments():
    with pytest.raises(ValueError, match="should name bodies of the model"):
        ContactTermination(gym.make("Hopper-v5"), allowed_bodies=["paw"])


def test_refuses_alive_bonus_inside():
    with pytest.raises(ValueError, match="Apply AliveBonus after"):
        ObservationBoundsTermination(AliveBonus(gym.make(PENDULUM_ID)), high=2.0)


def test_dotted_path_predicate_resolves():
    assert resolve_callable("math:isfinite", "predicate")(1.0)


def test_spec_round_trip_and_vector_envs():
    env = ObservationBoundsTermination(gym.make(PENDULUM_ID, initial_angle=1.0), indices=[0], low=-2.0, high=2.0)
    rebuilt = gym.make(env.spec)
    assert isinstance(rebuilt, ObservationBoundsTermination)
    rebuilt.reset(seed=0)
    env.reset(seed=0)
    assert run(env, np.array([0.0])) == run(rebuilt, np.array([0.0]))

    hop = ContactTermination(gym.make("Hopper-v5", terminate_when_unhealthy=False))
    assert isinstance(gym.make(hop.spec), ContactTermination)

    venv = make_vec_env(
        PENDULUM_ID,
        n_envs=2,
        env_kwargs={"initial_angle": 1.0},
        wrapper_class=ObservationBoundsTermination,
        wrapper_kwargs={"indices": [0], "low": -2.0, "high": 2.0},
    )
    venv.reset()
    dones = [venv.step(np.zeros((2, 1)))[2] for _ in range(48)]
    assert not np.any(dones[:-1]) and np.all(dones[-1])

    sync = gym.vector.SyncVectorEnv(
        [lambda: ObservationBoundsTermination(gym.make(PENDULUM_ID, initial_angle=1.0), indices=[0], low=-2, high=2)]
        * 2
    )
    sync.reset(seed=0)
    terms = [sync.step(np.zeros((2, 1)))[2] for _ in range(48)]
    assert not np.any(terms[:-1]) and np.all(terms[-1])
