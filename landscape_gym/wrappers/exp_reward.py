"""Rewards from named cost terms: exponentiated (eq 4 of the paper) or plain cost (eq 3).

* ``ExponentiatedReward`` - replace the reward by ``Σ_i w_i exp(-c_i)`` (``mode="reward"``) or by
  ``-Σ_i w_i c_i`` (``mode="cost"``) over named non-negative cost terms ``c_i`` of each transition.

Comparing the two modes on the same terms is the paper's cost-vs-reward study (§6): each exponentiated term is
in ``[0, w_i]``, so a bad step costs at most ``w_i``, whereas a squared cost is unbounded.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
from gymnasium.core import ActType, ObsType

from landscape_gym.common.validation import check_choice, check_mapping, check_number
from landscape_gym.wrappers._utils import find_inner_wrapper, resolve_callable
from landscape_gym.wrappers.cost_terms import COST_TERM_PRESETS, CostTermsFn

__all__ = ["MODES", "ExponentiatedReward"]

MODES: tuple[str, ...] = ("reward", "cost")


class ExponentiatedReward(gym.Wrapper[ObsType, ActType, ObsType, ActType], gym.utils.RecordConstructorArgs):
    r"""Replace the reward by ``Σ w_i exp(-c_i)`` or ``-Σ w_i c_i`` over named cost terms (eqs 3–4).

    The cost terms of a step come from ``cost_terms``: a preset name of
    :data:`~landscape_gym.wrappers.cost_terms.COST_TERM_PRESETS` (``"pendulum"``, ``"locomotion"``; its factory
    gets ``cost_kwargs``), a callable ``(obs, action, next_obs, info) -> {name: cost >= 0}``, or a
    ``"module:function"`` string naming such a callable. ``weights`` maps every term name to ``w_i >= 0``
    (default: 1 for each term); the names must match the terms exactly, checked on each step.

    The inner reward is discarded (kept in ``info["inner_reward"]``); ``info["cost_terms"]`` holds the terms
    and ``info["reward_terms"]`` each term's contribution ``w_i exp(-c_i)`` or ``-w_i c_i``. Because the reward
    is replaced, an :class:`AliveBonus` must go outside this wrapper (one found inside raises ``ValueError``);
    termination wrappers commute with it. On the MuJoCo envs the env's own alive reward (``healthy_reward``)
    is part of the discarded inner reward: add it back with an outer ``AliveBonus``.

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> import landscape_gym
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.5)
        >>> env = ExponentiatedReward(env, cost_terms="pendulum", weights={"angle": 1.0, "torque": 0.5})
        >>> _ = env.reset(seed=0)
        >>> obs, reward, *_, info = env.step(np.array([1.0]))
        >>> round(reward, 6), round(math.exp(-info["cost_terms"]["angle"]) + 0.5 * math.exp(-1.0), 6)
        (0.954544, 0.954544)

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, ActType],
        cost_terms: str | CostTermsFn = "pendulum",
        weights: Mapping[str, float] | None = None,
        mode: str = "reward",
        cost_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        """Wrap ``env``.

        Args:
            env: the env to wrap.
            cost_terms: a preset name, a callable, or a ``"module:function"`` string (see above).
            weights: ``{term name: w_i}`` with ``w_i`` finite and ``>= 0`` (default: all 1).
            mode: ``"reward"`` (``Σ w_i exp(-c_i)``, eq 4) or ``"cost"`` (``-Σ w_i c_i``, minus eq 3).
            cost_kwargs: keyword arguments of the preset factory (only with a preset name).
        """
        checked_mode = check_choice(mode, "mode", MODES)
        if isinstance(cost_terms, str) and ":" not in cost_terms:
            if cost_terms not in COST_TERM_PRESETS:
                raise ValueError(
                    f"`cost_terms` should be one of {tuple(COST_TERM_PRESETS)}, a callable or a "
                    f"'module:function' string. Received {cost_terms!r}"
                )
            preset = COST_TERM_PRESETS[cost_terms]
            allowed = tuple(inspect.signature(preset).parameters)
            fn: Callable[..., Any] = preset(**check_mapping(cost_kwargs, "cost_kwargs", keys=allowed))
        else:
            if cost_kwargs:
                raise ValueError("`cost_kwargs` is only used with a preset name for `cost_terms`")
            fn = resolve_callable(cost_terms, "cost_terms")
        if weights is not None:
            # Negative weights would turn a reward term into a cost inside the [0, w] reward range.
            checked_weights = {k: check_number(w, f"weights[{k!r}]", low=0)
                               for k, w in check_mapping(weights, "weights").items()}
            names = getattr(fn, "term_names", None)  # a preset's terms are known before the first step
            if names is not None and set(checked_weights) != set(names):
                raise ValueError(f"`weights` should name the cost terms {sorted(names)}. Received {sorted(weights)}")
        from landscape_gym.wrappers.alive_bonus import AliveBonus

        if find_inner_wrapper(env, AliveBonus) is not None:
            raise ValueError(
                "ExponentiatedReward replaces the reward, so an AliveBonus inside it would be lost. "
                "Apply AliveBonus after (outside) ExponentiatedReward."
            )
        gym.utils.RecordConstructorArgs.__init__(
            self, cost_terms=cost_terms, weights=weights, mode=mode, cost_kwargs=cost_kwargs
        )
        gym.Wrapper.__init__(self, env)
        self.cost_fn = fn
        self.weights = None if weights is None else checked_weights
        self.mode = checked_mode
        self._last_obs: Any = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[ObsType, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = obs
        return obs, info

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, inner_reward, terminated, truncated, info = self.env.step(action)
        terms = {str(k): float(v) for k, v in self.cost_fn(self._last_obs, action, obs, info).items()}
        self._last_obs = obs
        bad = {k: c for k, c in terms.items() if not (c >= 0 and math.isfinite(c))}
        if bad:
            raise ValueError(f"Cost terms should be finite and >= 0. Received {bad}")
        weights = self.weights if self.weights is not None else dict.fromkeys(terms, 1.0)
        if set(weights) != set(terms):
            raise ValueError(f"`weights` names {sorted(weights)} do not match the cost terms {sorted(terms)}")
        if self.mode == "reward":
            contributions = {k: weights[k] * math.exp(-c) for k, c in terms.items()}
        else:
            contributions = {k: -weights[k] * c for k, c in terms.items()}
        info["inner_reward"] = inner_reward
        info["cost_terms"] = terms
        info["reward_terms"] = contributions
        return obs, float(sum(contributions.values())), terminated, truncated, info
