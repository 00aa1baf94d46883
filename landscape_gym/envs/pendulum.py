"""The inverted pendulum of Hämäläinen et al. (§3, eqs 1–2): dynamics, costs and a Gymnasium env.

Holds:

- :class:`PendulumParams`: the physical constants (δ = 0.1, l = 0.2, g = 0.981) and PD gains of §5;
  :func:`check_params` (what a ``params`` argument may be).
- :func:`pendulum_step`: one step of eqs 1–2 for arrays of any shape; works on numpy arrays and on torch
  tensors alike (it only uses ``+ * sin``), which is what makes the batched simulator in
  :mod:`landscape_gym.objectives.pendulum` both vectorized over K points and differentiable.
- :func:`pd_torque`: the §5 PD controller ``τ = kp (ᾱ − α) + kd ω`` (kp = 1, kd = −1), using the state
  before the step.
- :func:`step_cost` / :func:`step_reward`: the per-step terms of eq 3 (``α² + w τ²``) and eq 4
  (``exp(−α²) + w exp(−τ²)``).
- :class:`InvertedPendulumEnv`: a Gymnasium env over the same functions, registered as
  ``landscape_gym/InvertedPendulum-v0``.
- :data:`ACTION_MODES`, :data:`REWARD_MODES`, :data:`ACTION_COST_ON`: the allowed values of the
  ``action_mode``, ``reward_mode`` and ``action_cost_on`` arguments, here and in the batched objectives
  (:mod:`landscape_gym.objectives.pendulum`), which take the same names and values.

State convention: the state after step ``t`` is ``(α_t, ω_t)``; ``ω_t = ω_{t−1} + δ (τ_t + ½ l g sin α_{t−1})``
then ``α_t = α_{t−1} + δ ω_t`` (semi-implicit Euler, as eqs 1–2 read). α = 0 is upright.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from landscape_gym.common.validation import check_choice, check_number

__all__ = [
    "ACTION_COST_ON",
    "ACTION_MODES",
    "REWARD_MODES",
    "InvertedPendulumEnv",
    "PendulumParams",
    "check_params",
    "pd_torque",
    "pendulum_step",
    "step_cost",
    "step_reward",
]

ACTION_MODES: tuple[str, ...] = ("torque", "target_angle")
"""What an action is: the torque τ, or a target angle ᾱ turned into τ by the §5 PD controller."""
REWARD_MODES: tuple[str, ...] = ("cost", "reward")
"""The per-step term: the eq-3 cost (minimized; the env's reward is minus it) or the eq-4 reward."""
ACTION_COST_ON: tuple[str, ...] = ("torque", "action")
"""What the action term of eqs 3–4 penalizes with target-angle actions: the PD torque τ, or ᾱ itself."""


@dataclass(frozen=True)
class PendulumParams:
    """Physical constants of §3 and the PD gains of §5."""

    dt: float = 0.1
    """Simulation timestep δ (s)."""
    length: float = 0.2
    """Pendulum length l."""
    gravity: float = 0.981
    """Gravity g (the paper's scaled value)."""
    kp: float = 1.0
    """Proportional gain of the target-angle controller (§5)."""
    kd: float = -1.0
    """Derivative gain of the target-angle controller (§5): ``τ = kp (ᾱ − α) + kd ω``."""

    def __post_init__(self) -> None:
        # dt <= 0 or length <= 0 make the Euler step run backwards or divide by zero; NaN poisons every value.
        check_number(self.dt, "dt", low=0, low_open=True)
        check_number(self.length, "length", low=0, low_open=True)
        for name in ("gravity", "kp", "kd"):  # kd < 0 is the paper's damping sign (see above)
            check_number(getattr(self, name), name)


def check_params(params: Any) -> PendulumParams:
    """``params`` if it is a :class:`PendulumParams`, a default one for ``None``; a dict is refused."""
    if params is None:
        return PendulumParams()
    if not isinstance(params, PendulumParams):
        raise ValueError(f"`params` should be None or a PendulumParams. Received {params!r}")
    return params


def _sin(x: Any) -> Any:
    return x.sin() if hasattr(x, "sin") and not isinstance(x, np.ndarray | float) else np.sin(x)


def pendulum_step(alpha: Any, omega: Any, torque: Any, params: PendulumParams = PendulumParams()) -> tuple:
    """Advance eqs 1–2 by one step; returns ``(alpha, omega)`` after the step.

    >>> pendulum_step(np.array([0.0]), np.array([0.0]), np.array([1.0]))
    (array([0.01]), array([0.1]))
    """
    omega_next = omega + params.dt * (torque + 0.5 * params.length * params.gravity * _sin(alpha))
    alpha_next = alpha + params.dt * omega_next
    return alpha_next, omega_next


def pd_torque(target: Any, alpha: Any, omega: Any, params: PendulumParams = PendulumParams()) -> Any:
    """Torque of the §5 PD controller toward the target angle ``target`` from the state before the step."""
    return params.kp * (target - alpha) + params.kd * omega


def step_cost(alpha: Any, action_for_cost: Any, w: float) -> Any:
    """Per-step cost of eq 3: ``α_t² + w τ_t²``."""
    return alpha**2 + w * action_for_cost**2


def step_reward(alpha: Any, action_for_cost: Any, w: float) -> Any:
    """Per-step reward of eq 4: ``exp(−α_t²) + w exp(−τ_t²)`` (each term in [0, 1])."""
    if isinstance(alpha, np.ndarray | float):
        return np.exp(-(alpha**2)) + w * np.exp(-(action_for_cost**2))
    return (-(alpha**2)).exp() + w * (-(action_for_cost**2)).exp()


class InvertedPendulumEnv(gym.Env[np.ndarray, np.ndarray]):
    """The paper's inverted pendulum as a Gymnasium env (observation ``[α, ω]``, one action).

    The reward of a step is minus the eq-3 cost (``reward_mode="cost"``) or the eq-4 reward
    (``reward_mode="reward"``); ``info["cost_terms"]`` holds the non-negative terms ``{"angle": α²,
    "torque": τ²}`` so that :mod:`landscape_gym.wrappers` can reformulate them. The env has no
    termination of its own (the paper adds it as a reformulation: use the termination wrapper) and
    is truncated by ``max_episode_steps`` (default 100) when made through ``gymnasium.make``.

    Args:
        action_mode: ``"torque"`` (the action is τ) or ``"target_angle"`` (the action is ᾱ, turned
            into τ by the §5 PD controller from the state before the step).
        reward_mode: ``"cost"`` or ``"reward"``.
        w: action-cost weight of eqs 3–4.
        action_cost_on: ``"torque"`` (as eq 3 reads: the cost is on the resulting τ) or ``"action"``
            (on ᾱ itself). Only differs for ``action_mode="target_angle"``.
        initial_angle: α₀ of every reset (ω₀ = 0). ``reset_noise_scale`` adds uniform noise in
            ``[−scale, scale]`` to α₀, drawn from the env's seeded RNG (0 keeps resets identical).
        max_torque: bound of the action space (the dynamics are not clipped).
        params: the physical constants and PD gains (default :class:`PendulumParams`).

    ``action_mode``, ``reward_mode`` and ``action_cost_on`` take the same names and values as the batched
    objectives of :mod:`landscape_gym.objectives.pendulum` (:data:`ACTION_MODES`, :data:`REWARD_MODES`,
    :data:`ACTION_COST_ON`), so a configuration means the same thing to both.

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym  # registers the env
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.5)
        >>> obs, info = env.reset(seed=0)
        >>> obs
        array([0.5, 0. ])
        >>> obs, reward, terminated, truncated, info = env.step(np.array([0.0]))
        >>> round(float(obs[0]), 6), round(reward, 6)
        (0.50047, -0.250471)
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        action_mode: str = "torque",
        reward_mode: str = "cost",
        w: float = 1.0,
        action_cost_on: str = "torque",
        initial_angle: float = 0.0,
        reset_noise_scale: float = 0.0,
        max_torque: float = 10.0,
        params: PendulumParams | None = None,
    ) -> None:
        self.action_mode = check_choice(action_mode, "action_mode", ACTION_MODES)
        self.reward_mode = check_choice(reward_mode, "reward_mode", REWARD_MODES)
        self.w = check_number(w, "w", low=0)
        self.action_cost_on = check_choice(action_cost_on, "action_cost_on", ACTION_COST_ON)
        self.initial_angle = check_number(initial_angle, "initial_angle")
        self.reset_noise_scale = check_number(reset_noise_scale, "reset_noise_scale", low=0)
        max_torque = check_number(max_torque, "max_torque", low=0, low_open=True)
        self.params = check_params(params)
        high = np.float64(max_torque if action_mode == "torque" else np.pi)
        self.action_space = spaces.Box(-high, high, shape=(1,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.state = np.zeros(2)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        alpha0 = self.initial_angle
        if options and "initial_angle" in options:
            alpha0 = float(options["initial_angle"])
        if self.reset_noise_scale > 0:
            alpha0 += float(self.np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale))
        self.state = np.array([alpha0, 0.0])
        return self.state.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        alpha, omega = self.state
        torque = pd_torque(a, alpha, omega, self.params) if self.action_mode == "target_angle" else a
        alpha_n, omega_n = pendulum_step(alpha, omega, torque, self.params)
        self.state = np.array([alpha_n, omega_n])
        cost_action = a if (self.action_cost_on == "action" and self.action_mode == "target_angle") else torque
        if self.reward_mode == "cost":
            reward = -float(step_cost(alpha_n, cost_action, self.w))
        else:
            reward = float(step_reward(alpha_n, cost_action, self.w))
        info = {"torque": float(torque), "cost_terms": {"angle": float(alpha_n**2), "torque": float(cost_action**2)}}
        return self.state.copy(), reward, False, False, info
