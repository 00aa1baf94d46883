"""Open-loop trajectory optimization on any Gymnasium env (§3.1, §5, §5.1, §9.1–9.2 of the paper).

Holds:

- :func:`frame_skip_for`: the MuJoCo ``frame_skip`` that gives a control rate (the paper uses 20 Hz: Hopper,
  Walker2d: 25; HalfCheetah: 5; Humanoid: 17, i.e. 19.6 Hz, because its timestep is 3 ms).
- :func:`make_env` / :class:`EnvFactory`: a MuJoCo v5 (or any registered) env at a given control rate, wrapped
  in :class:`~landscape_gym.wrappers.DeterministicReset` so every episode starts from the same state.
  :class:`EnvFactory` is the picklable zero-argument form that objectives and worker processes call.
- :func:`check_fixed_initial_state`: refuses an env whose initial state depends on the reset seed.
- :class:`TrajectoryObjective`: a parameter vector is an open-loop sequence of ``H`` control steps (raw
  actions, PD targets, or Catmull-Rom knots expanded to ``H`` actions); its value is the episode return
  (``sense="max"``) with the env's termination and whatever reward reformulations its wrappers apply. ``K``
  sequences are scored per call: by :class:`~landscape_gym.rollout.EnvPool` (any env), or by the threaded
  ``mujoco.rollout`` path of :mod:`landscape_gym.objectives.mujoco_fast` for the envs it supports.

Parameter layout: time-major, ``x.reshape(H, action_dim)`` (or ``(n_knots, action_dim)`` for splines), so
``x[t * action_dim + j]`` is action ``j`` at step ``t``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.objectives.base import Objective
from landscape_gym.rollout import EnvPool, RolloutResult
from landscape_gym.splines import catmull_rom_matrix

__all__ = [
    "BACKENDS",
    "PAPER_CONTROL_HZ",
    "PARAMETERIZATIONS",
    "EnvFactory",
    "TrajectoryObjective",
    "check_fixed_initial_state",
    "frame_skip_for",
    "make_env",
]

logger = logging.getLogger(__name__)

PAPER_CONTROL_HZ = 20.0
PARAMETERIZATIONS: tuple[str, ...] = ("actions", "pd", "spline", "pd_spline")
BACKENDS: tuple[str, ...] = ("auto", "generic", "mujoco")

_TIMESTEPS: dict[str, float] = {}


def _model_timestep(env_id: str, **kwargs: Any) -> float:
    """The physics timestep of a registered MuJoCo env (``model.opt.timestep``), cached per env id."""
    key = env_id if not kwargs.get("xml_file") else f"{env_id}:{kwargs['xml_file']}"
    if key not in _TIMESTEPS:
        extra = {"xml_file": kwargs["xml_file"]} if kwargs.get("xml_file") else {}
        env = gym.make(env_id, **extra)
        try:
            model = getattr(env.unwrapped, "model", None)
            if model is None:
                raise ValueError(
                    f"`control_hz` needs a MuJoCo env (its rate is set through `frame_skip`); {env_id!r} is "
                    f"{type(env.unwrapped).__name__}. Give `control_hz=None` and the env's own step."
                )
            _TIMESTEPS[key] = float(model.opt.timestep)
        finally:
            env.close()
    return _TIMESTEPS[key]


def frame_skip_for(timestep: float, control_hz: float, rtol: float = 0.05) -> int:
    """``round(1 / (control_hz · timestep))``: physics substeps per control step.

    The rate actually obtained is ``1 / (frame_skip · timestep)``; it must lie within ``rtol`` of the request.

    >>> frame_skip_for(0.002, 20)   # Hopper-v5, Walker2d-v5
    25
    >>> frame_skip_for(0.01, 20)    # HalfCheetah-v5
    5
    >>> frame_skip_for(0.003, 20)   # Humanoid-v5: 1 / (17 · 3 ms) = 19.6 Hz
    17
    """
    if not (isinstance(control_hz, int | float) and math.isfinite(control_hz) and control_hz > 0):
        raise ValueError(f"`control_hz` should be a number > 0. Received {control_hz!r}")
    if not timestep > 0:
        raise ValueError(f"`timestep` should be > 0. Received {timestep!r}")
    fs = max(1, int(round(1.0 / (float(control_hz) * float(timestep)))))
    actual = 1.0 / (fs * timestep)
    if abs(actual - control_hz) > rtol * control_hz:
        raise ValueError(
            f"`control_hz`={control_hz} cannot be reached with timestep {timestep} s: the nearest frame_skip {fs} "
            f"gives {actual:.4g} Hz. Choose a rate whose period is a multiple of the timestep"
        )
    return fs


def make_env(
    env_id: str,
    *,
    control_hz: float | None = None,
    deterministic: bool = True,
    seed: int = 0,
    max_episode_steps: int | None = None,
    **kwargs: Any,
) -> gym.Env:
    """``gym.make(env_id)`` at a control rate, started from a fixed state.

    ``control_hz`` (MuJoCo envs only) sets ``frame_skip`` by :func:`frame_skip_for`; ``deterministic`` wraps
    the env in :class:`~landscape_gym.wrappers.DeterministicReset` with ``seed`` and, where the env has a reset
    noise scale, ``zero_reset_noise=True`` (the nominal initial pose, as the paper's §9.4 "removed the initial
    state randomization"). Other keyword arguments go to ``gym.make``.

    Example:
        >>> env = make_env("Hopper-v5", control_hz=20)
        >>> env.unwrapped.frame_skip, env.unwrapped.dt
        (25, 0.05)
        >>> obs, _ = env.reset()
        >>> obs[:3]
        array([1.25, 0.  , 0.  ])
    """
    if not isinstance(env_id, str):
        raise TypeError(f"`env_id` should be a registered env id string. Received {env_id!r}")
    if control_hz is not None:
        if "frame_skip" in kwargs:
            raise ValueError("Give `control_hz` or `frame_skip`, not both")
        kwargs["frame_skip"] = frame_skip_for(_model_timestep(env_id, **kwargs), control_hz)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = int(max_episode_steps)
    env = gym.make(env_id, **kwargs)
    if deterministic:
        from landscape_gym.wrappers import DeterministicReset

        unwrapped = env.unwrapped
        has_noise = any(hasattr(unwrapped, n) for n in ("_reset_noise_scale", "reset_noise_scale"))
        env = DeterministicReset(env, seed=int(seed), zero_reset_noise=has_noise)
    return env


@dataclass(frozen=True)
class EnvFactory:
    """A picklable zero-argument env factory: :func:`make_env` with fixed arguments, optionally PD-wrapped.

    ``pd`` (a dict of :class:`~landscape_gym.wrappers.TargetStateActions` arguments) makes the actions target
    joint positions; the PD wrapper is innermost, as the wrappers' recommended order says.
    """

    env_id: str
    control_hz: float | None = None
    seed: int = 0
    max_episode_steps: int | None = None
    pd: Mapping[str, Any] | None = None
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __call__(self) -> gym.Env:
        env = make_env(
            self.env_id,
            control_hz=self.control_hz,
            deterministic=self.pd is None,
            seed=self.seed,
            max_episode_steps=self.max_episode_steps,
            **dict(self.kwargs),
        )
        if self.pd is None:
            return env
        from landscape_gym.wrappers import DeterministicReset, TargetStateActions

        env = TargetStateActions(env, **dict(self.pd))
        unwrapped = env.unwrapped
        has_noise = any(hasattr(unwrapped, n) for n in ("_reset_noise_scale", "reset_noise_scale"))
        return DeterministicReset(env, seed=self.seed, zero_reset_noise=has_noise)


def _obs_vector(env: gym.Env, obs: Any) -> np.ndarray:
    return np.asarray(gym.spaces.flatten(env.observation_space, obs), dtype=np.float64)


def check_fixed_initial_state(env: gym.Env, seed: int = 0) -> None:
    """Raise ``ValueError`` unless ``env`` starts every episode from the same state.

    Two resets with the same seed must give the same observation; resets with different seeds must too, unless
    the env is wrapped in :class:`~landscape_gym.wrappers.DeterministicReset` (which ignores the caller's seed).
    A trajectory is an open-loop plan from one initial state (§3.1, §9): with a random initial state the same
    action sequence would have many values.
    """
    from landscape_gym.wrappers import DeterministicReset
    from landscape_gym.wrappers._utils import find_inner_wrapper

    a = _obs_vector(env, env.reset(seed=seed)[0])
    b = _obs_vector(env, env.reset(seed=seed)[0])
    name = getattr(env.spec, "id", None) or type(env.unwrapped).__name__
    if not np.array_equal(a, b):
        raise ValueError(
            f"The env {name!r} does not repeat its initial state for the same reset seed; a trajectory needs a "
            "fixed initial state. Wrap it in landscape_gym.wrappers.DeterministicReset(env, zero_reset_noise=True) "
            "and remove other sources of randomness"
        )
    c = _obs_vector(env, env.reset(seed=seed + 1)[0])
    if not np.array_equal(a, c) and find_inner_wrapper(env, DeterministicReset) is None:
        raise ValueError(
            f"The env {name!r} has no fixed initial state: resets with different seeds start from different "
            "states. Wrap it in landscape_gym.wrappers.DeterministicReset(env, zero_reset_noise=True), or build it "
            "with landscape_gym.objectives.trajectory.make_env(env_id, control_hz=...)"
        )


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"`{name}` should be an integer >= 1. Received {value!r}")
    return int(value)


class TrajectoryObjective(Objective):
    """The return of an open-loop action sequence from a fixed initial state; ``K`` sequences per call.

    Args:
        make_env: a registered env id (built by :func:`make_env` at ``control_hz``, with a time limit at the
            horizon) or a zero-argument callable returning an env with a fixed initial state.
        horizon_steps: the number of control steps ``H``; or give ``horizon_s`` (seconds, rounded to steps).
        control_hz: the control rate (env ids of MuJoCo envs only; the paper uses 20 Hz). ``None`` keeps the
            env's own rate. With a callable it is only used to convert ``horizon_s`` for envs without ``dt``.
        parameterization: ``"actions"`` (raw actions), ``"pd"`` (target joint positions through
            :class:`~landscape_gym.wrappers.TargetStateActions`), ``"spline"`` (``n_knots`` Catmull-Rom knots of
            the actions, §5.1) or ``"pd_spline"`` (knots of PD targets, §9.2).
        n_knots: knots of the spline parameterizations, in ``[2, H]``.
        pd_kwargs: arguments of :class:`~landscape_gym.wrappers.TargetStateActions` (``kp``, ``kd``, ...).
        center: the sequence a landscape is drawn around, shape ``(dim,)``; default zeros.
        backend: ``"auto"`` (the ``mujoco.rollout`` path where supported, else the generic one, with the reason
            logged), ``"generic"`` (:class:`~landscape_gym.rollout.EnvPool`) or ``"mujoco"`` (fast path or error).
        threads: threads of the fast path (default: all cores).
        seed: the reset seed.
        clip_actions: clip actions to the action space before stepping (both backends do it the same way).
        env_kwargs: extra ``gym.make`` arguments when ``make_env`` is an id.

    ``simulated_steps`` counts the control steps of all evaluated episodes (up to termination), the same on
    both backends, so CMA-ES budgets in simulated steps do not depend on the backend.

    Example:
        >>> import numpy as np
        >>> f = TrajectoryObjective("HalfCheetah-v5", horizon_s=1.0, control_hz=20)
        >>> f.horizon_steps, f.dim, f.sense, f.backend
        (20, 120, 'max', 'mujoco')
        >>> f(np.zeros((2, f.dim))).round(6).tolist(), f.simulated_steps
        ([-0.276748, -0.276748], 40)
    """

    def __init__(
        self,
        make_env: str | Callable[[], gym.Env],
        *,
        horizon_steps: int | None = None,
        horizon_s: float | None = None,
        control_hz: float | None = None,
        parameterization: str = "actions",
        n_knots: int | None = None,
        pd_kwargs: Mapping[str, Any] | None = None,
        center: np.ndarray | None = None,
        backend: str = "auto",
        threads: int | None = None,
        seed: int = 0,
        clip_actions: bool = False,
        env_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        if parameterization not in PARAMETERIZATIONS:
            raise ValueError(f"`parameterization` should be one of {PARAMETERIZATIONS}. Received {parameterization!r}")
        if backend not in BACKENDS:
            raise ValueError(f"`backend` should be one of {BACKENDS}. Received {backend!r}")
        if (horizon_steps is None) == (horizon_s is None):
            raise ValueError(
                f"Give exactly one of `horizon_steps` and `horizon_s`. Received {horizon_steps!r} and {horizon_s!r}"
            )
        if horizon_steps is not None:
            horizon_steps = _positive_int(horizon_steps, "horizon_steps")
        elif not (isinstance(horizon_s, int | float) and math.isfinite(horizon_s) and horizon_s > 0):
            raise ValueError(f"`horizon_s` should be a number > 0. Received {horizon_s!r}")
        spline = parameterization in ("spline", "pd_spline")
        if n_knots is not None and not spline:
            raise ValueError(
                f"`n_knots` is used only with parameterization 'spline' or 'pd_spline'. Received {n_knots!r} "
                f"with {parameterization!r}"
            )
        if spline and n_knots is None:
            raise ValueError(f"`n_knots` is required with parameterization {parameterization!r}")
        if threads is not None:
            threads = _positive_int(threads, "threads")
        pd = parameterization in ("pd", "pd_spline")

        self.env_id: str | None = make_env if isinstance(make_env, str) else getattr(
            getattr(make_env, "spec", None), "id", None
        )
        if isinstance(make_env, str):
            # Time limit: one of the env's own is replaced by the horizon (truncation at H), set below.
            factory: Callable[[], gym.Env] = EnvFactory(
                make_env, control_hz=control_hz, seed=int(seed), pd=dict(pd_kwargs or {}) if pd else None,
                kwargs=dict(env_kwargs or {}),
            )
        elif callable(make_env):
            if env_kwargs:
                raise ValueError("`env_kwargs` is used only when `make_env` is an env id")
            factory = make_env if not pd else _PDWrapped(make_env, dict(pd_kwargs or {}))
        else:
            raise TypeError(
                f"`make_env` should be an env id or a callable returning a gymnasium.Env. Received {make_env!r}"
            )

        probe = factory()
        try:
            if not isinstance(probe, gym.Env):
                raise TypeError(f"`make_env` should return a gymnasium.Env. It returned {type(probe).__name__}")
            space = probe.action_space
            if not isinstance(space, gym.spaces.Box):
                raise TypeError(
                    f"TrajectoryObjective needs a continuous (Box) action space; the env has {type(space).__name__} "
                    f"{space}. Discrete action sequences cannot be perturbed continuously"
                )
            dt = getattr(probe.unwrapped, "dt", None)
            if dt is None and control_hz is not None:
                dt = 1.0 / float(control_hz)
            elif dt is not None and control_hz is not None and not isinstance(make_env, str):
                if abs(float(dt) * float(control_hz) - 1.0) > 1e-6:
                    raise ValueError(
                        f"`control_hz`={control_hz} does not match the env's control step dt={dt} s; build the env "
                        "at that rate with make_env(env_id, control_hz=...)"
                    )
            if horizon_s is not None:
                if dt is None:
                    raise ValueError("`horizon_s` needs an env with `dt` or a `control_hz`; give `horizon_steps`")
                horizon_steps = max(1, int(round(float(horizon_s) / float(dt))))
            assert horizon_steps is not None
            check_fixed_initial_state(probe, seed=int(seed))
        finally:
            probe.close()
        if isinstance(factory, EnvFactory):
            factory = dataclasses.replace(factory, max_episode_steps=horizon_steps)

        self.make_env = factory
        self.horizon_steps = int(horizon_steps)
        self.dt = None if dt is None else float(dt)
        self.parameterization = parameterization
        self.action_shape = tuple(space.shape)
        self.action_dim = int(np.prod(space.shape))
        self.action_low, self.action_high = np.asarray(space.low), np.asarray(space.high)
        self.n_knots = None if n_knots is None else int(n_knots)
        if spline:
            if isinstance(n_knots, bool) or not isinstance(n_knots, int | np.integer):
                raise ValueError(
                    f"`n_knots` should be an integer in [2, horizon_steps={horizon_steps}]. Received {n_knots!r}"
                )
            if not 2 <= n_knots <= self.horizon_steps:
                raise ValueError(
                    f"`n_knots` should be in [2, horizon_steps={self.horizon_steps}]. Received {n_knots}"
                )
            self._spline: np.ndarray | None = catmull_rom_matrix(int(n_knots), self.horizon_steps)
        else:
            self._spline = None
        self.seed = int(seed)
        self.clip_actions = bool(clip_actions)
        self.threads = threads
        self.simulated_steps = 0
        self.last_result: RolloutResult | None = None
        rows = self.n_knots if spline else self.horizon_steps
        dim = int(rows) * self.action_dim
        if center is None:
            center = np.zeros(dim)
        name = f"trajectory:{self.env_id or type(self).__name__}:{parameterization}:H{self.horizon_steps}"
        super().__init__(dim=dim, center=center, sense="max", name=name, label="return")

        self._pool: EnvPool | None = None
        self._fast: Any = None
        self.backend, self.backend_reason = self._select_backend(backend)

    # -- backend -------------------------------------------------------------------------------------------
    def _select_backend(self, requested: str) -> tuple[str, str]:
        if requested == "generic":
            return "generic", "requested"
        from landscape_gym.objectives import mujoco_fast

        env = self.make_env()
        try:
            ok, reason = mujoco_fast.fast_path_support(env)
        finally:
            env.close()
        if ok:
            return "mujoco", reason
        if requested == "mujoco":
            raise ValueError(f"`backend='mujoco'` is not available for this env: {reason}")
        logger.info("%s takes the generic EnvPool path: %s", self.name, reason)
        return "generic", reason

    def _fast_rollout(self) -> Any:
        """The MuJoCo engine: ``mujoco.rollout`` over whole sequences, or the closed loop for envs that terminate.

        ``mujoco.rollout`` always simulates the full horizon; on Hopper and Walker2d most random sequences fall
        within a few steps, and the closed loop (:class:`~landscape_gym.objectives.mujoco_fast.MujocoClosedLoop`)
        stops stepping a sequence at its termination. Both equal the env to the last bit of the physics.
        """
        # A forked worker inherits the engine unpickled; the engines rebuild their threads there themselves.
        if self._fast is None:
            from landscape_gym.objectives.mujoco_fast import MujocoClosedLoop, MujocoFastRollout, StepReward

            probe = self.make_env()
            try:
                terminates = StepReward.from_env(probe.unwrapped).terminate_when_unhealthy
            finally:
                probe.close()
            if terminates:
                self._fast = MujocoClosedLoop(self.make_env, threads=self.threads)
            else:
                self._fast = MujocoFastRollout(
                    self.make_env, self.horizon_steps, threads=self.threads, seed=self.seed,
                    clip_actions=self.clip_actions,
                )
        return self._fast

    # -- evaluation ----------------------------------------------------------------------------------------
    def actions(self, X: np.ndarray) -> np.ndarray:
        """The ``(K, H, action_dim)`` action sequences of a ``(K, dim)`` batch (spline knots expanded)."""
        X = np.asarray(X, dtype=np.float64)
        k = X.shape[0]
        if self._spline is None:
            return X.reshape(k, self.horizon_steps, self.action_dim)
        knots = X.reshape(k, self.n_knots, self.action_dim)
        return np.einsum("hn,kna->kha", self._spline, knots)

    def rollout(self, X: np.ndarray) -> RolloutResult:
        """Returns, lengths and termination flags of the ``K`` sequences of ``X`` (counted in ``simulated_steps``)."""
        seqs = self.actions(X)
        if self.backend == "mujoco":
            engine = self._fast_rollout()
            if hasattr(engine, "horizon_steps"):  # mujoco.rollout over the whole sequences
                result = engine.rollout(seqs)
            else:  # the closed loop, fed the open-loop actions
                if self.clip_actions:
                    seqs = np.clip(seqs, self.action_low, self.action_high)
                result = engine.rollout(seqs.shape[0], lambda obs, t: seqs[:, t, :], max_steps=self.horizon_steps,
                                        seed=self.seed)
        else:
            if self._pool is None:
                self._pool = EnvPool(self.make_env)
            result = self._pool.rollout(
                seqs.shape[0], lambda obs, t: seqs[:, t, :], max_steps=self.horizon_steps, seed=self.seed,
                clip_actions=self.clip_actions,
            )
        self.simulated_steps += result.steps
        self.last_result = result
        return result

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self.rollout(X).returns

    def metadata(self) -> dict[str, Any]:
        return {
            **super().metadata(),
            "env_id": self.env_id,
            "horizon_steps": self.horizon_steps,
            "horizon_s": None if self.dt is None else self.horizon_steps * self.dt,
            "dt": self.dt,
            "control_hz": None if self.dt is None else 1.0 / self.dt,
            "parameterization": self.parameterization,
            "n_knots": self.n_knots,
            "action_dim": self.action_dim,
            "backend": self.backend,
            "backend_reason": self.backend_reason,
            "seed": self.seed,
            "simulated_steps": int(self.simulated_steps),
        }

    def close(self) -> None:
        """Close the env copies and the fast path's thread pool."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        if self._fast is not None:
            self._fast.close()
            self._fast = None

    def __getstate__(self) -> dict[str, Any]:
        # Env copies and the thread pool are rebuilt lazily in a worker process.
        state = self.__dict__.copy()
        state["_pool"] = None
        state["_fast"] = None
        return state


@dataclass(frozen=True)
class _PDWrapped:
    """A user factory whose env gets :class:`~landscape_gym.wrappers.TargetStateActions` outermost."""

    make_env: Callable[[], gym.Env]
    pd: Mapping[str, Any]

    def __call__(self) -> gym.Env:
        from landscape_gym.wrappers import TargetStateActions

        return TargetStateActions(self.make_env(), **dict(self.pd))
