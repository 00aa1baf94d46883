"""The MuJoCo engines return what the generic EnvPool engine returns, to 1e-9, on the same sequences."""

import logging

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from landscape_gym.engines import MujocoOpenLoop, OpenLoop, fast_path_support
from landscape_gym.envs.factory import make_env
from landscape_gym.objectives.trajectory import TrajectoryObjective
from landscape_gym.wrappers import AliveBonus, DeterministicReset


def _pair(env, threads=None, **kw):
    fast = TrajectoryObjective(env, engine="mujoco", threads=threads, **kw)
    generic = TrajectoryObjective(env, engine="generic", **kw)
    return fast, generic


def _sequences(dim, k=12, seed=0):
    rng = np.random.default_rng(seed)
    # Small actions survive longer (Hopper/Walker2d terminate on falling); large ones also leave the ctrl range.
    scales = np.r_[0.0, np.linspace(0.02, 1.5, k - 1)][:, None]
    return rng.normal(size=(k, dim)) * scales


@pytest.mark.parametrize("env_id", ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"])
@pytest.mark.parametrize("threads", [1, 2])
def test_fast_equals_generic(env_id, threads):
    fast, generic = _pair(env_id, threads=threads, horizon_s=1.0, control_hz=20)
    assert fast.engine == "mujoco"
    X = _sequences(fast.dim)
    a, b = fast(X), generic(X)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.last_result.lengths, generic.last_result.lengths)
    np.testing.assert_array_equal(fast.last_result.terminated, generic.last_result.terminated)
    assert fast.simulated_steps == generic.simulated_steps
    if env_id != "HalfCheetah-v5":
        assert fast.last_result.terminated.any()  # the termination logic is exercised
        assert not fast.last_result.terminated.all()


@pytest.mark.parametrize("env_kwargs", [
    {"terminate_when_unhealthy": False},
    {"ctrl_cost_weight": 0.5, "forward_reward_weight": 2.0, "healthy_reward": 0.3},
    {"healthy_z_range": (0.9, 2.0), "healthy_angle_range": (-0.5, 0.5)},
])
def test_fast_equals_generic_with_env_arguments(env_kwargs):
    fast, generic = _pair("Hopper-v5", horizon_steps=15, control_hz=20, env_kwargs=env_kwargs)
    X = _sequences(fast.dim, seed=1)
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.last_result.lengths, generic.last_result.lengths)


def test_fast_equals_generic_spline_clipped_and_time_limited():
    # A user factory whose TimeLimit (8 steps) is shorter than the horizon (12): both truncate at 8.
    def factory():
        return make_env("Walker2d-v5", control_hz=20, max_episode_steps=8)

    fast, generic = _pair(factory, horizon_steps=12, parameterization="spline", n_knots=4, clip_actions=True)
    X = _sequences(fast.dim, seed=2) * 2
    np.testing.assert_allclose(fast(X), generic(X), rtol=0, atol=1e-9)
    assert fast.last_result.lengths.max() <= 8
    np.testing.assert_array_equal(fast.last_result.lengths, generic.last_result.lengths)


def test_auto_selects_fast_path_and_humanoid_takes_generic_with_reason(caplog):
    assert TrajectoryObjective("Hopper-v5", horizon_steps=3, control_hz=20).engine == "mujoco"
    with caplog.at_level(logging.INFO, logger="landscape_gym.engines"):
        f = TrajectoryObjective("Humanoid-v5", horizon_steps=3, control_hz=20)
    assert f.engine == "generic"
    assert "cfrc_ext" in f.engine_reason and "cfrc_ext" in caplog.text
    assert f.metadata()["engine"] == "generic" and "cfrc_ext" in f.metadata()["engine_reason"]


def test_reward_changing_wrappers_take_generic_path():
    env = AliveBonus(make_env("Hopper-v5", control_hz=20), bonus=1.0)
    ok, reason = fast_path_support(env)
    assert not ok and "AliveBonus" in reason
    ok, _ = fast_path_support(DeterministicReset(gym.make("Hopper-v5")))
    assert ok


def test_hand_computed_halfcheetah_step():
    # One control step by hand: ctrl held for frame_skip physics steps, reward = Δx / dt − 0.1 Σ a².
    env = make_env("HalfCheetah-v5", control_hz=20)
    u = env.unwrapped
    env.reset()
    model, data = u.model, mujoco.MjData(u.model)
    data.qpos[:], data.qvel[:] = u.data.qpos, u.data.qvel
    mujoco.mj_forward(model, data)
    a = np.array([0.5, -0.2, 0.1, 0.3, -0.4, 0.2], dtype=np.float32)
    x0 = data.qpos[0]
    data.ctrl[:] = a
    for _ in range(5):
        mujoco.mj_step(model, data)
    expected = (data.qpos[0] - x0) / (5 * 0.01) - 0.1 * float(np.sum(a.astype(np.float64) ** 2))
    fast = MujocoOpenLoop(lambda: make_env("HalfCheetah-v5", control_hz=20), threads=1)
    res = fast.rollout(1, OpenLoop(a.astype(np.float64)[None, None, :]), max_steps=1)
    assert res.returns[0] == pytest.approx(expected, abs=1e-6)  # float32 control cost as the env computes it
    fast.close()


def test_open_loop_engine_shape_and_controller_errors():
    fast = MujocoOpenLoop(lambda: make_env("Hopper-v5", control_hz=20), threads=1)
    with pytest.raises(ValueError, match=r"`actions` should have shape \(K=2, H>=4, 3\)"):
        fast.rollout(2, OpenLoop(np.zeros((2, 3, 3))), max_steps=4)
    with pytest.raises(ValueError, match=r"`actions` should have shape \(K=2, H>=4, 3\)"):
        fast.rollout(2, OpenLoop(np.zeros((2, 4, 2))), max_steps=4)
    with pytest.raises(TypeError, match="OpenLoop controller"):
        fast.rollout(2, lambda obs, t: np.zeros((2, 3)), max_steps=4)
    fast.close()
    with pytest.raises(ValueError, match="does not support"):
        MujocoOpenLoop(lambda: gym.make("landscape_gym/InvertedPendulum-v0"))


@pytest.mark.slow
def test_benchmark_script_smoke():
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "scripts/bench_trajectory.py", "--k", "4", "--horizon", "3", "--repeats",
                          "1", "--threads", "2"], check=True, capture_output=True, text=True)
    assert "mj_step loop, 2 threads" in res.stdout and "target fast" in res.stdout
