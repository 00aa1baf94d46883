"""Named non-negative cost terms for :class:`~landscape_gym.wrappers.ExponentiatedReward`.

A cost-terms function maps one transition ``(obs, action, next_obs, info)`` to ``{name: cost}`` with every cost
``>= 0``. The presets are factories (so that YAML can pass their arguments as ``cost_kwargs``):

* ``pendulum_cost_terms()`` - the paper's pendulum (eqs 3–4): ``{"angle": α², "torque": τ²}``, read from the
  env's ``info["cost_terms"]`` (so it follows the env's ``action_cost_on``).
* ``locomotion_cost_terms(target_velocity, terms)`` - the Gymnasium MuJoCo v5 locomotion envs (Hopper,
  Walker2d, HalfCheetah, Ant, Humanoid, Swimmer), built from their ``info`` keys:

  - ``"velocity"``: ``(info["x_velocity"] - target_velocity)²``, forward-velocity tracking;
  - ``"control"``: ``Σ_j τ_j²`` of the controls applied: with :class:`TargetStateActions` inside, the mean over
    the physics substeps of ``Σ_j τ_j²`` from ``info["pd_torque_substeps"]``; otherwise ``Σ_j a_j²`` of the
    action (the env's ``reward_ctrl`` without its weight);
  - ``"contact"``: ``-info["reward_contact"]`` (Ant, Humanoid; already weighted by the env's
    ``contact_cost_weight``);
  - ``"lateral_velocity"``: ``info["y_velocity"]²`` (3-D envs: Ant, Humanoid).

* ``COST_TERM_PRESETS``: preset name -> factory, the names ``ExponentiatedReward(cost_terms=...)`` accepts.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_number

__all__ = ["COST_TERM_PRESETS", "LOCOMOTION_TERMS", "CostTermsFn", "locomotion_cost_terms", "pendulum_cost_terms"]

CostTermsFn = Callable[[Any, Any, Any, Mapping[str, Any]], Mapping[str, float]]
"""``(obs, action, next_obs, info) -> {name: non-negative cost}``."""

LOCOMOTION_TERMS: tuple[str, ...] = ("velocity", "control", "contact", "lateral_velocity")


def pendulum_cost_terms() -> CostTermsFn:
    """Cost terms of the paper's pendulum: ``{"angle": α_t², "torque": τ_t²}`` (eq 3 without ``w``).

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.5)
        >>> obs, _ = env.reset(seed=0)
        >>> next_obs, _, _, _, info = env.step(np.array([1.0]))
        >>> terms = pendulum_cost_terms()(obs, np.array([1.0]), next_obs, info)
        >>> {k: round(v, 6) for k, v in terms.items()}
        {'angle': 0.26058, 'torque': 1.0}
    """

    def terms(obs: Any, action: Any, next_obs: Any, info: Mapping[str, Any]) -> dict[str, float]:
        if "cost_terms" not in info:
            raise ValueError(
                "The 'pendulum' cost terms read info['cost_terms'] of landscape_gym/InvertedPendulum-v0; this env's "
                f"info has keys {sorted(info)}"
            )
        return {"angle": float(info["cost_terms"]["angle"]), "torque": float(info["cost_terms"]["torque"])}

    terms.term_names = ("angle", "torque")  # type: ignore[attr-defined]  # lets `weights` be checked up front
    return terms


def locomotion_cost_terms(target_velocity: float = 1.0, terms: Sequence[str] = ("velocity", "control")) -> CostTermsFn:
    """Cost terms of the MuJoCo v5 locomotion envs from their ``info`` keys (see the module docstring).

    Example:
        >>> info = {"x_velocity": 0.5, "reward_ctrl": -0.002}
        >>> fn = locomotion_cost_terms(target_velocity=1.5)
        >>> fn(None, np.array([0.3, -0.4]), None, info)
        {'velocity': 1.0, 'control': 0.25}
    """
    v_target = check_number(target_velocity, "target_velocity")
    names = (terms,) if isinstance(terms, str) else tuple(terms)
    unknown = [t for t in names if t not in LOCOMOTION_TERMS]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f"`terms` should be distinct names from {LOCOMOTION_TERMS}. Received {list(names)}")

    def need(info: Mapping[str, Any], key: str, term: str) -> float:
        if key not in info:
            raise ValueError(
                f"The {term!r} cost term needs info[{key!r}], which this env does not give (info keys: {sorted(info)})"
            )
        return float(info[key])

    def fn(obs: Any, action: Any, next_obs: Any, info: Mapping[str, Any]) -> dict[str, float]:
        out: dict[str, float] = {}
        for term in names:
            if term == "velocity":
                out[term] = (need(info, "x_velocity", term) - v_target) ** 2
            elif term == "control":
                if "pd_torque_substeps" in info:
                    tau = np.asarray(info["pd_torque_substeps"], dtype=np.float64)
                    out[term] = float(np.mean(np.sum(tau**2, axis=-1)))
                else:
                    out[term] = float(np.sum(np.square(np.asarray(action, dtype=np.float64))))
            elif term == "contact":
                out[term] = -need(info, "reward_contact", term)
            else:
                out[term] = need(info, "y_velocity", term) ** 2
        return out

    fn.term_names = names  # type: ignore[attr-defined]  # lets `weights` be checked up front
    return fn


COST_TERM_PRESETS: dict[str, Callable[..., CostTermsFn]] = {
    "pendulum": pendulum_cost_terms,
    "locomotion": locomotion_cost_terms,
}
