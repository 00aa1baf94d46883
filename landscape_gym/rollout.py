"""K copies of a Gymnasium env stepped together: the generic way to score K parameter vectors at once.

Holds:

- :class:`EnvPool`: a growing pool of env copies made by one factory. :meth:`EnvPool.rollout` resets the
  first K copies (each with the same ``seed``, so under the determinism wrapper all start from the same
  state; or copy ``i`` with ``seed[i]`` when a sequence of K seeds is given, as the policy objectives do
  for their N seeded episodes per point), then asks a batched controller
  ``act(obs (K, obs_dim), t) -> actions (K, act_dim)`` for the actions of every live copy at each control
  step. A copy stops at its first ``terminated`` or ``truncated``, or after ``max_steps``; the rest go on.
  It returns the returns, lengths and the number of control steps simulated.
- :class:`RolloutResult`: those three arrays and the total step count.

Both the open-loop trajectory objective (``act`` ignores ``obs`` and reads row ``t`` of the action
sequences) and the policy objectives (``act`` is one batched forward pass of K stacked policies) run on
it. The step loop is the only Python loop: over time, never over points.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

__all__ = ["EnvPool", "RolloutResult"]


@dataclass(frozen=True)
class RolloutResult:
    """What K rollouts produced."""

    returns: np.ndarray
    """Undiscounted episode return per copy, shape (K,)."""
    lengths: np.ndarray
    """Control steps each copy ran before it stopped, shape (K,)."""
    terminated: np.ndarray
    """Whether each copy ended by termination (not truncation or the step limit), shape (K,)."""

    @property
    def steps(self) -> int:
        """Control steps simulated in total."""
        return int(self.lengths.sum())


class EnvPool:
    """A pool of env copies made by ``make_env`` (created lazily, reused between rollouts).

    Example:
        >>> import gymnasium as gym, numpy as np
        >>> import landscape_gym
        >>> pool = EnvPool(lambda: gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=0.1))
        >>> res = pool.rollout(3, lambda obs, t: np.array([[0.0], [0.1], [-0.1]]), max_steps=5)
        >>> res.lengths.tolist(), bool(res.returns[0] < 0)
        ([5, 5, 5], True)
    """

    def __init__(self, make_env: Callable[[], gym.Env]) -> None:
        if not callable(make_env):
            raise TypeError(f"`make_env` should be a callable returning a gymnasium.Env. Received {make_env!r}")
        self.make_env = make_env
        self.envs: list[gym.Env] = []

    def _grow(self, k: int) -> None:
        while len(self.envs) < k:
            env = self.make_env()
            if not isinstance(env, gym.Env):
                raise TypeError(f"`make_env` should return a gymnasium.Env. It returned {type(env).__name__}")
            self.envs.append(env)

    @property
    def action_space(self) -> gym.Space:
        self._grow(1)
        return self.envs[0].action_space

    @property
    def observation_space(self) -> gym.Space:
        self._grow(1)
        return self.envs[0].observation_space

    def rollout(
        self,
        k: int,
        act: Callable[[np.ndarray, int], np.ndarray],
        max_steps: int,
        seed: int | Sequence[int] | None = 0,
        clip_actions: bool = False,
    ) -> RolloutResult:
        """Run K episodes side by side; see the module docstring.

        ``seed`` is the reset seed of every copy, or a sequence of K seeds, one per copy.
        ``act`` gets the observations of all K copies (rows of finished copies hold their last
        observation and their actions are ignored) and the step index ``t``.
        """
        if int(k) < 1:
            raise ValueError(f"`k` should be >= 1. Received {k}")
        if int(max_steps) < 1:
            raise ValueError(f"`max_steps` should be >= 1. Received {max_steps}")
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [seed] * int(k)
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != int(k):
                raise ValueError(f"`seed` should be an int, None or a sequence of k={k} seeds. Received {len(seeds)}")
        self._grow(k)
        envs = self.envs[:k]
        first = [env.reset(seed=s)[0] for env, s in zip(envs, seeds, strict=True)]
        obs = np.stack([np.asarray(o, dtype=np.float64).ravel() for o in first])
        returns = np.zeros(k)
        lengths = np.zeros(k, dtype=np.int64)
        terminated = np.zeros(k, dtype=bool)
        alive = np.ones(k, dtype=bool)
        space = envs[0].action_space
        for t in range(int(max_steps)):
            actions = np.asarray(act(obs, t), dtype=np.float64)
            if actions.ndim == 1:
                actions = actions[:, None]
            if actions.shape[0] != k:
                raise RuntimeError(f"`act` returned {actions.shape[0]} action rows for {k} envs")
            if clip_actions and isinstance(space, gym.spaces.Box):
                actions = np.clip(actions, space.low, space.high)
            for i in np.flatnonzero(alive):
                o, r, term, trunc, _ = envs[i].step(actions[i].reshape(space.shape).astype(space.dtype))
                obs[i] = np.asarray(o, dtype=np.float64).ravel()
                returns[i] += float(r)
                lengths[i] += 1
                if term or trunc:
                    alive[i] = False
                    terminated[i] = bool(term)
            if not alive.any():
                break
        return RolloutResult(returns=returns, lengths=lengths, terminated=terminated)

    def close(self) -> None:
        for env in self.envs:
            env.close()
        self.envs.clear()
