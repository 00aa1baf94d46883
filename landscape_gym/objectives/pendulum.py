"""The paper's pendulum objectives, batched over K parameter vectors and differentiable (torch).

Holds:

- :class:`PendulumTrajectory` (§3.1, §5, §5.1): the parameter vector is an open-loop sequence of T
  actions (torques, or target angles through the §5 PD controller), or the knots of a Catmull-Rom
  spline that expands to T actions; every trajectory starts from α₀ = ω₀ = 0, so the optimum is the
  all-zero vector.
- :class:`PendulumPolicy` (§3.2): the single parameter θ of the P-controller ``τ = θ·α``, scored by the
  mean over episodes started from several initial angles.

Both share :func:`simulate`: K (or K × episodes) pendulums stepped together with tensor operations,
one Python loop over time steps and none over points or episodes.

**Reward modes.** ``reward_mode="cost"`` sums eq 3 (``α_t² + w τ_t²``) and is minimized;
``reward_mode="reward"`` sums eq 4 (``exp(−α_t²) + w exp(−τ_t²)``) and is maximized. ``action_mode`` is
``"torque"`` or ``"target_angle"``. Both choices, and ``action_cost_on``, take the names and values of
:class:`~landscape_gym.envs.pendulum.InvertedPendulumEnv` (:data:`~landscape_gym.envs.pendulum.ACTION_MODES`,
:data:`~landscape_gym.envs.pendulum.REWARD_MODES`, :data:`~landscape_gym.envs.pendulum.ACTION_COST_ON`).
``action_cost_on`` says what the action term penalizes for target-angle actions: ``"torque"`` (the resulting
τ, as eq 3 reads; default) or ``"action"`` (the target angle ᾱ itself).

**Metadata.** :meth:`~PendulumTrajectory.metadata` holds the whole configuration (horizon, action and reward
modes, every reformulation setting, the physics ``params``), so a landscape's fingerprint tells apart every
setting that changes its values.

**Early termination** (§7, ``termination=2.0`` for the paper's |α| > 2): the step whose resulting state
violates the bound is the *terminal step*. Its cost or reward is counted, then nothing after it. The
alive bonus is earned on every non-terminal step (so it sums to ``bonus × (steps before the terminal
one)``, or ``bonus × T`` if the episode never terminates); the termination penalty is charged once on
the terminal step. For a cost objective the bonus is subtracted from the cost and the penalty added;
for a reward objective the other way round, so a reward value is always minus the matching cost
value. This matches the wrappers in :mod:`landscape_gym.wrappers` applied to
:class:`~landscape_gym.envs.pendulum.InvertedPendulumEnv`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from landscape_gym.common.deprecation import renamed_keywords
from landscape_gym.common.validation import check_array, check_choice, check_int, check_number
from landscape_gym.envs.pendulum import (
    ACTION_COST_ON,
    ACTION_MODES,
    REWARD_MODES,
    PendulumParams,
    check_params,
    pd_torque,
    pendulum_step,
    step_cost,
    step_reward,
)
from landscape_gym.objectives.splines import catmull_rom_matrix
from landscape_gym.objectives.torch_objective import TorchObjective

__all__ = [
    "DEFAULT_INITIAL_ANGLES",
    "PendulumPolicy",
    "PendulumTrajectory",
    "Reformulation",
    "simulate",
]

DEFAULT_INITIAL_ANGLES: tuple[float, ...] = tuple(float(a) for a in np.linspace(-1.0, 1.0, 10))
"""Ten initial angles spread evenly over [−1, 1] rad (the paper uses ten; it does not list them)."""


@dataclass(frozen=True)
class Reformulation:
    """How per-step terms become an episode value (§6–§7)."""

    reward_mode: str = "cost"
    """"cost" (eq 3, minimized) or "reward" (eq 4, maximized): one of ``REWARD_MODES``."""
    w: float = 1.0
    """Action-cost weight."""
    termination: float | None = None
    """Terminate when |α| exceeds this (the paper: 2.0); None for no termination."""
    alive_bonus: float = 0.0
    """Earned on every non-terminal step."""
    termination_penalty: float = 0.0
    """Charged on the terminal step."""
    action_cost_on: str = "torque"
    """"torque" or "action" (one of ``ACTION_COST_ON``): what the action term of a target-angle objective
    penalizes."""

    def __post_init__(self) -> None:
        check_choice(self.reward_mode, "reward_mode", REWARD_MODES)
        check_number(self.w, "w", low=0)
        # A bound <= 0 would end every episode on its first step.
        check_number(self.termination, "termination", low=0, low_open=True, optional=True)
        check_number(self.alive_bonus, "alive_bonus")
        check_number(self.termination_penalty, "termination_penalty")
        check_choice(self.action_cost_on, "action_cost_on", ACTION_COST_ON)

    @property
    def sense(self) -> str:
        return "min" if self.reward_mode == "cost" else "max"

    def to_dict(self) -> dict[str, Any]:
        return {"reward_mode": self.reward_mode, "w": self.w, "termination": self.termination,
                "alive_bonus": self.alive_bonus, "termination_penalty": self.termination_penalty,
                "action_cost_on": self.action_cost_on}


def simulate(
    alpha0: Any,
    horizon: int,
    reform: Reformulation,
    *,
    actions: Any = None,
    gain: Any = None,
    action_mode: str = "torque",
    params: PendulumParams | None = None,
) -> Any:
    """Episode values of a batch of pendulums (torch tensors in, a tensor of shape (B,) out).

    Exactly one of ``actions`` (open loop, shape (B, T)) or ``gain`` (P-controller θ, shape (B,)) is given.
    ``alpha0`` is the initial angle per pendulum, shape (B,); ω₀ = 0.
    """
    import torch

    params = params or PendulumParams()
    alpha = alpha0
    omega = torch.zeros_like(alpha0)
    total = torch.zeros_like(alpha0)
    alive = torch.ones_like(alpha0, dtype=torch.bool)
    sign = 1.0 if reform.reward_mode == "reward" else -1.0  # +bonus for rewards, −bonus for costs
    for t in range(horizon):
        a = actions[:, t] if actions is not None else gain * alpha
        if action_mode == "target_angle":
            torque = pd_torque(a, alpha, omega, params)
        else:
            torque = a
        alpha, omega = pendulum_step(alpha, omega, torque, params)
        cost_action = a if (action_mode == "target_angle" and reform.action_cost_on == "action") else torque
        term = step_cost(alpha, cost_action, reform.w) if reform.reward_mode == "cost" else step_reward(
            alpha, cost_action, reform.w)
        total = total + torch.where(alive, term, torch.zeros_like(term))
        if reform.termination is not None:
            ends = alive & (alpha.abs() > reform.termination)
            survives = alive & ~ends
            if reform.alive_bonus:
                total = total + sign * reform.alive_bonus * survives.to(total.dtype)
            if reform.termination_penalty:
                total = total - sign * reform.termination_penalty * ends.to(total.dtype)
            alive = survives
            if not bool(alive.any()):
                break
        elif reform.alive_bonus:
            total = total + sign * reform.alive_bonus
    return total


class PendulumTrajectory(TorchObjective):
    """Open-loop trajectory objective of the pendulum (§3.1, §5, §5.1).

    Args:
        horizon: number of time steps T.
        action_mode: ``"torque"`` or ``"target_angle"`` (one of ``ACTION_MODES``, as the env's ``action_mode``).
        reward_mode, w, termination, alive_bonus, termination_penalty, action_cost_on: see :class:`Reformulation`
            (``reward_mode`` as the env's).
        n_knots: if given, the parameters are the knots of a Catmull-Rom spline expanded to T actions.

    Example:
        >>> import numpy as np
        >>> f = PendulumTrajectory(horizon=10)
        >>> f(np.zeros((1, 10)))                  # the optimum: upright, no torque
        array([0.])
        >>> bool(f(np.full((1, 10), 0.1))[0] > 0)
        True
    """

    @renamed_keywords(action_space="action_mode", kind="reward_mode")  # their 0.1 names
    def __init__(
        self,
        horizon: int,
        action_mode: str = "torque",
        reward_mode: str = "cost",
        w: float = 1.0,
        termination: float | None = None,
        alive_bonus: float = 0.0,
        termination_penalty: float = 0.0,
        n_knots: int | None = None,
        action_cost_on: str = "torque",
        params: PendulumParams | None = None,
    ) -> None:
        self.horizon = check_int(horizon, "horizon", low=1)
        self.action_mode = check_choice(action_mode, "action_mode", ACTION_MODES)
        self.reform = Reformulation(reward_mode, w, termination, alive_bonus, termination_penalty, action_cost_on)
        self.params = check_params(params)
        # At least two knots per spline, at most one per step (catmull_rom_matrix's bounds).
        self.n_knots = check_int(n_knots, "n_knots", low=2, high=self.horizon, optional=True)
        self._spline = None if self.n_knots is None else catmull_rom_matrix(self.n_knots, self.horizon)
        dim = self.horizon if self.n_knots is None else self.n_knots
        label = "trajectory cost" if reward_mode == "cost" else "trajectory reward"
        super().__init__(dim=dim, center=np.zeros(dim), sense=self.reform.sense,
                         name=f"pendulum_trajectory_{action_mode}_{reward_mode}", label=label)

    def actions(self, X: Any) -> Any:
        """The (K, T) action sequences of a batch of parameter vectors (expands spline knots)."""
        if self._spline is None:
            return X
        import torch

        return X @ torch.as_tensor(self._spline, dtype=X.dtype).T

    def torch_forward(self, X: Any) -> Any:
        import torch

        alpha0 = torch.zeros(X.shape[0], dtype=X.dtype)
        return simulate(alpha0, self.horizon, self.reform, actions=self.actions(X),
                        action_mode=self.action_mode, params=self.params)

    def metadata(self) -> dict[str, Any]:
        """The whole configuration: horizon, action mode, spline knots, every reformulation setting, physics."""
        return {**super().metadata(), "horizon": self.horizon, "action_mode": self.action_mode,
                "n_knots": self.n_knots, **self.reform.to_dict(), "params": asdict(self.params)}


class PendulumPolicy(TorchObjective):
    """The P-controller policy objective ``τ = θ·α`` (§3.2): mean episode value over initial angles.

    The single parameter θ is the whole landscape (a 1D curve), which is what Fig. 4, 6 and 10 plot.
    :meth:`global_optimum` finds the best θ on an interval.

    Example:
        >>> import numpy as np
        >>> f = PendulumPolicy(horizon=200)
        >>> values = f(np.array([[-0.5], [0.0]]))
        >>> bool(values[0] < values[1])    # balancing beats letting it fall
        True
    """

    @renamed_keywords(kind="reward_mode")  # its 0.1 name
    def __init__(
        self,
        horizon: int = 200,
        initial_angles: Any = DEFAULT_INITIAL_ANGLES,
        reward_mode: str = "cost",
        w: float = 1.0,
        termination: float | None = None,
        alive_bonus: float = 0.0,
        termination_penalty: float = 0.0,
        params: PendulumParams | None = None,
        center: float = 0.0,
    ) -> None:
        horizon = check_int(horizon, "horizon", low=1)
        angles = check_array(initial_angles, "initial_angles").ravel()
        center = check_number(center, "center")
        self.horizon = int(horizon)
        self.initial_angles = angles
        self.reform = Reformulation(reward_mode, w, termination, alive_bonus, termination_penalty, "torque")
        self.params = check_params(params)
        label = "mean episode cost" if reward_mode == "cost" else "mean episode reward"
        super().__init__(dim=1, center=np.array([float(center)]), sense=self.reform.sense,
                         name=f"pendulum_policy_{reward_mode}", label=label)

    def torch_forward(self, X: Any) -> Any:
        import torch

        k, e = X.shape[0], self.initial_angles.size
        gain = X[:, 0].repeat_interleave(e)
        alpha0 = torch.as_tensor(self.initial_angles, dtype=X.dtype).repeat(k)
        values = simulate(alpha0, self.horizon, self.reform, gain=gain, params=self.params)
        return values.reshape(k, e).mean(dim=1)

    def global_optimum(self, low: float = -2.0, high: float = 2.0, n: int = 4001,
                       refinements: int = 2) -> tuple[float, float]:
        """Best θ on ``[low, high]``: a dense batched scan, then ``refinements`` finer scans around the best.

        Each refinement scans ±1 cell of the previous grid with ``n`` points, so the final resolution is
        ``(high − low) / (n − 1) · (2 / (n − 1)) ** refinements``; every scan is one batched call.
        """
        low, high = check_number(low, "low"), check_number(high, "high")
        if not low < high:
            raise ValueError(f"`low` should be < `high`. Received {low}, {high}")
        n = check_int(n, "n", low=3)
        refinements = check_int(refinements, "refinements", low=0)
        lo, hi = low, high
        best = lo
        for _ in range(refinements + 1):
            thetas = np.linspace(lo, hi, n)
            vals = self(thetas[:, None])
            k = int(np.nanargmin(vals) if self.sense == "min" else np.nanargmax(vals))
            best, step = float(thetas[k]), thetas[1] - thetas[0]
            lo, hi = max(float(low), best - step), min(float(high), best + step)
        return best, float(self(np.array([[best]]))[0])

    def metadata(self) -> dict[str, Any]:
        """The whole configuration: horizon, initial angles, every reformulation setting, physics."""
        return {**super().metadata(), "horizon": self.horizon, "action_mode": "torque",
                "initial_angles": self.initial_angles.tolist(), **self.reform.to_dict(),
                "params": asdict(self.params)}
