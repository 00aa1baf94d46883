"""Which rollout engine an objective runs: chosen once with its reason, created on first use, closed, not pickled.

Holds:

- :data:`ENGINES`: the values of every objective's ``engine=`` argument: ``"auto"`` (a MuJoCo engine where it
  reproduces the env, else the generic one, the reason logged), ``"generic"`` or ``"mujoco"`` (a MuJoCo engine
  or a clear error).
- :class:`EngineChoice`: what an objective holds: the chosen engine's ``name`` (``"generic"`` or ``"mujoco"``),
  the ``reason``, and the engine itself, created on the first :meth:`EngineChoice.get` and released by
  :meth:`EngineChoice.close`. A pickled copy (a worker process of the ``"processes"`` or ``"ray"`` backends of
  :func:`landscape_gym.grid.landscape.evaluate`) leaves the engine behind and builds its own on first use.

Which engine: ``"generic"`` is :class:`~landscape_gym.engines.env_pool.EnvPool` (any env). ``"mujoco"`` is
:class:`~landscape_gym.engines.mujoco_closed_loop.MujocoClosedLoop`, or, for an open-loop controller on an env
that never terminates, :class:`~landscape_gym.engines.mujoco_open_loop.MujocoOpenLoop`: ``mujoco.rollout``
always simulates the full horizon, while on Hopper and Walker2d most random sequences fall within a few steps and
the closed loop stops stepping a sequence at its termination. Both equal the env to the last bit of the physics.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import gymnasium as gym

from landscape_gym.common.validation import check_callable, check_choice, check_int
from landscape_gym.engines.protocol import RolloutEngine

__all__ = ["ENGINES", "EngineChoice"]

logger = logging.getLogger(__name__)

ENGINES: tuple[str, ...] = ("auto", "generic", "mujoco")

_OPEN_LOOP = "mujoco.rollout over whole sequences"
_CLOSED_LOOP = "closed loop, threaded mj_step"


class EngineChoice:
    """The rollout engine of an objective: picked here, built lazily, closed, dropped on pickling.

    Args:
        engine: one of :data:`ENGINES`.
        make_env: the objective's (picklable) env factory; the engine's envs come from it.
        threads: physics threads of a MuJoCo engine (default: all cores, 1 inside a worker process).
        open_loop: the controller ignores observations (an :class:`~landscape_gym.engines.protocol.OpenLoop`), so
            ``mujoco.rollout`` may run whole sequences where the env never terminates.
        probe: an env from ``make_env`` to inspect (default: a fresh one, closed again).
        subject: how the error for ``engine="mujoco"`` names the env (``"this env"``, ``"this eval env"``).
        owner: how the log line names the objective.

    Example:
        >>> import numpy as np
        >>> from landscape_gym.engines import OpenLoop
        >>> from landscape_gym.envs.factory import make_env
        >>> choice = EngineChoice("auto", lambda: make_env("HalfCheetah-v5", control_hz=20), threads=1,
        ...                       open_loop=True)
        >>> choice.name, choice.reason
        ('mujoco', 'mujoco.rollout over whole sequences: the return of HalfCheetahEnv recomputed from the states')
        >>> choice.get().rollout(2, OpenLoop(np.zeros((2, 4, 6))), max_steps=4).lengths.tolist()
        [4, 4]
        >>> choice.close()
    """

    def __init__(self, engine: str, make_env: Callable[[], gym.Env], *, threads: int | None = None,
                 open_loop: bool = False, probe: gym.Env | None = None, subject: str = "this env",
                 owner: str = "the objective") -> None:
        requested = check_choice(engine, "engine", ENGINES)
        self.threads = check_int(threads, "threads", low=1, optional=True)
        self.make_env = check_callable(make_env, "make_env", "a zero-argument callable returning a gymnasium.Env")
        self._engine: RolloutEngine | None = None
        if requested == "generic":
            self.name, self.reason, self._kind = "generic", "requested", "env_pool"
            return
        from landscape_gym.engines.mujoco_model import fast_path_support, terminates

        env = make_env() if probe is None else probe
        try:
            ok, reason = fast_path_support(env)
            stops = ok and terminates(env)
        finally:
            if probe is None:
                env.close()
        if not ok:
            if requested == "mujoco":
                raise ValueError(f"`engine='mujoco'` is not available for {subject}: {reason}")
            logger.info("%s runs on the generic engine (EnvPool): %s", owner, reason)
            self.name, self.reason, self._kind = "generic", reason, "env_pool"
        elif open_loop and not stops:
            self.name, self.reason, self._kind = "mujoco", f"{_OPEN_LOOP}: {reason}", "open_loop"
        else:
            self.name, self.reason, self._kind = "mujoco", f"{_CLOSED_LOOP}: {reason}", "closed_loop"

    def get(self) -> RolloutEngine:
        """The engine, built on the first call (a forked worker inherits it; the engines handle that)."""
        if self._engine is None:
            if self._kind == "env_pool":
                from landscape_gym.engines.env_pool import EnvPool

                self._engine = EnvPool(self.make_env)
            elif self._kind == "open_loop":
                from landscape_gym.engines.mujoco_open_loop import MujocoOpenLoop

                self._engine = MujocoOpenLoop(self.make_env, threads=self.threads)
            else:
                from landscape_gym.engines.mujoco_closed_loop import MujocoClosedLoop

                self._engine = MujocoClosedLoop(self.make_env, threads=self.threads)
        return self._engine

    def close(self) -> None:
        """Close the engine's envs and threads (a later :meth:`get` builds a new one)."""
        if self._engine is not None:
            self._engine.close()
            self._engine = None

    def __getstate__(self) -> dict[str, Any]:
        # Env copies and threads stay in this process; a worker builds its own engine on first use.
        return {**self.__dict__, "_engine": None}

    def __repr__(self) -> str:
        return f"EngineChoice(name={self.name!r}, reason={self.reason!r})"
