"""The pendulum: env vs batched simulator, batched vs scalar reference, closed-form Hessians."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import landscape_gym  # noqa: F401  (registers the env)
from landscape_gym.analysis import condition_number, hessian
from landscape_gym.envs import PENDULUM_ID
from landscape_gym.objectives.pendulum import PendulumPolicy, PendulumTrajectory
from landscape_gym.objectives.splines import catmull_rom_matrix

DT, L, G = 0.1, 0.2, 0.981


def reference_trajectory(actions, action_mode="torque", reward_mode="cost", w=1.0, termination=None, bonus=0.0,
                         penalty=0.0, alpha0=0.0, gain=None):
    """Plain-Python scalar loop written from eqs 1-5 of the paper, independent of the library."""
    a, om, total = alpha0, 0.0, 0.0
    n = len(actions) if gain is None else actions
    for t in range(n):
        u = actions[t] if gain is None else gain * a
        tau = (u - a - om) if action_mode == "target_angle" else u
        om = om + DT * (tau + 0.5 * L * G * math.sin(a))
        a = a + DT * om
        if reward_mode == "cost":
            total += a * a + w * tau * tau
        else:
            total += math.exp(-a * a) + w * math.exp(-tau * tau)
        if termination is not None:
            sign = 1.0 if reward_mode == "reward" else -1.0
            if abs(a) > termination:
                total -= sign * penalty
                break
            total += sign * bonus
    return total


@pytest.mark.parametrize("action_mode", ["torque", "target_angle"])
@pytest.mark.parametrize("reward_mode", ["cost", "reward"])
@pytest.mark.parametrize("termination,bonus,penalty", [(None, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 3.0, 5.0)])
def test_batched_trajectory_equals_scalar_loop(action_mode, reward_mode, termination, bonus, penalty):
    rng = np.random.default_rng(0)
    X = rng.normal(scale=1.5, size=(7, 30))
    f = PendulumTrajectory(30, action_mode, reward_mode, termination=termination, alive_bonus=bonus,
                           termination_penalty=penalty)
    got = f(X)
    want = [reference_trajectory(x, action_mode, reward_mode, 1.0, termination, bonus, penalty) for x in X]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_termination_actually_fires_in_reference_case():
    x = np.full(30, 3.0)
    assert reference_trajectory(x, termination=2.0) < reference_trajectory(x)


@pytest.mark.parametrize("reward_mode,termination", [("cost", None), ("reward", 2.0)])
def test_batched_policy_equals_scalar_loop(reward_mode, termination):
    angles = [-0.7, 0.2, 1.0]
    f = PendulumPolicy(50, initial_angles=angles, reward_mode=reward_mode, termination=termination)
    thetas = np.array([-0.5, -0.1, 0.0, 0.3])
    got = f(thetas[:, None])
    want = [np.mean([reference_trajectory(50, reward_mode=reward_mode, termination=termination, alpha0=a, gain=th)
                     for a in angles]) for th in thetas]
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("action_mode", ["torque", "target_angle"])
def test_env_matches_batched_simulator_step_by_step(action_mode):
    rng = np.random.default_rng(1)
    actions = rng.normal(size=25)
    env = gym.make(PENDULUM_ID, action_mode=action_mode, max_episode_steps=25)
    env.reset(seed=0)
    total = 0.0
    for t, a in enumerate(actions):
        obs, r, term, trunc, info = env.step(np.array([a]))
        total += r
        partial = PendulumTrajectory(t + 1, action_mode)(actions[None, : t + 1])[0]
        assert -total == pytest.approx(partial, rel=1e-12, abs=1e-12)
    assert trunc and not term


def test_spline_objective_equals_expanded_actions():
    knots = np.random.default_rng(2).normal(size=(3, 6))
    f_spline = PendulumTrajectory(40, "target_angle", n_knots=6)
    f_full = PendulumTrajectory(40, "target_angle")
    expanded = knots @ catmull_rom_matrix(6, 40).T
    np.testing.assert_allclose(f_spline(knots), f_full(expanded), rtol=1e-12)
    assert f_spline.dim == 6


def linearized_jacobian(T, action_mode):
    """d alpha_t / d u_s of the dynamics linearized at the upright optimum (sin a ~ a), by recursion."""
    c = 0.5 * L * G
    # state x = [alpha, omega]; x_t = A x_{t-1} + b u_t ; tau = u (torque) or u - alpha - omega (PD)
    if action_mode == "torque":
        A = np.array([[1 + DT * DT * c, DT], [DT * c, 1.0]])
        b = np.array([DT * DT, DT])
        K = np.zeros(2)
    else:
        A = np.array([[1 + DT * DT * (c - 1), DT * (1 - DT)], [DT * (c - 1), 1 - DT]])
        b = np.array([DT * DT, DT])
        K = np.array([-1.0, -1.0])  # tau = u + K . x_{t-1}
    J = np.zeros((T, T))  # J[t, s] = d alpha_{t+1} / d u_s
    Jtau = np.eye(T)  # d tau_t / d u_s
    X = np.zeros((2, T))  # d x_t / d u (columns over s)
    for t in range(T):
        Jtau[t] = K @ X + np.eye(T)[t]
        X = A @ X + np.outer(b, np.eye(T)[t])
        J[t] = X[0]
    return J, Jtau


@pytest.mark.parametrize("action_mode", ["torque", "target_angle"])
def test_hessian_matches_closed_form_linearization(action_mode):
    T, w = 15, 1.0
    J, Jtau = linearized_jacobian(T, action_mode)
    closed = 2 * (J.T @ J + w * Jtau.T @ Jtau)
    H = hessian(PendulumTrajectory(T, action_mode, "cost", w=w))
    np.testing.assert_allclose(H, closed, rtol=1e-9, atol=1e-12)


def test_hessian_matches_finite_differences_away_from_optimum():
    f = PendulumTrajectory(8, "torque", "reward")
    x = np.random.default_rng(3).normal(scale=0.5, size=8)
    H = hessian(f, x)
    eps = 1e-4
    E = np.eye(8) * eps
    fd = np.zeros((8, 8))
    for i in range(8):
        for j in range(8):
            pts = np.stack([x + E[i] + E[j], x + E[i] - E[j], x - E[i] + E[j], x - E[i] - E[j]])
            v = f(pts)
            fd[i, j] = (v[0] - v[1] - v[2] + v[3]) / (4 * eps * eps)
    np.testing.assert_allclose(H, fd, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("action_mode", ["torque", "target_angle"])
def test_reward_hessian_is_minus_cost_hessian_at_optimum(action_mode):
    Hc = hessian(PendulumTrajectory(40, action_mode, "cost"))
    Hr = hessian(PendulumTrajectory(40, action_mode, "reward"))
    np.testing.assert_allclose(-Hr, Hc, rtol=1e-9, atol=1e-10)
    assert condition_number(Hr) == pytest.approx(condition_number(Hc))


def test_target_angles_precondition_long_horizons():
    """Sections 4-5: torque kappa explodes with T, target-angle kappa stays small."""
    k_torque = [condition_number(hessian(PendulumTrajectory(T, "torque"))) for T in (10, 100)]
    k_target = [condition_number(hessian(PendulumTrajectory(T, "target_angle"))) for T in (10, 100)]
    assert k_torque[1] > 100 * k_torque[0]
    assert k_target[1] < 10 * k_target[0]
    assert k_target[1] < k_torque[1] / 100


def test_policy_global_optimum_stabilizes_the_pendulum():
    theta, value = PendulumPolicy(200).global_optimum()
    # a P-controller only holds the pendulum up when theta < -l*g/2 (linearized gravity)
    assert theta < -0.5 * L * G
    assert value < PendulumPolicy(200)(np.array([[0.0]]))[0]


@pytest.mark.parametrize("kwargs,match", [
    ({"horizon": 0}, "`horizon`"),
    ({"horizon": 5, "action_mode": "force"}, "`action_mode` should be one of"),
    ({"horizon": 5, "reward_mode": "utility"}, "`reward_mode` should be one of"),
    ({"horizon": 5, "termination": -1.0}, "`termination`"),
    ({"horizon": 5, "n_knots": 1}, "`n_knots`"),
    ({"horizon": 5, "n_knots": 6}, "`n_knots`"),
])
def test_trajectory_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PendulumTrajectory(**kwargs)


@pytest.mark.parametrize("X,match", [
    (np.zeros(5), r"shape \(K, 5\)"),
    (np.zeros((2, 4)), r"shape \(K, 5\)"),
    (np.array([[0, 0, np.nan, 0, 0]]), "finite"),
])
def test_objective_bad_points(X, match):
    with pytest.raises(ValueError, match=match):
        PendulumTrajectory(5)(X)


@pytest.mark.parametrize("kwargs,match", [
    ({"action_mode": "velocity"}, r"`action_mode` should be one of \('torque', 'target_angle'\)"),
    ({"reward_mode": "utility"}, r"`reward_mode` should be one of \('cost', 'reward'\)"),
    ({"action_cost_on": "angle"}, r"`action_cost_on` should be one of \('torque', 'action'\)"),
    ({"w": -1.0}, "`w` should be a finite number >= 0"),
    ({"reset_noise_scale": -0.1}, "`reset_noise_scale` should be a finite number >= 0"),
    ({"max_torque": 0.0}, "`max_torque` should be a finite number > 0"),
])
def test_env_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(PENDULUM_ID, **kwargs)


def test_env_and_objectives_share_the_names_and_values_of_their_choices():
    import inspect

    from landscape_gym.envs import pendulum as env_module
    from landscape_gym.objectives import pendulum as objective_module

    for name in ("ACTION_MODES", "REWARD_MODES", "ACTION_COST_ON"):  # defined once, imported by the objectives
        assert getattr(objective_module, name) is getattr(env_module, name)
    env_args = set(inspect.signature(env_module.InvertedPendulumEnv).parameters)
    assert {"action_mode", "reward_mode", "action_cost_on", "w", "params"} <= env_args
    assert {"action_mode", "reward_mode", "action_cost_on", "w", "params"} <= set(
        inspect.signature(PendulumTrajectory).parameters)
    assert {"reward_mode", "w", "params"} <= set(inspect.signature(PendulumPolicy).parameters)
    for action_mode in env_module.ACTION_MODES:
        for reward_mode in env_module.REWARD_MODES:
            env = gym.make(PENDULUM_ID, action_mode=action_mode, reward_mode=reward_mode).unwrapped
            f = PendulumTrajectory(3, action_mode=action_mode, reward_mode=reward_mode)
            assert (env.action_mode, env.reward_mode) == (f.action_mode, f.reform.reward_mode)


def test_metadata_holds_the_whole_configuration():
    from dataclasses import asdict

    from landscape_gym.envs.pendulum import PendulumParams

    params = PendulumParams(dt=0.05, kp=2.0)
    f = PendulumTrajectory(12, "target_angle", "reward", w=0.5, termination=2.0, alive_bonus=1.0,
                           termination_penalty=3.0, n_knots=4, action_cost_on="action", params=params)
    meta = f.metadata()
    assert meta["params"] == asdict(params) == {"dt": 0.05, "length": 0.2, "gravity": 0.981, "kp": 2.0, "kd": -1.0}
    assert {k: meta[k] for k in ("horizon", "action_mode", "reward_mode", "w", "termination", "alive_bonus",
                                 "termination_penalty", "n_knots", "action_cost_on", "sense")} == {
        "horizon": 12, "action_mode": "target_angle", "reward_mode": "reward", "w": 0.5, "termination": 2.0,
        "alive_bonus": 1.0, "termination_penalty": 3.0, "n_knots": 4, "action_cost_on": "action", "sense": "max"}
    assert PendulumTrajectory(12).metadata() != PendulumTrajectory(12, params=params).metadata()
    p = PendulumPolicy(20, initial_angles=[0.1, -0.2], reward_mode="cost", termination=2.0, params=params)
    meta = p.metadata()
    assert meta["params"] == asdict(params) and meta["initial_angles"] == [0.1, -0.2]
    assert (meta["horizon"], meta["action_mode"], meta["reward_mode"], meta["termination"]) == (
        20, "torque", "cost", 2.0)
    json_ready = __import__("json").dumps(meta)
    assert "kp" in json_ready
