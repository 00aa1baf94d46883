"""What the MuJoCo engines know of the Gymnasium v5 envs they support: reward, termination, observations.

Holds:

- :data:`SUPPORTED_ENVS`: the envs whose returns the MuJoCo engines reproduce (Hopper, Walker2d, HalfCheetah v5).
- :func:`fast_path_support`: whether an env's return can be recomputed from its physics states, and why not.
- :class:`StepReward`: the reward and termination of one control step, recomputed from the states.
- :func:`observations`: the env's ``_get_obs`` for rows of states.
- :func:`env_kind`, :func:`terminates`, :func:`time_limit`, :func:`supported_env`: which supported env an env is,
  whether it ends episodes on an unhealthy state, its ``TimeLimit`` and a checked fresh copy for an engine.

What "exactly" means. For Hopper-v5, Walker2d-v5 and HalfCheetah-v5 the env's ``step`` is
``data.ctrl[:] = action; mj_step(nstep=frame_skip)`` followed by a reward that depends only on the states at the
control-step boundaries and the action:

- forward reward ``w_f · (x_after − x_before) / dt`` with ``x = qpos[0]`` and ``dt = timestep · frame_skip``;
- control cost ``w_c · Σ action²``, computed on the action as the env receives it (``float32``, the action
  space's dtype, which :class:`~landscape_gym.engines.env_pool.EnvPool` casts to), hence in ``float32``
  arithmetic;
- healthy reward and termination (Hopper, Walker2d): ``min < qpos[1] < max`` (height), the torso angle
  ``qpos[2]`` and, for Hopper, every entry of ``(qpos, qvel)[2:]``, inside open intervals; an episode ends at the
  first unhealthy state, its terminal step included;
- truncation at the horizon, or earlier at the env's ``TimeLimit``.

Not supported (they take the generic engine, the reason logged by the objective):

- Humanoid-v5: its forward reward uses the mass centre from ``xipos`` of the last substep's kinematics and its
  contact cost ``cfrc_ext`` from ``mj_rnePostConstraint``; ``mujoco.rollout`` returns neither, and recomputing
  them from the states would miss the solver warmstart, so equality to 1e-9 is not guaranteed.
- Any wrapper other than ``TimeLimit``, ``OrderEnforcing``, ``PassiveEnvChecker`` and ``DeterministicReset``
  (reward reformulations, termination, PD actions: a PD controller closes the loop every physics substep).

``mujoco`` is imported inside the functions that need it, so importing this module stays light.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.common.threads import default_threads
from landscape_gym.common.validation import check_callable, check_int

__all__ = [
    "SUPPORTED_ENVS",
    "StepReward",
    "env_kind",
    "fast_path_support",
    "observations",
    "supported_env",
    "terminates",
    "time_limit",
]

SUPPORTED_ENVS: tuple[str, ...] = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")


def _env_kinds() -> dict[type, str]:
    from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
    from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
    from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv

    return {HopperEnv: "hopper", Walker2dEnv: "walker2d", HalfCheetahEnv: "half_cheetah"}


def env_kind(unwrapped: Any) -> str:
    """``"hopper"``, ``"walker2d"`` or ``"half_cheetah"`` for an unwrapped supported env (``KeyError`` otherwise)."""
    return _env_kinds()[type(unwrapped)]


def _transparent_wrappers() -> tuple[type, ...]:
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

    from landscape_gym.wrappers import DeterministicReset

    return (TimeLimit, OrderEnforcing, PassiveEnvChecker, DeterministicReset)


def _wrappers(env: gym.Env) -> list[gym.Wrapper]:
    out = []
    current: Any = env
    while isinstance(current, gym.Wrapper):
        out.append(current)
        current = current.env
    return out


def fast_path_support(env: gym.Env) -> tuple[bool, str]:
    """``(True, what)`` if the MuJoCo engines reproduce ``env``'s returns, else ``(False, why not)``."""
    try:
        import mujoco  # noqa: F401

        kinds = _env_kinds()
    except ImportError as e:  # pragma: no cover - mujoco is a dependency
        return False, f"mujoco cannot be imported ({e})"
    unwrapped = env.unwrapped
    cls = type(unwrapped)
    if cls.__name__ == "HumanoidEnv":
        return False, (
            "Humanoid-v5's reward needs the mass centre of the last substep's kinematics and the contact forces "
            "cfrc_ext, which mujoco.rollout does not return (recomputing them would lose the solver warmstart)"
        )
    if cls not in kinds:
        return False, (
            f"{cls.__module__}.{cls.__name__} is not one of the envs whose reward the fast path reproduces "
            f"({', '.join(SUPPORTED_ENVS)})"
        )
    transparent = _transparent_wrappers()
    for wrapper in _wrappers(env):
        if type(wrapper).__name__ == "TargetStateActions":
            return False, "PD target actions (TargetStateActions) close the control loop at every physics substep"
        if not isinstance(wrapper, transparent):
            return False, (
                f"the wrapper {type(wrapper).__name__} may change actions, rewards or termination, which the fast "
                "path does not reproduce"
            )
    if getattr(unwrapped, "render_mode", None) is not None:
        return False, "the env renders (render_mode is set)"
    return True, f"the return of {cls.__name__} recomputed from the states"


@dataclass(frozen=True)
class StepReward:
    """The reward and termination of one control step of a supported env, vectorized over any leading axes.

    Built from the unwrapped env's own settings (:meth:`from_env`); called with the torso ``x`` before the step,
    ``qpos`` and ``qvel`` after it and the action as the env received it; returns ``(rewards, unhealthy)``
    (``unhealthy`` is all False where the env does not terminate). The arithmetic is the env's, operation by
    operation, so a reward is bitwise the one ``env.step`` returns.
    """

    kind: str
    dt: float
    forward_reward_weight: float
    ctrl_cost_weight: float
    healthy_reward: float = 0.0
    terminate_when_unhealthy: bool = False
    healthy_z_range: tuple[float, float] | None = None
    healthy_angle_range: tuple[float, float] | None = None
    healthy_state_range: tuple[float, float] | None = None

    @classmethod
    def from_env(cls, unwrapped: Any) -> StepReward:
        kind = env_kind(unwrapped)
        common = dict(kind=kind, dt=float(unwrapped.dt), forward_reward_weight=unwrapped._forward_reward_weight,
                      ctrl_cost_weight=unwrapped._ctrl_cost_weight)
        if kind == "half_cheetah":
            return cls(**common)
        return cls(
            **common,
            healthy_reward=unwrapped._healthy_reward,
            terminate_when_unhealthy=bool(unwrapped._terminate_when_unhealthy),
            healthy_z_range=unwrapped._healthy_z_range,
            healthy_angle_range=unwrapped._healthy_angle_range,
            healthy_state_range=getattr(unwrapped, "_healthy_state_range", None) if kind == "hopper" else None,
        )

    def __call__(self, x_before: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, env_actions: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        x_velocity = (qpos[..., 0] - x_before) / self.dt
        forward_reward = self.forward_reward_weight * x_velocity
        ctrl_cost = self.ctrl_cost_weight * np.sum(np.square(env_actions), axis=-1)
        if self.kind == "half_cheetah":
            return forward_reward - ctrl_cost, np.zeros(forward_reward.shape, dtype=bool)
        if self.healthy_z_range is None or self.healthy_angle_range is None:
            raise ValueError(f"StepReward of kind {self.kind!r} needs `healthy_z_range` and `healthy_angle_range`. "
                             f"Received {self.healthy_z_range!r} and {self.healthy_angle_range!r}")
        z, angle = qpos[..., 1], qpos[..., 2]
        (min_z, max_z), (min_a, max_a) = self.healthy_z_range, self.healthy_angle_range
        healthy = (min_z < z) & (z < max_z) & (min_a < angle) & (angle < max_a)
        if self.healthy_state_range is not None:
            lo, hi = self.healthy_state_range
            state = np.concatenate([qpos, qvel], axis=-1)[..., 2:]
            healthy &= np.all((lo < state) & (state < hi), axis=-1)
        rewards = (forward_reward + healthy * self.healthy_reward) - ctrl_cost
        unhealthy = ~healthy if self.terminate_when_unhealthy else np.zeros(healthy.shape, dtype=bool)
        return rewards, unhealthy


def observations(unwrapped: Any, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """The env's ``_get_obs`` for rows of ``qpos``/``qvel``: positions without ``x`` (by default), velocities
    clipped to [-10, 10] for Hopper and Walker2d."""
    kind = env_kind(unwrapped)
    position = qpos[..., 1:] if unwrapped._exclude_current_positions_from_observation else qpos
    velocity = qvel if kind == "half_cheetah" else np.clip(qvel, -10, 10)
    return np.concatenate((position, velocity), axis=-1)


def terminates(env: gym.Env) -> bool:
    """Whether a supported env ends episodes at an unhealthy state (Hopper, Walker2d by default)."""
    return StepReward.from_env(env.unwrapped).terminate_when_unhealthy


def time_limit(env: gym.Env) -> int | None:
    """The shortest ``TimeLimit`` of ``env``'s wrapper stack (``None`` without one)."""
    limit = None
    for wrapper in _wrappers(env):
        if isinstance(wrapper, gym.wrappers.TimeLimit):
            m = int(wrapper._max_episode_steps)
            limit = m if limit is None else min(limit, m)
    return limit


def supported_env(make_env: Callable[[], gym.Env], threads: int | None, engine: str) -> tuple[gym.Env, int]:
    """A fresh env from ``make_env`` that the MuJoCo engines support, and the thread count to use.

    ``threads`` ``None`` means :func:`~landscape_gym.common.threads.default_threads` (all cores, 1 inside a worker).
    """
    threads = check_int(threads, "threads", low=1, optional=True)
    check_callable(make_env, "make_env", "a zero-argument callable returning a gymnasium.Env")
    nthread = default_threads() if threads is None else threads
    env = make_env()
    ok, reason = fast_path_support(env)
    if not ok:
        env.close()
        raise ValueError(f"The {engine} does not support this env: {reason}")
    return env, nthread
