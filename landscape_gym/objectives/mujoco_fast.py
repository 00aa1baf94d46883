"""The fast path of trajectory evaluation: ``mujoco.rollout`` on a persistent thread pool.

Holds:

- :func:`fast_path_support`: whether an env's return can be recomputed from its rolled-out states, and why not.
- :class:`MujocoFastRollout`: ``K`` open-loop sequences of ``H`` control steps rolled out in one
  ``mujoco.rollout`` call (``H · frame_skip`` physics steps each, spread over threads in C), then the return
  recomputed from the states exactly as the Gymnasium v5 env computes it.

What "exactly" means. For Hopper-v5, Walker2d-v5 and HalfCheetah-v5 the env's ``step`` is
``data.ctrl[:] = action; mj_step(nstep=frame_skip)`` followed by a reward that depends only on the states at the
control-step boundaries and the action:

- forward reward ``w_f · (x_after − x_before) / dt`` with ``x = qpos[0]`` and ``dt = timestep · frame_skip``;
- control cost ``w_c · Σ action²``, computed on the action as the env receives it (``float32``, the action
  space's dtype, which :class:`~landscape_gym.rollout.EnvPool` casts to), hence in ``float32`` arithmetic;
- healthy reward and termination (Hopper, Walker2d): ``min < qpos[1] < max`` (height), the torso angle
  ``qpos[2]`` and, for Hopper, every entry of ``(qpos, qvel)[2:]``, inside open intervals; an episode ends at the
  first unhealthy state, its terminal step included;
- truncation at the horizon, or earlier at the env's ``TimeLimit``.

``mujoco.rollout`` starts from the env's full physics state after ``reset`` and its ``qacc_warmstart``; its
physics steps are then bitwise those of the env (the test suite checks returns to 1e-9 against the generic path).

Not supported (they take the generic path, the reason logged by the objective):

- Humanoid-v5: its forward reward uses the mass centre from ``xipos`` of the last substep's kinematics and its
  contact cost ``cfrc_ext`` from ``mj_rnePostConstraint``; ``mujoco.rollout`` returns neither, and recomputing
  them from the states would miss the solver warmstart, so equality to 1e-9 is not guaranteed.
- Any wrapper other than ``TimeLimit``, ``OrderEnforcing``, ``PassiveEnvChecker`` and ``DeterministicReset``
  (reward reformulations, termination, PD actions: a PD controller closes the loop every physics substep).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.rollout import RolloutResult

__all__ = ["SUPPORTED_ENVS", "MujocoFastRollout", "fast_path_support"]

SUPPORTED_ENVS: tuple[str, ...] = ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5")

# Rollouts are split over the batch so that the state buffer (K × H·frame_skip × nstate doubles) stays below this.
_MAX_STATE_BYTES = 256 * 2**20


def _env_kinds() -> dict[type, str]:
    from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
    from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
    from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv

    return {HopperEnv: "hopper", Walker2dEnv: "walker2d", HalfCheetahEnv: "half_cheetah"}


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
    """``(True, what)`` if :class:`MujocoFastRollout` reproduces ``env``'s returns, else ``(False, why not)``."""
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
    return True, f"mujoco.rollout with the return of {cls.__name__} recomputed from the states"


class MujocoFastRollout:
    """Batched open-loop rollouts of a supported MuJoCo v5 env through ``mujoco.rollout``.

    Args:
        make_env: zero-argument factory of the env (its initial state is read after ``reset(seed=seed)``).
        horizon_steps: control steps ``H`` per sequence.
        threads: threads of the persistent pool (default: all cores; 1 runs on the calling thread).
        seed: the reset seed.
        clip_actions: clip actions to the action space first (as ``EnvPool.rollout(clip_actions=True)``).

    Example:
        >>> import numpy as np
        >>> from landscape_gym.objectives.trajectory import make_env
        >>> fast = MujocoFastRollout(lambda: make_env("Hopper-v5", control_hz=20), horizon_steps=10, threads=1)
        >>> res = fast.rollout(np.zeros((2, 10, 3)))
        >>> res.lengths.tolist(), bool(res.returns[0] == res.returns[1])
        ([10, 10], True)
    """

    def __init__(
        self,
        make_env: Callable[[], gym.Env],
        horizon_steps: int,
        threads: int | None = None,
        seed: int = 0,
        clip_actions: bool = False,
    ) -> None:
        import mujoco
        from mujoco import rollout as mj_rollout

        if isinstance(horizon_steps, bool) or not isinstance(horizon_steps, int | np.integer) or horizon_steps < 1:
            raise ValueError(f"`horizon_steps` should be an integer >= 1. Received {horizon_steps!r}")
        nthread = (os.cpu_count() or 1) if threads is None else int(threads)
        if nthread < 1:
            raise ValueError(f"`threads` should be >= 1. Received {threads}")
        env = make_env()
        ok, reason = fast_path_support(env)
        if not ok:
            env.close()
            raise ValueError(f"The mujoco.rollout path does not support this env: {reason}")
        self.env = env
        u = env.unwrapped
        self.kind = _env_kinds()[type(u)]
        self.model = u.model
        env.reset(seed=int(seed))
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.initial_state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, u.data, self.initial_state, spec)
        self.initial_warmstart = np.array(u.data.qacc_warmstart, dtype=np.float64)
        self._qpos = slice(
            mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME),
            mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS),
        )
        self._qvel = slice(self._qpos.stop, self._qpos.stop + self.model.nv)
        self.frame_skip = int(u.frame_skip)
        self.dt = u.dt
        limit = None
        for wrapper in _wrappers(env):
            if isinstance(wrapper, gym.wrappers.TimeLimit):
                m = int(wrapper._max_episode_steps)
                limit = m if limit is None else min(limit, m)
        self.horizon_steps = int(horizon_steps) if limit is None else min(int(horizon_steps), limit)
        self.requested_horizon = int(horizon_steps)
        space = env.action_space
        self.action_low, self.action_high, self.action_dtype = space.low, space.high, space.dtype
        self.action_shape = tuple(space.shape)
        self.clip_actions = bool(clip_actions)
        self.forward_reward_weight = u._forward_reward_weight
        self.ctrl_cost_weight = u._ctrl_cost_weight
        if self.kind in ("hopper", "walker2d"):
            self.healthy_reward = u._healthy_reward
            self.terminate_when_unhealthy = bool(u._terminate_when_unhealthy)
            self.healthy_z_range = u._healthy_z_range
            self.healthy_angle_range = u._healthy_angle_range
            self.healthy_state_range = getattr(u, "_healthy_state_range", None) if self.kind == "hopper" else None
        self.nthread = nthread
        self._datas = [mujoco.MjData(self.model) for _ in range(nthread)]
        self._pool = mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0)

    def _physics(self, ctrl: np.ndarray) -> np.ndarray:
        """States at the control-step boundaries, ``(K, H, nstate)``, for per-control-step ``ctrl`` ``(K, H, nu)``."""
        k, h, _ = ctrl.shape
        fs = self.frame_skip
        substeps = np.repeat(ctrl, fs, axis=1)
        per_row = h * fs * self.initial_state.size * 8
        rows = max(1, _MAX_STATE_BYTES // per_row)
        out = np.empty((k, h, self.initial_state.size))
        for start in range(0, k, rows):
            block = substeps[start : start + rows]
            states, _ = self._pool.rollout(
                self.model,
                self._datas,
                self.initial_state[None],
                block,
                initial_warmstart=self.initial_warmstart[None],
            )
            out[start : start + rows] = states[:, fs - 1 :: fs]
        return out

    def rollout(self, actions: np.ndarray) -> RolloutResult:
        """Roll out ``actions`` of shape ``(K, H, action_dim)``; the same result as ``EnvPool.rollout``."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 3 or actions.shape[1] != self.requested_horizon or actions.shape[2] != self.model.nu:
            raise ValueError(
                f"`actions` should have shape (K, {self.requested_horizon}, {self.model.nu}). Received {actions.shape}"
            )
        actions = actions[:, : self.horizon_steps]
        if self.clip_actions:
            actions = np.clip(actions, self.action_low, self.action_high)
        env_actions = actions.astype(self.action_dtype)  # what the env's step receives
        ctrl = np.ascontiguousarray(env_actions, dtype=np.float64)
        states = self._physics(ctrl)
        k, h = ctrl.shape[:2]
        qpos = states[..., self._qpos]
        x_after = qpos[..., 0]
        x_before = np.concatenate([np.full((k, 1), self.initial_state[self._qpos][0]), x_after[:, :-1]], axis=1)
        x_velocity = (x_after - x_before) / self.dt
        forward_reward = self.forward_reward_weight * x_velocity
        ctrl_cost = self.ctrl_cost_weight * np.sum(np.square(env_actions), axis=-1)
        if self.kind == "half_cheetah":
            rewards = forward_reward - ctrl_cost
            unhealthy = np.zeros((k, h), dtype=bool)
        else:
            z, angle = qpos[..., 1], qpos[..., 2]
            (min_z, max_z), (min_a, max_a) = self.healthy_z_range, self.healthy_angle_range
            healthy = (min_z < z) & (z < max_z) & (min_a < angle) & (angle < max_a)
            if self.healthy_state_range is not None:
                lo, hi = self.healthy_state_range
                state = np.concatenate([qpos, states[..., self._qvel]], axis=-1)[..., 2:]
                healthy &= np.all((lo < state) & (state < hi), axis=-1)
            rewards = (forward_reward + healthy * self.healthy_reward) - ctrl_cost
            unhealthy = ~healthy if self.terminate_when_unhealthy else np.zeros((k, h), dtype=bool)
        terminated = unhealthy.any(axis=1)
        lengths = np.where(terminated, np.argmax(unhealthy, axis=1) + 1, h).astype(np.int64)
        alive = np.arange(h)[None, :] < lengths[:, None]
        returns = np.where(alive, rewards, 0.0).sum(axis=1)
        return RolloutResult(returns=returns, lengths=lengths, terminated=terminated)

    def close(self) -> None:
        """Stop the thread pool and close the env."""
        if getattr(self, "_pool", None) is not None:
            self._pool.close()
            self._pool = None
        if getattr(self, "env", None) is not None:
            self.env.close()
            self.env = None
