"""TrajectoryObjective on any env: control rate, horizon, parameterizations, counting, and clear errors."""

import pickle

import gymnasium as gym
import numpy as np
import pytest

import landscape_gym  # noqa: F401  (registers the pendulum)
from landscape_gym.envs.factory import frame_skip_for, make_env
from landscape_gym.objectives.pendulum import PendulumTrajectory
from landscape_gym.objectives.splines import catmull_rom_matrix
from landscape_gym.objectives.trajectory import TrajectoryObjective
from landscape_gym.wrappers import DeterministicReset, TargetStateActions

PENDULUM = "landscape_gym/InvertedPendulum-v0"
KNOTS = r"`n_knots` should be in \[2, horizon_steps=10\]"


def pendulum(**kw):
    return lambda: gym.make(PENDULUM, max_episode_steps=1000, **kw)


@pytest.mark.parametrize(("env_id", "timestep", "frame_skip"), [
    ("Hopper-v5", 0.002, 25), ("Walker2d-v5", 0.002, 25), ("HalfCheetah-v5", 0.01, 5), ("Humanoid-v5", 0.003, 17),
])
def test_frame_skip_at_20hz(env_id, timestep, frame_skip):
    env = make_env(env_id, control_hz=20)
    u = env.unwrapped
    assert u.model.opt.timestep == timestep
    assert u.frame_skip == frame_skip
    assert u.dt == pytest.approx(timestep * frame_skip)
    assert isinstance(env, DeterministicReset)


def test_frame_skip_errors():
    with pytest.raises(ValueError, match="`control_hz` should be a finite number > 0"):
        frame_skip_for(0.002, 0)
    with pytest.raises(ValueError, match="cannot be reached"):
        frame_skip_for(0.01, 300)  # at most 100 Hz with a 10 ms timestep


def test_matches_the_pendulum_objective_by_hand():
    # The env's reward is minus the per-step cost of eq 3, so the return is minus PendulumTrajectory's cost.
    f = TrajectoryObjective(pendulum(), horizon_steps=12)
    g = PendulumTrajectory(horizon=12)
    X = np.random.default_rng(0).normal(0, 0.3, (5, 12))
    np.testing.assert_allclose(f(X), -g(X), rtol=1e-12, atol=1e-12)
    assert f.sense == "max" and f.dim == 12 and f.engine == "generic"
    assert f.simulated_steps == 5 * 12
    f(X[:2])
    assert f.simulated_steps == 7 * 12  # cumulative
    assert "simulated_steps" not in f.metadata()  # a counter, not part of what defines the values


def test_spline_parameterization_expands_knots():
    f = TrajectoryObjective(pendulum(), horizon_steps=20, parameterization="spline", n_knots=5)
    raw = TrajectoryObjective(pendulum(), horizon_steps=20)
    assert f.dim == 5
    knots = np.random.default_rng(1).normal(0, 0.3, (3, 5))
    seqs = knots @ catmull_rom_matrix(5, 20).T
    np.testing.assert_allclose(f.actions(knots)[..., 0], seqs)
    np.testing.assert_allclose(f(knots), raw(seqs), rtol=1e-12)
    np.testing.assert_allclose(f.actions(knots)[:, [0, -1], 0], knots[:, [0, -1]])  # passes through end knots


def test_horizon_in_seconds_and_time_major_layout():
    f = TrajectoryObjective("Hopper-v5", horizon_s=1.0, control_hz=20, engine="generic")
    assert f.horizon_steps == 20 and f.dim == 60 and f.dt == pytest.approx(0.05)
    x = np.arange(60.0)[None]
    assert f.actions(x)[0, 1].tolist() == [3.0, 4.0, 5.0]  # x[t * action_dim + j]
    meta = f.metadata()
    assert meta["control_hz"] == pytest.approx(20.0) and meta["horizon_s"] == pytest.approx(1.0)


def test_pd_parameterization_equals_a_hand_rollout():
    f = TrajectoryObjective("Hopper-v5", horizon_steps=6, control_hz=20, parameterization="pd",
                            pd_kwargs={"kp": 2.0, "kd": 0.1})
    assert f.engine == "generic" and "TargetStateActions" in f.engine_reason
    X = np.random.default_rng(2).uniform(-0.3, 0.3, (2, 18))
    values = f(X)
    for x, value in zip(X, values, strict=True):
        env = TargetStateActions(make_env("Hopper-v5", control_hz=20), kp=2.0, kd=0.1)
        env.reset(seed=0)
        total = 0.0
        for t in range(6):
            _, r, term, trunc, _ = env.step(x[3 * t : 3 * t + 3].astype(np.float32))
            total += r
            if term or trunc:
                break
        assert value == pytest.approx(total, abs=1e-12)


def test_center_default_and_given():
    f = TrajectoryObjective(pendulum(), horizon_steps=4)
    assert np.array_equal(f.center, np.zeros(4))
    g = TrajectoryObjective(pendulum(), horizon_steps=4, center=np.ones(4))
    assert np.array_equal(g.center, np.ones(4))


def test_picklable_and_same_values():
    f = TrajectoryObjective("HalfCheetah-v5", horizon_steps=5, control_hz=20)
    X = np.random.default_rng(3).normal(size=(2, f.dim))
    a = f(X)
    g = pickle.loads(pickle.dumps(f))
    np.testing.assert_array_equal(g(X), a)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"horizon_steps": 0}, r"`horizon_steps` should be an int >= 1. Received 0"),
    ({"horizon_steps": -3}, r"`horizon_steps` should be an int >= 1"),
    ({"horizon_s": 0.0}, r"`horizon_s` should be a finite number > 0"),
    ({"horizon_s": -1.0}, r"`horizon_s` should be a finite number > 0"),
    ({}, "exactly one of `horizon_steps` and `horizon_s`"),
    ({"horizon_steps": 5, "horizon_s": 1.0}, "exactly one"),
    ({"horizon_steps": 10, "parameterization": "spline", "n_knots": 1}, KNOTS),
    ({"horizon_steps": 10, "parameterization": "spline", "n_knots": 11}, KNOTS),
    ({"horizon_steps": 10, "parameterization": "spline"}, "`n_knots` is required"),
    ({"horizon_steps": 10, "n_knots": 4}, "`n_knots` is used only with"),
    ({"horizon_steps": 10, "parameterization": "torques"}, "`parameterization` should be one of"),
    ({"horizon_steps": 10, "engine": "gpu"}, "`engine` should be one of"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrajectoryObjective(pendulum(), **kwargs)


def test_non_box_action_space_is_refused():
    with pytest.raises(TypeError, match=r"continuous \(Box\) action space.*Discrete"):
        TrajectoryObjective(lambda: gym.make("CartPole-v1"), horizon_steps=5)


def test_env_without_fixed_initial_state_is_refused():
    with pytest.raises(ValueError, match="no fixed initial state.*DeterministicReset"):
        TrajectoryObjective(lambda: gym.make("Hopper-v5"), horizon_steps=5)
    with pytest.raises(ValueError, match="no fixed initial state.*DeterministicReset"):
        TrajectoryObjective(pendulum(reset_noise_scale=0.1), horizon_steps=5)
    # Wrapped, the same env is accepted.
    f = TrajectoryObjective(lambda: DeterministicReset(gym.make("Hopper-v5")), horizon_steps=5)
    assert f.dim == 15


class _GlobalNoise(gym.Wrapper):
    """Adds numpy's global normal noise to every reward: randomness the reset seed does not fix."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        noise = np.random.normal()  # noqa: NPY002  (numpy's global generator, on purpose)
        return obs, reward + noise, terminated, truncated, info


def test_env_whose_step_draws_global_randomness_is_refused():
    noisy = lambda: _GlobalNoise(gym.make(PENDULUM, max_episode_steps=1000))  # noqa: E731
    with pytest.raises(ValueError, match=r"`make_env` is not deterministic.*step 1 differs.*np_random"):
        TrajectoryObjective(noisy, horizon_steps=5)
    # What the check prevents: unchecked, one X three times in a batch gives three returns.
    f = TrajectoryObjective(noisy, horizon_steps=5, check_determinism=False)
    values = f(np.zeros((3, 5)))
    assert len(set(values.tolist())) == 3


def test_horizon_shorter_than_one_step_is_refused():
    # At 10 Hz a step is 0.1 s: 0.04 s rounds to 0 steps (it used to become one step silently).
    with pytest.raises(ValueError, match=r"`horizon_s`=0.04 is less than one control step of 0.1 s"):
        TrajectoryObjective(pendulum(), horizon_s=0.04, control_hz=10)
    assert TrajectoryObjective(pendulum(), horizon_s=0.06, control_hz=10).horizon_steps == 1


def test_mujoco_engine_refused_where_unsupported():
    with pytest.raises(ValueError, match="`engine='mujoco'` is not available"):
        TrajectoryObjective(pendulum(), horizon_steps=5, engine="mujoco")


def test_control_hz_mismatch_with_a_callable():
    with pytest.raises(ValueError, match="does not match the env's control step"):
        TrajectoryObjective(lambda: make_env("Hopper-v5"), horizon_steps=5, control_hz=20)


def test_pd_wrapper_stack_of_an_env_id_and_of_a_user_factory():
    from landscape_gym.envs.factory import EnvFactory

    pd = {"kp": 2.0, "kd": 0.1}
    f = TrajectoryObjective("Hopper-v5", horizon_steps=4, control_hz=20, parameterization="pd", pd_kwargs=pd)
    assert isinstance(f.make_env, EnvFactory) and f.make_env.max_episode_steps == 4
    env = f.make_env()
    assert isinstance(env, DeterministicReset) and env.zero_reset_noise
    assert isinstance(env.env, TargetStateActions)  # PD innermost, then DeterministicReset
    # A user callable without a dotted path (a lambda) keeps working; the PD wrapper goes outermost on it.
    g = TrajectoryObjective(lambda: make_env("Hopper-v5", control_hz=20), horizon_steps=4, parameterization="pd",
                            pd_kwargs=pd)
    assert isinstance(g.make_env(), TargetStateActions)
    X = np.random.default_rng(6).uniform(-0.3, 0.3, (3, f.dim))
    np.testing.assert_array_equal(f(X), g(X))
    with pytest.raises(ValueError, match="used only with `env_id`"):  # they would be silently ignored
        EnvFactory(base=lambda: make_env("Hopper-v5"), control_hz=20)
