"""The part every episode-return objective shares: mean returns of N episodes per point, with their diagnostics.

- :class:`EpisodeObjective`: an :class:`~landscape_gym.objectives.base.Objective` whose ``_rollouts(X)`` simulates
  ``effective_episodes`` episodes per row of ``X`` (point-major) with a rollout engine; it gives ``_evaluate`` (the
  mean return of each point) and ``_evaluate_with_diagnostics`` (with
  :func:`landscape_gym.objectives.diagnostics.point_statistics` of the episodes),
  :meth:`EpisodeObjective.count_episodes` decides ``exact`` and ``effective_episodes``, and
  :meth:`EpisodeObjective.run_episodes` runs a batch of points' episodes on the rollout engine with their seeds.

Used by :class:`~landscape_gym.objectives.policy.SB3PolicyObjective` and
:class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from landscape_gym.engines import RolloutEngine, RolloutResult
from landscape_gym.envs.factory import describe_env_factory
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.diagnostics import POINT_STATISTICS, point_statistics

__all__ = ["EpisodeObjective", "episode_limit"]


def episode_limit(probe: Any, max_steps: int | None, env_name: str) -> int:
    """``max_steps``, else the env's ``max_episode_steps``; neither is a ``ValueError`` (and the probe env is closed).

    ``env_name`` names the env in the message (``"env"``, ``"eval env"``)."""
    if max_steps is None:
        max_steps = getattr(probe.spec, "max_episode_steps", None) if probe.spec is not None else None
        if max_steps is None:
            probe.close()
            raise ValueError(f"`max_steps` is required: the {env_name} has no max_episode_steps")
    return int(max_steps)


class EpisodeObjective(Objective):
    """Mean return of ``effective_episodes`` episodes per point; subclasses implement ``_rollouts``."""

    diagnostic_names = POINT_STATISTICS  # evaluate_with_diagnostics: landscape_gym.objectives.diagnostics
    n_episodes: int
    deterministic: bool
    seed: int
    max_steps: int
    simulated_steps: int
    last_eval_seconds: float
    exact: bool
    """All N episodes of a point are one: a fixed start under a deterministic policy (one is simulated)."""
    effective_episodes: int
    """Episodes simulated per point: 1 when :attr:`exact`, else ``n_episodes``."""

    def metadata(self) -> dict[str, Any]:
        """The base description and what every episode objective shares: the env, the episode settings, the
        parameters' names and shapes and the engine (subclasses add what their policy is)."""
        this: Any = self  # the subclasses set these in their constructors
        return {
            **super().metadata(),
            "env_id": this.env_id,
            "n_episodes": self.n_episodes,
            "effective_episodes": self.effective_episodes,
            "max_steps": self.max_steps,
            "deterministic": self.deterministic,
            "seed": self.seed,
            "noise_seed": this.noise_seed,
            "parameter_names": this.names,
            "parameter_shapes": [list(s) for s in this.shapes],
            "engine": this.engine,
            "engine_reason": this.engine_reason,
            "env": describe_env_factory(this.make_env),
        }

    def count_episodes(self, first_observations: Sequence[np.ndarray]) -> None:
        """Set :attr:`exact` and :attr:`effective_episodes` from the first observations of the episodes' resets (two
        at least): identical starts under a deterministic policy make every episode the same."""
        first = list(first_observations)
        self.exact = all(np.array_equal(first[0], o) for o in first[1:]) and self.deterministic
        self.effective_episodes = 1 if self.exact else self.n_episodes

    def rollout_engine(self) -> RolloutEngine:
        raise NotImplementedError

    def run_episodes(self, act: Callable[[np.ndarray, int], np.ndarray], k: int, started: float) -> RolloutResult:
        """``k`` points' episodes side by side on :meth:`rollout_engine` (episode ``i`` of every point reset with seed
        ``seed + i``, point-major), acting with ``act(obs, t)``; counts their steps in ``simulated_steps`` and the
        seconds since ``started`` (``time.perf_counter()``) in ``last_eval_seconds``."""
        n = self.effective_episodes
        seeds = [self.seed + i for _ in range(k) for i in range(n)]
        result = self.rollout_engine().rollout(k * n, act, max_steps=self.max_steps, seed=seeds)
        self.simulated_steps += result.steps
        self.last_eval_seconds = time.perf_counter() - started
        return result

    def _rollouts(self, X: np.ndarray) -> RolloutResult:
        raise NotImplementedError

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return self._rollouts(X).returns.reshape(X.shape[0], self.effective_episodes).mean(axis=1)

    def _evaluate_with_diagnostics(self, X: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        r = self._rollouts(X)
        return r.returns.reshape(X.shape[0], self.effective_episodes).mean(axis=1), point_statistics(
            r.returns, r.lengths, r.terminated, X.shape[0], identical=self.exact)  # an exact episode: no spread
