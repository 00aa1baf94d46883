"""Deterministic resets and a check that a rollout repeats.

* ``DeterministicReset`` - every ``reset`` uses the same seed (and optionally zero reset noise), so a
  parameter vector always yields the same return.
* ``check_determinism`` - runs the same actions (or policy) twice and reports whether returns and
  observations match, exactly and within a tolerance, as a ``DeterminismReport``. NaN compares equal to NaN
  at the same position (a deterministic env may well return NaN rewards; NaN != NaN is no randomness).
* ``require_determinism`` - the same check on two fresh copies of an env, refusing (``ValueError``) one that
  does not repeat, with a message that says how to make it repeat.

A landscape is only meaningful if evaluating the same point twice gives the same value (§9 of the paper:
the humanoid was made fully deterministic and started from a fixed state; §9.4: "removed the initial state
randomization").

Note on Gymnasium's ``check_env``:
    ``gymnasium.utils.env_checker.check_env`` resets with ``seed=123`` and then ``seed=456`` and asserts that
    the env's random generator differs, and that ``reset()`` without a seed does not reseed it. A wrapper that
    forces its own seed fails those checks *by design* (the message reads "... the random number generators
    are not different when different seeds are passed to `env.reset`"). Run ``check_env`` on the env before
    wrapping it (``env.unwrapped`` or the ``gym.make`` result without ``DeterministicReset``), and use
    :func:`check_determinism` on the wrapped one.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.core import ActType, ObsType

from landscape_gym.common.validation import check_callable, check_int, check_number, check_seed

__all__ = ["DeterminismReport", "DeterministicReset", "check_determinism", "require_determinism"]

_NOISE_ATTRIBUTES = ("_reset_noise_scale", "reset_noise_scale")  # Gymnasium MuJoCo v5, landscape_gym pendulum


class DeterministicReset(gym.Wrapper[ObsType, ActType, ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Reset every episode from the same initial state by forcing the reset seed.

    Every call of ``reset`` passes ``seed`` to the wrapped env, whatever seed the caller gives (the caller's seed
    is ignored, so SB3's ``make_vec_env`` or a vector env gives every copy the same start). Reseeding on every
    reset also restarts the env's random generator, so randomness used during the steps repeats too.

    With ``zero_reset_noise=True`` the env's reset-noise scale is set to 0 for the duration of each reset, which
    gives the nominal initial state (``init_qpos``, ``init_qvel`` for the MuJoCo v5 envs, ``initial_angle`` for
    the paper's pendulum) as if the env had been made with ``reset_noise_scale=0``. It needs an env with a
    ``_reset_noise_scale`` (MuJoCo v5) or ``reset_noise_scale`` (the pendulum) attribute.

    Note:
        ``check_env`` fails on this wrapper by design; see the module docstring.

    Example:
        >>> import gymnasium as gym
        >>> env = DeterministicReset(gym.make("Hopper-v5"), seed=3)
        >>> a, _ = env.reset(seed=1)
        >>> b, _ = env.reset(seed=2)
        >>> bool((a == b).all())
        True
        >>> env = DeterministicReset(gym.make("Hopper-v5"), zero_reset_noise=True)
        >>> obs, _ = env.reset()
        >>> obs[:5]
        array([1.25, 0.  , 0.  , 0.  , 0.  ])

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(self, env: gym.Env[ObsType, ActType], seed: int = 0, zero_reset_noise: bool | str = False) -> None:
        """Wrap ``env``.

        Args:
            env: the env to wrap.
            seed: the seed of every reset (a non-negative int, as ``np.random.default_rng`` requires).
            zero_reset_noise: also set the env's reset-noise scale to 0 during each reset; ``"auto"`` does it
                where the env has a reset-noise scale (what a config or an env factory usually wants).
        """
        seed = check_seed(seed)
        if zero_reset_noise == "auto":
            zero_reset_noise = any(hasattr(env.unwrapped, name) for name in _NOISE_ATTRIBUTES)
        elif not isinstance(zero_reset_noise, bool | np.bool_):
            raise ValueError(f"`zero_reset_noise` should be True, False or 'auto'. Received {zero_reset_noise!r}")
        if zero_reset_noise:
            unwrapped = env.unwrapped
            if not any(hasattr(unwrapped, name) for name in _NOISE_ATTRIBUTES):
                raise TypeError(
                    "`zero_reset_noise=True` needs an env with a reset-noise scale (the MuJoCo v5 envs' "
                    f"`_reset_noise_scale` or the pendulum's `reset_noise_scale`); {type(unwrapped).__name__} "
                    "has neither. A fixed seed alone already makes its resets repeat."
                )
        gym.utils.RecordConstructorArgs.__init__(self, seed=int(seed), zero_reset_noise=bool(zero_reset_noise))
        gym.Wrapper.__init__(self, env)
        self.seed = int(seed)
        self.zero_reset_noise = bool(zero_reset_noise)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[ObsType, dict]:
        """Reset with the wrapper's seed; ``seed`` is ignored."""
        if not self.zero_reset_noise:
            return self.env.reset(seed=self.seed, options=options)
        unwrapped = self.env.unwrapped
        name = next(n for n in _NOISE_ATTRIBUTES if hasattr(unwrapped, n))
        saved = getattr(unwrapped, name)
        setattr(unwrapped, name, 0.0)
        try:
            return self.env.reset(seed=self.seed, options=options)
        finally:
            setattr(unwrapped, name, saved)


@dataclass(frozen=True)
class DeterminismReport:
    """What :func:`check_determinism` found when it ran the same rollout twice."""

    returns: tuple[float, float]
    """Undiscounted return of each run."""
    lengths: tuple[int, int]
    """Number of steps of each run (a run stops at termination, truncation or ``n_steps``)."""
    returns_exact: bool
    """The per-step rewards of both runs are bitwise equal (and the lengths agree)."""
    observations_exact: bool
    """All observations (the reset one included) are bitwise equal."""
    returns_close: bool
    """The per-step rewards agree within ``atol``/``rtol``."""
    observations_close: bool
    """The observations agree within ``atol``/``rtol``."""
    max_abs_reward_diff: float
    """Largest per-step reward difference over the common steps."""
    max_abs_observation_diff: float
    """Largest observation difference over the common steps."""
    first_difference: int | None = None
    """Steps that agreed before the runs first differ: 0 when the reset observations differ, ``t`` when step ``t``
    (counted from 1) gave a different reward, observation or end; None when they never differ."""

    @property
    def exact(self) -> bool:
        """Both rewards and observations repeat bitwise."""
        return self.returns_exact and self.observations_exact

    @property
    def close(self) -> bool:
        """Both rewards and observations repeat within the tolerance."""
        return self.returns_close and self.observations_close

    def require(self, exact: bool = True) -> DeterminismReport:
        """Return ``self``, or raise ``ValueError`` if the rollout did not repeat (exactly, or within tolerance)."""
        ok = self.exact if exact else self.close
        if not ok:
            raise ValueError(
                f"The rollout does not repeat {'exactly' if exact else 'within tolerance'}: returns {self.returns}, "
                f"lengths {self.lengths}, max |Δreward| {self.max_abs_reward_diff:.3g}, "
                f"max |Δobs| {self.max_abs_observation_diff:.3g}. Wrap the env in DeterministicReset "
                "(and zero_reset_noise=True) or remove other randomness."
            )
        return self


def _rollout(
    env: gym.Env, seed: int, n_steps: int, actions: Sequence[Any] | np.ndarray | None,
    policy: Callable[[Any], Any] | None,
) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    observations = [np.asarray(gym.spaces.flatten(env.observation_space, obs), dtype=np.float64)]
    rewards = []
    for t in range(n_steps):
        action = policy(obs) if policy is not None else actions[t]  # type: ignore[index]
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(np.asarray(gym.spaces.flatten(env.observation_space, obs), dtype=np.float64))
        rewards.append(float(reward))
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def _abs_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``|a - b|`` elementwise, 0 where both are NaN (or the same inf), inf where only one is NaN."""
    with np.errstate(invalid="ignore"):
        d = np.abs(a - b)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    return np.where(same, 0.0, np.where(np.isnan(d), np.inf, d))


def _first_difference(obs: tuple[np.ndarray, np.ndarray], rew: tuple[np.ndarray, np.ndarray]) -> int | None:
    n_obs, n_rew = min(len(obs[0]), len(obs[1])), min(len(rew[0]), len(rew[1]))
    bad_obs = np.flatnonzero(_abs_diff(obs[0][:n_obs], obs[1][:n_obs]).reshape(n_obs, -1).max(axis=1, initial=0) > 0)
    bad_rew = np.flatnonzero(_abs_diff(rew[0][:n_rew], rew[1][:n_rew]) > 0) + 1  # reward t follows observation t
    found = [int(bad_obs[0])] if bad_obs.size else []
    found += [int(bad_rew[0])] if bad_rew.size else []
    if len(rew[0]) != len(rew[1]):
        found.append(n_rew + 1)
    return min(found) if found else None


def check_determinism(
    env: gym.Env | Callable[[], gym.Env],
    actions: Sequence[Any] | np.ndarray | None = None,
    policy: Callable[[Any], Any] | None = None,
    n_steps: int = 100,
    seed: int = 0,
    atol: float = 1e-8,
    rtol: float = 0.0,
) -> DeterminismReport:
    """Run the same rollout twice and report whether it repeats.

    Each run resets with ``seed`` and plays ``actions`` (a sequence of at least ``n_steps`` actions), or
    ``policy(obs)``, or, when neither is given, one sequence of ``n_steps`` actions sampled once from a copy of
    the action space seeded with ``seed``. A run stops at termination or truncation. ``env`` is either an env
    (run twice, reset in between) or a zero-argument factory (two fresh envs, which also catches state that
    survives ``reset``). Nothing global (threads, global RNGs) is changed. NaN rewards or observations at the same
    positions of both runs count as equal (``numpy.array_equal(..., equal_nan=True)``).

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym  # registers the pendulum
        >>> report = check_determinism(gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.3), n_steps=20)
        >>> report.exact, report.lengths
        (True, (20, 20))
        >>> noisy = gym.make("Hopper-v5")
        >>> check_determinism(noisy, n_steps=5, seed=0).exact  # reset(seed=0) twice: repeats
        True
        >>> check_determinism(lambda: gym.make("Hopper-v5"), policy=lambda obs: obs[2:5], n_steps=5).exact
        True
    """
    n_steps = check_int(n_steps, "n_steps", low=1)
    seed = check_seed(seed)
    atol, rtol = check_number(atol, "atol", low=0), check_number(rtol, "rtol", low=0)
    if actions is not None and policy is not None:
        raise ValueError("Give `actions` or `policy`, not both")
    if policy is not None:
        check_callable(policy, "policy", "a callable obs -> action")
    if actions is not None and len(actions) == 0:
        raise ValueError("`actions` should hold at least one action. Received an empty sequence")
    if isinstance(env, gym.Env):
        envs = [env, env]
    else:
        check_callable(env, "env", "a gymnasium.Env or a zero-argument callable returning one")
        envs = [env(), env()]
        if not all(isinstance(e, gym.Env) for e in envs):
            raise ValueError(f"`env` should return a gymnasium.Env. It returned {type(envs[0]).__name__}")
    if actions is None and policy is None:
        space = copy.deepcopy(envs[0].action_space)
        space.seed(seed)
        actions = [space.sample() for _ in range(n_steps)]
    elif actions is not None and len(actions) < n_steps:
        n_steps = len(actions)
    (obs_a, rew_a), (obs_b, rew_b) = (_rollout(e, seed, n_steps, actions, policy) for e in envs)
    n_obs, n_rew = min(len(obs_a), len(obs_b)), min(len(rew_a), len(rew_b))
    same_length = len(rew_a) == len(rew_b)
    return DeterminismReport(
        returns=(float(rew_a.sum()), float(rew_b.sum())),
        lengths=(len(rew_a), len(rew_b)),
        returns_exact=same_length and bool(np.array_equal(rew_a, rew_b, equal_nan=True)),
        observations_exact=same_length and bool(np.array_equal(obs_a, obs_b, equal_nan=True)),
        returns_close=same_length and bool(np.allclose(rew_a, rew_b, atol=atol, rtol=rtol, equal_nan=True)),
        observations_close=same_length and bool(np.allclose(obs_a, obs_b, atol=atol, rtol=rtol, equal_nan=True)),
        max_abs_reward_diff=float(_abs_diff(rew_a[:n_rew], rew_b[:n_rew]).max(initial=0.0)),
        max_abs_observation_diff=float(_abs_diff(obs_a[:n_obs], obs_b[:n_obs]).max(initial=0.0)),
        first_difference=_first_difference((obs_a, obs_b), (rew_a, rew_b)),
    )


def require_determinism(make_env: Callable[[], gym.Env], *, seed: int = 0, n_steps: int = 50,
                        name: str = "eval_env") -> None:
    """Refuse (``ValueError``) an env whose two fresh copies, reset with ``seed``, disagree on the same actions.

    The one check every landscape of an env runs first: :func:`check_determinism` on two fresh copies from
    ``make_env`` with ``n_steps`` random actions seeded with ``seed``. ``name`` is how the message names the env
    (the argument it came from). A landscape needs the same parameters to give the same value, so the message says
    how to make the env repeat.

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym  # registers the pendulum
        >>> require_determinism(lambda: gym.make("landscape_gym/InvertedPendulum-v0"), n_steps=10)
        >>> class Noisy(gym.Wrapper):
        ...     def reset(self, *, seed=None, options=None):
        ...         return self.env.reset(seed=None, options=options)
        >>> require_determinism(lambda: Noisy(gym.make("Pendulum-v1")), n_steps=5)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: `eval_env` is not deterministic: ...
    """
    check_seed(seed)
    check_int(n_steps, "n_steps", low=1)
    check_callable(make_env, name, "a zero-argument callable returning a gymnasium.Env")
    report = check_determinism(make_env, n_steps=n_steps, seed=seed)
    if report.exact:
        return
    where = report.first_difference
    if where == 0:  # the reset observations differ
        fix = ("wrap the env in landscape_gym.wrappers.DeterministicReset (zero_reset_noise=True for a fixed "
               "initial state)")
    else:  # same start, then a step differs: randomness the reset seed does not fix
        fix = (f"the resets agree but step {where} differs, so the env's `step` draws randomness its reset seed does "
               "not fix (numpy.random's global generator, `random`, an unseeded generator): draw from the env's "
               "`self.np_random` (or remove the noise); landscape_gym.wrappers.DeterministicReset fixes resets only")
    raise ValueError(
        f"`{name}` is not deterministic: two fresh copies reset with seed {seed} and given the same actions "
        f"differ (returns {report.returns}, max |Δobs| {report.max_abs_observation_diff:.3g}, max |Δreward| "
        f"{report.max_abs_reward_diff:.3g}). A landscape needs the same parameters to give the same value: {fix}; "
        "check it with landscape_gym.wrappers.check_determinism"
    )
