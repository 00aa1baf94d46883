"""The MuJoCo open-loop engine: whole action sequences in one ``mujoco.rollout`` call on a persistent thread pool.

Holds:

- :class:`MujocoOpenLoop`: the :class:`~landscape_gym.engines.protocol.RolloutEngine` for an
  :class:`~landscape_gym.engines.protocol.OpenLoop` controller on a supported MuJoCo v5 env: ``K`` sequences of
  ``H`` control steps rolled out in one ``mujoco.rollout`` call (``H · frame_skip`` physics steps each, spread
  over threads in C), then the return recomputed from the states exactly as the Gymnasium v5 env computes it
  (:class:`~landscape_gym.engines.mujoco_model.StepReward`). The trajectory objective runs it on the envs that
  never terminate (HalfCheetah, or Hopper/Walker2d with ``terminate_when_unhealthy=False``).

``mujoco.rollout`` starts from the env's full physics state after ``reset`` and its ``qacc_warmstart``; its
physics steps are then bitwise those of the env (the test suite checks returns to 1e-9 against the generic
engine). It always simulates the whole horizon, so an episode that terminates early costs the full sequence.

A forked worker process (the ``"processes"`` backend forks on Linux) inherits the engine: it builds its own
thread pool there (the parent's is kept, never destroyed in the child), with one thread unless ``threads`` was
given.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np

from landscape_gym.common.threads import default_threads
from landscape_gym.engines.mujoco_model import StepReward, supported_env, time_limit
from landscape_gym.engines.protocol import Controller, OpenLoop, RolloutResult, check_rollout, episode_seeds

__all__ = ["MujocoOpenLoop"]

# Rollouts are split over the batch so that the state buffer (K × H·frame_skip × nstate doubles) stays below this.
_MAX_STATE_BYTES = 256 * 2**20
_FORKED_POOLS: list[Any] = []  # thread pools inherited through fork, never destroyed in the child


class MujocoOpenLoop:
    """Batched open-loop rollouts of a supported MuJoCo v5 env through ``mujoco.rollout``.

    Args:
        make_env: zero-argument factory of the env (initial states are read after its ``reset(seed=...)``).
        threads: threads of the persistent pool (default: all cores, 1 inside a worker process; 1 runs on the
            calling thread).

    ``rollout(k, act, max_steps, seed)`` needs ``act`` to be an :class:`~landscape_gym.engines.protocol.OpenLoop`
    (a feedback controller cannot be run ahead of the physics); its ``actions`` are ``(k, H, nu)`` with
    ``H >= max_steps``.

    Example:
        >>> import numpy as np
        >>> from landscape_gym.engines import OpenLoop
        >>> from landscape_gym.envs.factory import make_env
        >>> engine = MujocoOpenLoop(lambda: make_env("Hopper-v5", control_hz=20), threads=1)
        >>> res = engine.rollout(2, OpenLoop(np.zeros((2, 10, 3))), max_steps=10)
        >>> res.lengths.tolist(), bool(res.returns[0] == res.returns[1])
        ([10, 10], True)
    """

    def __init__(self, make_env: Callable[[], gym.Env], threads: int | None = None) -> None:
        import mujoco
        from mujoco import rollout as mj_rollout

        env, nthread = supported_env(make_env, threads, "mujoco.rollout engine")
        self.env = env
        # A MujocoEnv (supported_env checked it): model, data and frame_skip are read untyped.
        self.unwrapped = u = cast(Any, env.unwrapped)
        self.model = u.model
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state_size = mujoco.mj_stateSize(self.model, self._spec)
        self._qpos = slice(
            mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME),
            mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS),
        )
        self._qvel = slice(self._qpos.stop, self._qpos.stop + self.model.nv)
        self.frame_skip = int(u.frame_skip)
        self.time_limit = time_limit(env)
        self.action_dtype = env.action_space.dtype
        self.rewards = StepReward.from_env(u)
        self.nthread = nthread
        self._threads_given = threads is not None
        self._datas = [mujoco.MjData(self.model) for _ in range(nthread)]
        self._pool = mj_rollout.Rollout(nthread=nthread if nthread > 1 else 0)
        self._pool_pid = os.getpid()  # a forked child (the "processes" backend on Linux) needs its own threads

    def _rollout_pool(self) -> Any:
        if self._pool_pid != os.getpid():
            from mujoco import rollout as mj_rollout

            # The parent's pool is kept alive: destroying it here would wait for threads this process lacks.
            _FORKED_POOLS.append(self._pool)
            if not self._threads_given:  # a worker process: the workers share the cores
                self.nthread = default_threads()
                self._datas = self._datas[: self.nthread]
            self._pool = mj_rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
            self._pool_pid = os.getpid()
        return self._pool

    def _initial(self, seeds: list[int | None]) -> tuple[np.ndarray, np.ndarray]:
        """Full physics states and ``qacc_warmstart`` after ``reset(seed=s)``: one row, or one per episode."""
        import mujoco

        rows = {}
        for s in dict.fromkeys(seeds):
            self.env.reset(seed=s)
            state = np.empty(self.state_size)
            mujoco.mj_getState(self.model, self.unwrapped.data, state, self._spec)
            rows[s] = (state, np.array(self.unwrapped.data.qacc_warmstart, dtype=np.float64))
        order = list(rows) if len(rows) == 1 else seeds  # one seed: a single row that every rollout starts from
        return np.stack([rows[s][0] for s in order]), np.stack([rows[s][1] for s in order])

    def _physics(self, ctrl: np.ndarray, states0: np.ndarray, warmstarts: np.ndarray) -> np.ndarray:
        """States at the control-step boundaries, ``(K, H, nstate)``, for per-control-step ``ctrl`` ``(K, H, nu)``."""
        k, h, _ = ctrl.shape
        fs = self.frame_skip
        substeps = np.repeat(ctrl, fs, axis=1)
        per_row = h * fs * self.state_size * 8
        rows = max(1, _MAX_STATE_BYTES // per_row)
        out = np.empty((k, h, self.state_size))
        shared = states0.shape[0] == 1
        for start in range(0, k, rows):
            block = substeps[start : start + rows]
            first = slice(0, 1) if shared else slice(start, start + rows)
            states, _ = self._rollout_pool().rollout(
                self.model, self._datas, states0[first], block, initial_warmstart=warmstarts[first],
            )
            out[start : start + rows] = states[:, fs - 1 :: fs]
        return out

    def rollout(self, k: int, act: Controller, max_steps: int, seed: int | Sequence[int | None] | None = 0
                ) -> RolloutResult:
        """Run the K sequences of ``act`` (an :class:`OpenLoop`); the same result as ``EnvPool.rollout``."""
        k, max_steps = check_rollout(k, max_steps, act)
        if not isinstance(act, OpenLoop):
            raise TypeError(
                "the mujoco.rollout engine runs whole action sequences: `act` should be an OpenLoop controller "
                f"(landscape_gym.engines.OpenLoop). Received {type(act).__name__}; a feedback controller needs "
                "the closed-loop engine (MujocoClosedLoop)"
            )
        nu = self.model.nu
        if act.actions.shape[0] != k or act.actions.shape[1] < max_steps or act.actions.shape[2] != nu:
            raise ValueError(
                f"`actions` should have shape (K={k}, H>={max_steps}, {nu}). Received {act.actions.shape}"
            )
        states0, warmstarts = self._initial(episode_seeds(seed, k))
        h = max_steps if self.time_limit is None else min(max_steps, self.time_limit)
        env_actions = act.actions[:, :h].astype(self.action_dtype)  # what the env's step receives
        ctrl = np.ascontiguousarray(env_actions, dtype=np.float64)
        states = self._physics(ctrl, states0, warmstarts)
        qpos = states[..., self._qpos]
        x_after = qpos[..., 0]
        x_start = np.broadcast_to(states0[:, self._qpos][:, :1], (k, 1))
        x_before = np.concatenate([x_start, x_after[:, :-1]], axis=1)
        rewards, unhealthy = self.rewards(x_before, qpos, states[..., self._qvel], env_actions)
        terminated = np.asarray(unhealthy.any(axis=1))
        lengths = np.where(terminated, np.argmax(unhealthy, axis=1) + 1, h).astype(np.int64)
        alive = np.arange(h)[None, :] < lengths[:, None]
        returns = np.where(alive, rewards, 0.0).sum(axis=1)
        return RolloutResult(returns=returns, lengths=lengths, terminated=terminated)

    def close(self) -> None:
        """Stop the thread pool and close the env."""
        if getattr(self, "_pool", None) is not None:
            if self._pool_pid == os.getpid():  # the threads of a parent's pool are not this process's to stop
                self._pool.close()
            self._pool = None
        env = getattr(self, "env", None)
        if env is not None:
            env.close()
            del self.env  # closed: a second close() finds no env
