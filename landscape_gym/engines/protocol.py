"""What a rollout engine is: K episodes side by side, a batched controller, the results as arrays.

Holds:

- :class:`RolloutEngine`: the protocol every engine follows. ``engine.rollout(k, act, max_steps, seed=0)``
  resets K episodes (each with the same ``seed``, so under the determinism wrapper all start from the same state;
  or episode ``i`` with ``seed[i]`` when a sequence of K seeds is given, as the policy objective does for its N
  seeded episodes per point), then asks the batched controller ``act(obs (K, obs_dim), t) -> actions
  (K, act_dim)`` for the actions of every episode at each control step. An episode stops at its first
  ``terminated`` or ``truncated``, or after ``max_steps``; the rest go on. ``engine.close()`` releases its envs and
  threads.
- :class:`RolloutResult`: what K rollouts produced: returns, lengths, termination flags and the step count.
- :data:`Controller`: the type of ``act``.
- :class:`OpenLoop`: the controller of open-loop action sequences: it ignores the observations and returns row
  ``t`` of its ``(K, H, action_dim)`` array. An engine that runs whole sequences at once (``mujoco.rollout``)
  reads the array itself.
- :func:`episode_seeds`, :func:`check_rollout`: the per-episode reset seeds a ``seed`` argument means, and the
  checks of ``k`` and ``max_steps`` that every engine runs first.

The step loop over time is the only Python loop of an engine: never one over points.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from landscape_gym.common.validation import check_array, check_callable, check_int, check_seed

__all__ = ["Controller", "OpenLoop", "RolloutEngine", "RolloutResult", "check_rollout", "episode_seeds"]

Controller = Callable[[np.ndarray, int], np.ndarray]
"""``act(obs, t) -> actions``: observations ``(K, obs_dim)`` of every episode (rows of finished episodes hold
their last observation; their actions are ignored) and the control step ``t``; actions ``(K, act_dim)``."""


@dataclass(frozen=True)
class RolloutResult:
    """What K rollouts produced."""

    returns: np.ndarray
    """Undiscounted episode return per episode, shape (K,)."""
    lengths: np.ndarray
    """Control steps each episode ran before it stopped, shape (K,)."""
    terminated: np.ndarray
    """Whether each episode ended by termination (not truncation or the step limit), shape (K,)."""

    @property
    def steps(self) -> int:
        """Control steps simulated in total."""
        return int(self.lengths.sum())


@runtime_checkable
class RolloutEngine(Protocol):
    """K episodes side by side under a batched controller; see the module docstring."""

    def rollout(self, k: int, act: Controller, max_steps: int, seed: int | Sequence[int | None] | None = 0
                ) -> RolloutResult:
        """Run K episodes of at most ``max_steps`` control steps."""
        ...

    def close(self) -> None:
        """Release the engine's envs and threads."""
        ...


@dataclass(frozen=True)
class OpenLoop:
    """Open-loop action sequences as a controller: ``act(obs, t)`` is ``actions[:, t]``, whatever ``obs`` is.

    Example:
        >>> act = OpenLoop(np.arange(12.0).reshape(2, 3, 2))
        >>> act(np.zeros((2, 5)), 1).tolist()
        [[2.0, 3.0], [8.0, 9.0]]
    """

    actions: np.ndarray
    """The sequences, shape ``(K, H, action_dim)``."""

    def __post_init__(self) -> None:
        actions = check_array(self.actions, "actions")
        if actions.ndim != 3:
            raise ValueError(f"`actions` should have shape (K, H, action_dim). Received shape {actions.shape}")
        object.__setattr__(self, "actions", actions)

    def __call__(self, obs: np.ndarray, t: int) -> np.ndarray:
        return self.actions[:, t, :]


def episode_seeds(seed: int | Sequence[int | None] | None, k: int) -> list[int | None]:
    """The reset seed of each of ``k`` episodes: ``seed`` for all (an int >= 0 or ``None``) or one per episode."""
    if seed is None or isinstance(seed, numbers.Integral):
        return [check_seed(seed, optional=True)] * k
    if isinstance(seed, str) or not isinstance(seed, Sequence | np.ndarray):
        raise ValueError(f"`seed` should be an int >= 0, None or a sequence of k={k} of them. Received {seed!r}")
    seeds = [check_seed(s, "seed", optional=True) for s in seed]
    if len(seeds) != k:
        raise ValueError(f"`seed` should be an int, None or a sequence of k={k} seeds. Received {len(seeds)}")
    return seeds


def check_rollout(k: int, max_steps: int, act: Controller | None = None) -> tuple[int, int]:
    """``k`` and ``max_steps`` checked (both ints >= 1), as ints; ``act``, when given, must be callable."""
    if act is not None:
        check_callable(act, "act", "a controller act(obs, t) -> actions")
    return check_int(k, "k", low=1), check_int(max_steps, "max_steps", low=1)
