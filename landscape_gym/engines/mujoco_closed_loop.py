"""The MuJoCo closed-loop engine: a batched controller, every live episode's ``mj_step`` on a pool of threads.

Holds:

- :class:`MujocoClosedLoop`: the :class:`~landscape_gym.engines.protocol.RolloutEngine` that the policy objective
  uses on Hopper, Walker2d and HalfCheetah v5, and the trajectory objective on the envs that terminate
  (it stops stepping an episode at its termination, where ``mujoco.rollout`` would simulate the whole horizon).

Each episode's physics state is a row of ``mjSTATE_INTEGRATION`` (everything ``mj_step`` reads, the solver's
``qacc_warmstart`` included); per control step the controller gets the observations of all rows, and every live
row is loaded into one of ``threads`` ``MjData``, given its control and stepped ``frame_skip`` times
(``mj_step`` releases the GIL, so the threads run in parallel), then its state is saved back. Observations,
rewards and termination are recomputed from the states as the env computes them
(:func:`~landscape_gym.engines.mujoco_model.observations`, :class:`~landscape_gym.engines.mujoco_model.StepReward`);
the results equal :class:`~landscape_gym.engines.env_pool.EnvPool`'s to the last bit of the physics (the test
suite checks returns to 1e-9).

Why not ``mujoco.rollout`` per control step: it takes a warmstart as input but returns only
``mjSTATE_FULLPHYSICS`` states, which exclude ``mjSTATE_WARMSTART``; a rollout cut at every control step would
restart the constraint solver from a different ``qacc_warmstart`` and drift from the env's trajectory.

A forked worker process (the ``"processes"`` backend forks on Linux) inherits the engine: it builds its own
thread pool there, with one physics thread unless ``threads`` was given.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, cast

import gymnasium as gym
import numpy as np

from landscape_gym.common.threads import default_threads
from landscape_gym.engines.mujoco_model import StepReward, observations, supported_env, time_limit
from landscape_gym.engines.protocol import Controller, RolloutResult, check_rollout, episode_seeds

__all__ = ["MujocoClosedLoop"]

_PARTS_PER_THREAD = 4  # rows of a control step are split into this many parts per thread


def _state_slices(model: Any) -> tuple[slice, slice, slice] | None:
    """Where ``ctrl``, ``qpos`` and ``qvel`` lie in an ``mjSTATE_INTEGRATION`` row, or None where that cannot be
    relied on.

    The slices are read off the sizes of the components in the order of their ``mjtState`` bits (time, qpos, qvel,
    act, ..., ctrl), then checked on a probe: a state written with distinct ``qpos``, ``qvel`` and ``ctrl`` must
    show them there. Where the check fails (a component this layout does not know, e.g. a model with delays whose
    ``mjSTATE_HISTORY`` is not empty), the engine reads and writes them through ``MjData`` row by row instead.
    """
    import mujoco

    spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)

    def part(bit: int) -> slice:
        start = mujoco.mj_stateSize(model, spec & (bit - 1))
        return slice(start, start + mujoco.mj_stateSize(model, bit))

    ctrl, qpos, qvel = (part(int(getattr(mujoco.mjtState, f"mjSTATE_{n}"))) for n in ("CTRL", "QPOS", "QVEL"))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    data.qpos[:], data.qvel[:], data.ctrl[:] = (rng.uniform(1, 2, n) for n in (model.nq, model.nv, model.nu))
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    if (np.array_equal(state[ctrl], data.ctrl) and np.array_equal(state[qpos], data.qpos)
            and np.array_equal(state[qvel], data.qvel)):
        return ctrl, qpos, qvel
    return None


class MujocoClosedLoop:
    """Closed-loop rollouts of a supported MuJoCo v5 env: a batched controller, the physics on threads.

    Args:
        make_env: zero-argument factory of the env (initial states are read after its ``reset(seed=...)``).
        threads: physics threads (default: all cores, 1 inside a worker process; 1 steps on the calling thread).

    Example:
        >>> import numpy as np
        >>> from landscape_gym.envs.factory import EnvFactory, deterministic_reset
        >>> loop = MujocoClosedLoop(EnvFactory("Hopper-v5", control_hz=20, wrappers=(deterministic_reset(),)),
        ...                         threads=1)
        >>> res = loop.rollout(2, lambda obs, t: np.zeros((2, 3)), max_steps=10, seed=0)
        >>> res.lengths.tolist(), bool(res.returns[0] == res.returns[1])
        ([10, 10], True)
    """

    def __init__(self, make_env: Callable[[], gym.Env], threads: int | None = None) -> None:
        import mujoco

        env, nthread = supported_env(make_env, threads, "closed-loop MuJoCo engine")
        self.env = env
        # A MujocoEnv (supported_env checked it): model, data and frame_skip are read untyped.
        self.unwrapped = u = cast(Any, env.unwrapped)
        self.model = u.model
        self.frame_skip = int(u.frame_skip)
        self.time_limit = time_limit(env)
        self.rewards = StepReward.from_env(u)
        space = env.action_space
        if space.shape is None:
            raise ValueError(f"`make_env` should make an env with a Box action space. Received {space!r}")
        self.action_shape, self.action_dtype = tuple(space.shape), space.dtype
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state_size = mujoco.mj_stateSize(self.model, self._spec)
        self._slices = _state_slices(self.model)
        self.nthread = nthread
        self._threads_given = threads is not None
        self._owner_pid = os.getpid()  # a forked worker process rechooses its thread count
        self._datas = [mujoco.MjData(self.model)]  # the calling thread's; pool threads make their own
        self._local = threading.local()
        self._threads: ThreadPoolExecutor | None = None
        self._threads_pid = -1  # the process the thread pool belongs to (a forked child needs its own)

    def _pool(self) -> ThreadPoolExecutor | None:
        if self._owner_pid != os.getpid():
            self._owner_pid = os.getpid()
            if not self._threads_given:
                self.nthread = default_threads()  # a forked worker process: the workers share the cores
        if self.nthread == 1:
            return None
        if self._threads is None or self._threads_pid != os.getpid():
            self._threads = ThreadPoolExecutor(max_workers=self.nthread)
            self._threads_pid = os.getpid()
        return self._threads

    def _initial(self, seed: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Integration state, observation, ``qpos`` and ``qvel`` after the env's ``reset(seed=seed)``."""
        import mujoco

        obs, _ = self.env.reset(seed=seed)
        data = self.unwrapped.data
        state = np.empty(self.state_size)
        mujoco.mj_getState(self.model, data, state, self._spec)
        return state, np.asarray(obs, dtype=np.float64).ravel(), np.array(data.qpos), np.array(data.qvel)

    def _step_rows(self, rows: np.ndarray, states: np.ndarray, data: Any, ctrl: np.ndarray | None = None,
                   qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """``frame_skip`` physics steps of each row of ``rows``: three MuJoCo calls per row where the control is
        already in the state; with ``ctrl``, ``qpos``, ``qvel`` (no known state layout) through ``MjData``."""
        import mujoco

        model, spec, fs = self.model, self._spec, self.frame_skip
        if data is None:  # a pool thread: its own MjData
            data = getattr(self._local, "data", None)
            if data is None:
                data = self._local.data = mujoco.MjData(model)
        for i in rows:
            mujoco.mj_setState(model, data, states[i], spec)
            if ctrl is not None:
                data.ctrl[:] = ctrl[i]
            mujoco.mj_step(model, data, nstep=fs)
            mujoco.mj_getState(model, data, states[i], spec)
            if qpos is not None and qvel is not None:
                qpos[i], qvel[i] = data.qpos, data.qvel

    def _step(self, live: np.ndarray, states: np.ndarray, env_actions: np.ndarray, qpos: np.ndarray,
              qvel: np.ndarray) -> None:
        """One control step of the ``live`` rows, on the thread pool where there is one.

        The actions go into the states' ``ctrl`` (what ``data.ctrl[:] = action`` of the env sets; ``mj_setState``
        loads it), and ``qpos``/``qvel`` are read back from the states, for all rows at once (row by row through
        ``MjData`` where the state's layout is not known)."""
        if self._slices is not None:
            at_ctrl, at_qpos, at_qvel = self._slices
            states[live, at_ctrl] = env_actions[live].reshape(live.size, -1)
            extra: tuple[Any, ...] = ()
        else:
            extra = (env_actions, qpos, qvel)
        pool = self._pool()
        if pool is None or live.size < 2:
            self._step_rows(live, states, self._datas[0], *extra)
        else:  # more parts than threads: a thread slowed by another job on its core takes fewer rows
            parts = np.array_split(live, min(_PARTS_PER_THREAD * self.nthread, live.size))
            list(pool.map(lambda part: self._step_rows(part, states, None, *extra), parts))
        if self._slices is not None:
            qpos[live] = states[live, at_qpos]
            qvel[live] = states[live, at_qvel]

    def rollout(self, k: int, act: Controller, max_steps: int, seed: int | Sequence[int | None] | None = 0
                ) -> RolloutResult:
        """Run K episodes side by side (:class:`~landscape_gym.engines.protocol.RolloutEngine`)."""
        k, max_steps = check_rollout(k, max_steps, act)
        seeds = episode_seeds(seed, k)
        initial = {s: self._initial(s) for s in dict.fromkeys(seeds)}
        states, obs, qpos, qvel = (np.stack([initial[s][j] for s in seeds]) for j in range(4))
        u = self.unwrapped
        horizon = max_steps if self.time_limit is None else min(max_steps, self.time_limit)
        returns = np.zeros(k)
        lengths = np.zeros(k, dtype=np.int64)
        terminated = np.zeros(k, dtype=bool)
        alive = np.ones(k, dtype=bool)
        for t in range(horizon):
            actions = np.asarray(act(obs, t), dtype=np.float64).reshape(k, -1)
            env_actions = actions.reshape(k, *self.action_shape).astype(self.action_dtype)  # what env.step gets
            live = np.flatnonzero(alive)
            x_before = qpos[live, 0].copy()
            self._step(live, states, env_actions, qpos, qvel)
            rewards, unhealthy = self.rewards(x_before, qpos[live], qvel[live], env_actions[live])
            returns[live] += rewards
            lengths[live] += 1
            obs[live] = observations(u, qpos[live], qvel[live])
            terminated[live[unhealthy]] = True
            alive[live[unhealthy]] = False
            if not alive.any():
                break
        return RolloutResult(returns=returns, lengths=lengths, terminated=terminated)

    def close(self) -> None:
        """Stop the threads and close the env."""
        threads = getattr(self, "_threads", None)
        if threads is not None:
            if self._threads_pid == os.getpid():
                threads.shutdown()
            self._threads = None
        env = getattr(self, "env", None)
        if env is not None:
            env.close()
            del self.env  # closed: a second close() finds no env
