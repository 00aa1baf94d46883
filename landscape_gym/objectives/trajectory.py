"""Open-loop trajectory optimization on any Gymnasium env (§3.1, §5, §5.1, §9.1–9.2 of the paper).

Holds:

- :data:`PAPER_CONTROL_HZ`, :data:`PARAMETERIZATIONS`: the paper's control rate (20 Hz: Hopper, Walker2d
  ``frame_skip`` 25; HalfCheetah 5; Humanoid 17, i.e. 19.6 Hz, because its timestep is 3 ms; see
  :func:`landscape_gym.envs.factory.frame_skip_for`) and the ways a parameter vector describes a sequence.
- :func:`check_fixed_initial_state`: refuses an env whose initial state depends on the reset seed.
- :data:`PD_KWARGS`: the arguments ``pd_kwargs`` may hold (those of
  :class:`~landscape_gym.wrappers.TargetStateActions`).
- :class:`TrajectoryObjective`: a parameter vector is an open-loop sequence of ``H`` control steps (raw
  actions, PD targets, or Catmull-Rom knots expanded to ``H`` actions); its value is the episode return
  (``sense="max"``) with the env's termination and whatever reward reformulations its wrappers apply. ``K``
  sequences are scored per call, as one :class:`~landscape_gym.engines.protocol.OpenLoop` controller, by the
  engine :class:`~landscape_gym.engines.selection.EngineChoice` picks: the generic
  :class:`~landscape_gym.engines.env_pool.EnvPool` (any env), or, for the envs they support, ``mujoco.rollout``
  over whole sequences (:class:`~landscape_gym.engines.mujoco_open_loop.MujocoOpenLoop`) or the threaded
  closed loop for envs that terminate (:class:`~landscape_gym.engines.mujoco_closed_loop.MujocoClosedLoop`).

An env id is made by :class:`~landscape_gym.envs.factory.EnvFactory` at ``control_hz``, with a time limit at the
horizon and the wrapper stack, innermost first: ``TargetStateActions`` (the PD parameterizations), then
``DeterministicReset`` (with zero reset noise where the env has it).

Parameter layout: time-major, ``x.reshape(H, action_dim)`` (or ``(n_knots, action_dim)`` for splines), so
``x[t * action_dim + j]`` is action ``j`` at step ``t``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.common.validation import check_bool, check_choice, check_int, check_mapping, check_number, check_seed
from landscape_gym.engines import ENGINES, EngineChoice, OpenLoop, RolloutEngine, RolloutResult
from landscape_gym.envs.factory import (
    EnvFactory,
    WrapperSpec,
    as_env_factory,
    build_env,
    describe_env_factory,
    deterministic_reset,
    horizon_in_steps,
)
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.diagnostics import POINT_STATISTICS, point_statistics
from landscape_gym.objectives.splines import catmull_rom_matrix

__all__ = [
    "PAPER_CONTROL_HZ",
    "PARAMETERIZATIONS",
    "PD_KWARGS",
    "TrajectoryObjective",
    "check_fixed_initial_state",
]

PAPER_CONTROL_HZ = 20.0
PARAMETERIZATIONS: tuple[str, ...] = ("actions", "pd", "spline", "pd_spline")

_PD_WRAPPER = "landscape_gym.wrappers:TargetStateActions"
PD_KWARGS: tuple[str, ...] = ("kp", "kd", "update", "env_action", "target_low", "target_high")
"""The keyword arguments of :class:`~landscape_gym.wrappers.TargetStateActions` besides ``env``."""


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

    seed = check_seed(seed)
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
            "with landscape_gym.envs.factory.make_env(env_id, control_hz=...)"
        )


def _env_factory(make_env: Any, control_hz: float | None, pd: Mapping[str, Any] | None,
                 env_kwargs: Mapping[str, Any] | None, seed: int) -> Callable[[], gym.Env]:
    """The objective's env factory: an id at ``control_hz`` from a fixed state, or the user's factory as given.

    ``pd`` (the PD parameterizations) adds :class:`~landscape_gym.wrappers.TargetStateActions`: innermost, under
    ``DeterministicReset``, for an id; outermost for a user factory.
    """
    pd_spec = None if pd is None else WrapperSpec(_PD_WRAPPER, pd)
    if isinstance(make_env, str):
        stack = (deterministic_reset(seed),) if pd_spec is None else (pd_spec, deterministic_reset(seed))
        return EnvFactory(make_env, kwargs=dict(env_kwargs or {}), control_hz=control_hz, wrappers=stack)
    if env_kwargs:
        raise ValueError("`env_kwargs` is used only when `make_env` is an env id")
    factory = as_env_factory(make_env, name="make_env")
    if pd_spec is None:
        return factory
    if isinstance(factory, EnvFactory):
        return factory.wrapped(pd_spec)
    return EnvFactory(base=factory, wrappers=(pd_spec,))


def _inspect(probe: Any, *, control_hz: float | None, own_env: bool, horizon_steps: int | None,
             horizon_s: float | None, seed: int) -> tuple[gym.spaces.Box, float | None, int]:
    """The action space, control step ``dt`` and horizon in steps of a probe env; refuses what cannot be used."""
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
    elif dt is not None and control_hz is not None and not own_env and abs(float(dt) * control_hz - 1.0) > 1e-6:
        raise ValueError(
            f"`control_hz`={control_hz} does not match the env's control step dt={dt} s; build the env "
            "at that rate with make_env(env_id, control_hz=...)"
        )
    if horizon_s is not None:
        if dt is None:
            raise ValueError("`horizon_s` needs an env with `dt` or a `control_hz`; give `horizon_steps`")
        horizon_steps = horizon_in_steps(horizon_s, float(dt))
    assert horizon_steps is not None
    check_fixed_initial_state(probe, seed=seed)
    return space, None if dt is None else float(dt), int(horizon_steps)


def _check_horizon(horizon_steps: Any, horizon_s: Any) -> tuple[int | None, float | None]:
    """Exactly one of ``horizon_steps`` (an int >= 1) and ``horizon_s`` (seconds > 0)."""
    if (horizon_steps is None) == (horizon_s is None):
        raise ValueError(
            f"Give exactly one of `horizon_steps` and `horizon_s`. Received {horizon_steps!r} and {horizon_s!r}"
        )
    if horizon_steps is not None:
        return check_int(horizon_steps, "horizon_steps", low=1), None
    return None, check_number(horizon_s, "horizon_s", low=0, low_open=True)


def _check_knots(n_knots: Any, parameterization: str) -> bool:
    """``n_knots`` is given exactly with the spline parameterizations; True for those."""
    spline = parameterization in ("spline", "pd_spline")
    if n_knots is not None and not spline:
        raise ValueError(
            f"`n_knots` is used only with parameterization 'spline' or 'pd_spline'. Received {n_knots!r} "
            f"with {parameterization!r}"
        )
    if spline and n_knots is None:
        raise ValueError(f"`n_knots` is required with parameterization {parameterization!r}")
    return spline


class TrajectoryObjective(Objective):
    """The return of an open-loop action sequence from a fixed initial state; ``K`` sequences per call.

    Args:
        make_env: a registered env id (made at ``control_hz``, with a time limit at the horizon, from a fixed
            initial state: see the module docstring) or a zero-argument callable returning an env with a fixed
            initial state (an :class:`~landscape_gym.envs.factory.EnvFactory`, or any callable; it must pickle
            for worker processes).
        horizon_steps: the number of control steps ``H``; or give ``horizon_s`` (seconds, rounded to steps).
        control_hz: the control rate (env ids of MuJoCo envs only; the paper uses 20 Hz). ``None`` keeps the
            env's own rate. With a callable it is only used to convert ``horizon_s`` for envs without ``dt``.
        parameterization: ``"actions"`` (raw actions), ``"pd"`` (target joint positions through
            :class:`~landscape_gym.wrappers.TargetStateActions`), ``"spline"`` (``n_knots`` Catmull-Rom knots of
            the actions, §5.1) or ``"pd_spline"`` (knots of PD targets, §9.2).
        n_knots: knots of the spline parameterizations, in ``[2, H]``.
        pd_kwargs: arguments of :class:`~landscape_gym.wrappers.TargetStateActions` (``kp``, ``kd``, ...).
        center: the sequence a landscape is drawn around, shape ``(dim,)``; default zeros.
        engine: one of :data:`~landscape_gym.engines.ENGINES`: ``"auto"`` (a MuJoCo engine where supported, else
            the generic one, with the reason logged), ``"generic"``
            (:class:`~landscape_gym.engines.env_pool.EnvPool`) or ``"mujoco"`` (a MuJoCo engine or an error).
            The choice is in ``engine`` and ``engine_reason``.
        threads: threads of the MuJoCo engines (default: all cores).
        seed: the reset seed.
        clip_actions: clip actions to the action space before stepping (the same on every engine).
        env_kwargs: extra ``gym.make`` arguments when ``make_env`` is an id.
        check_determinism: run a short action sequence in two fresh copies of the env here and refuse one whose
            copies disagree (:func:`landscape_gym.wrappers.require_determinism`): an env whose ``step`` draws
            global randomness would give the same sequence a different return at every call.

    ``simulated_steps`` counts the control steps of all evaluated episodes (up to termination), the same on
    every engine, so CMA-ES budgets in simulated steps do not depend on the engine.
    :meth:`evaluate_with_diagnostics` adds each sequence's episode length, whether it terminated and its simulated
    steps (:data:`~landscape_gym.objectives.diagnostics.POINT_STATISTICS`; ``std`` and ``stderr`` are 0: one
    deterministic episode per point).

    Example:
        >>> import numpy as np
        >>> f = TrajectoryObjective("HalfCheetah-v5", horizon_s=1.0, control_hz=20)
        >>> f.horizon_steps, f.dim, f.sense, f.engine
        (20, 120, 'max', 'mujoco')
        >>> f(np.zeros((2, f.dim))).round(6).tolist(), f.simulated_steps
        ([-0.276748, -0.276748], 40)
    """

    diagnostic_names = POINT_STATISTICS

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
        engine: str = "auto",
        threads: int | None = None,
        seed: int = 0,
        clip_actions: bool = False,
        env_kwargs: Mapping[str, Any] | None = None,
        check_determinism: bool = True,
    ) -> None:
        parameterization = check_choice(parameterization, "parameterization", PARAMETERIZATIONS)
        engine = check_choice(engine, "engine", ENGINES)
        horizon_steps, horizon_s = _check_horizon(horizon_steps, horizon_s)
        spline = _check_knots(n_knots, parameterization)
        threads = check_int(threads, "threads", low=1, optional=True)
        seed = check_seed(seed)
        control_hz = check_number(control_hz, "control_hz", low=0, low_open=True, optional=True)
        clip_actions = check_bool(clip_actions, "clip_actions")
        check_determinism = check_bool(check_determinism, "check_determinism")
        env_kwargs = check_mapping(env_kwargs, "env_kwargs")
        pd_kwargs = check_mapping(pd_kwargs, "pd_kwargs", keys=PD_KWARGS)
        if pd_kwargs and parameterization not in ("pd", "pd_spline"):
            raise ValueError(f"`pd_kwargs` is used only with parameterization 'pd' or 'pd_spline'. Received "
                             f"{pd_kwargs!r} with {parameterization!r}")

        pd = pd_kwargs if parameterization in ("pd", "pd_spline") else None
        factory = _env_factory(make_env, control_hz, pd, env_kwargs, seed)
        own_env = isinstance(make_env, str)
        # An EnvFactory names its env by `id`; another callable may carry a registered `spec`.
        self.env_id: str | None = make_env if isinstance(make_env, str) else (
            getattr(make_env, "id", None) or getattr(getattr(make_env, "spec", None), "id", None))
        probe = build_env(factory, name="make_env", kwargs_name="env_kwargs")
        try:
            space, self.dt, self.horizon_steps = _inspect(probe, control_hz=control_hz, own_env=own_env,
                                                          horizon_steps=horizon_steps, horizon_s=horizon_s, seed=seed)
        finally:
            probe.close()
        # The time limit of an env id is the horizon (truncation at H); a user factory keeps its own.
        self.make_env = (factory.replace(max_episode_steps=self.horizon_steps)
                         if own_env and isinstance(factory, EnvFactory) else factory)  # an id gives an EnvFactory
        if check_determinism:  # the resets repeat (checked above); this catches randomness drawn in `step`
            from landscape_gym.wrappers.determinism import require_determinism

            require_determinism(self.make_env, seed=seed, n_steps=min(self.horizon_steps, 50), name="make_env")
        self.parameterization = parameterization
        self.action_shape = tuple(space.shape)
        self.action_dim = int(np.prod(space.shape))
        self.action_low, self.action_high = np.asarray(space.low), np.asarray(space.high)
        self.n_knots: int | None = None
        self._spline: np.ndarray | None = None
        rows = self.horizon_steps  # rows of the parameter layout (n_knots, action_dim) or (H, action_dim)
        if spline:
            rows = self.n_knots = check_int(n_knots, "n_knots")
            if not 2 <= rows <= self.horizon_steps:
                raise ValueError(f"`n_knots` should be in [2, horizon_steps={self.horizon_steps}]. Received {n_knots}")
            self._spline = catmull_rom_matrix(rows, self.horizon_steps)
        self.seed = seed
        self.clip_actions = clip_actions
        self.simulated_steps = 0
        self.last_result: RolloutResult | None = None
        dim = rows * self.action_dim
        name = f"trajectory:{self.env_id or type(self).__name__}:{parameterization}:H{self.horizon_steps}"
        super().__init__(dim=dim, center=np.zeros(dim) if center is None else center, sense="max", name=name,
                         label="return")
        self.engine_choice = EngineChoice(engine, self.make_env, threads=threads, open_loop=True, owner=self.name)
        self.engine, self.engine_reason = self.engine_choice.name, self.engine_choice.reason

    # -- evaluation ----------------------------------------------------------------------------------------
    def actions(self, X: np.ndarray) -> np.ndarray:
        """The ``(K, H, action_dim)`` action sequences of a ``(K, dim)`` batch (spline knots expanded)."""
        X = np.asarray(X, dtype=np.float64)
        k = X.shape[0]
        if self._spline is None:
            return X.reshape(k, self.horizon_steps, self.action_dim)
        knots = X.reshape(k, self._spline.shape[1], self.action_dim)  # (H, n_knots) spline matrix
        return np.einsum("hn,kna->kha", self._spline, knots)

    def rollout_engine(self) -> RolloutEngine:
        """The engine the sequences run on (built on first use; see ``engine`` and ``engine_reason``)."""
        return self.engine_choice.get()

    def rollout(self, X: np.ndarray) -> RolloutResult:
        """Returns, lengths and termination flags of the ``K`` sequences of ``X`` (counted in ``simulated_steps``)."""
        seqs = self.actions(X)
        if self.clip_actions:
            seqs = np.clip(seqs, self.action_low, self.action_high)
        result = self.rollout_engine().rollout(seqs.shape[0], OpenLoop(seqs), max_steps=self.horizon_steps,
                                               seed=self.seed)
        self.simulated_steps += result.steps
        self.last_result = result
        return result

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self.rollout(X).returns

    def _evaluate_with_diagnostics(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        # One open-loop episode from the checked fixed initial state: the value itself, no spread (std 0).
        result = self.rollout(X)
        return result.returns, point_statistics(result.returns, result.lengths, result.terminated, X.shape[0],
                                                identical=True)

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
            "engine": self.engine,
            "engine_reason": self.engine_reason,
            "seed": self.seed,
            "clip_actions": self.clip_actions,
            "env": describe_env_factory(self.make_env),
        }

    def close(self) -> None:
        """Close the engine's env copies and threads."""
        self.engine_choice.close()
