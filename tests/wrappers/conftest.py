"""Shared fixtures of the wrapper tests: a scripted fake env and hand simulation of the paper's pendulum."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import landscape_gym  # noqa: F401  (registers the pendulum)

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


class ScriptedEnv(gym.Env):
    """An env that replays given observations, rewards, terminations and info per step."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        observations: Sequence[Sequence[float]],
        rewards: Sequence[float],
        terminated: Sequence[bool] | None = None,
        truncated: Sequence[bool] | None = None,
        infos: Sequence[dict] | None = None,
    ) -> None:
        self.observations = np.asarray(observations, dtype=np.float64)
        self.rewards = list(rewards)
        n = len(self.rewards)
        self.terminated = list(terminated or [False] * n)
        self.truncated = list(truncated or [False] * n)
        self.infos = list(infos or [{} for _ in range(n)])
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=self.observations.shape[1:], dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t = 0
        return self.observations[0].copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        i = self.t - 1
        return (
            self.observations[self.t].copy(),
            float(self.rewards[i]),
            self.terminated[i],
            self.truncated[i],
            dict(self.infos[i]),
        )


def simulate_pendulum(alpha0: float, torques: Sequence[float]) -> list[tuple[float, float]]:
    """Eqs 1–2 of the paper written out by hand: the states (α_t, ω_t) after each torque."""
    dt, length, g = 0.1, 0.2, 0.981
    alpha, omega = alpha0, 0.0
    out = []
    for tau in torques:
        omega = omega + dt * (tau + 0.5 * length * g * np.sin(alpha))
        alpha = alpha + dt * omega
        out.append((float(alpha), float(omega)))
    return out


@pytest.fixture
def pendulum() -> gym.Env:
    return gym.make(PENDULUM_ID, initial_angle=1.0)


@pytest.fixture
def scripted() -> type[ScriptedEnv]:
    """The :class:`ScriptedEnv` class (tests import nothing from conftest under ``--import-mode=importlib``)."""
    return ScriptedEnv


@pytest.fixture
def simulate() -> Any:
    """:func:`simulate_pendulum`."""
    return simulate_pendulum
