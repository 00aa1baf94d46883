"""Environments of the paper, registered with Gymnasium on import of :mod:`landscape_gym`."""

from gymnasium.envs.registration import register, registry

from landscape_gym.envs.pendulum import InvertedPendulumEnv, PendulumParams

__all__ = ["PENDULUM_ID", "InvertedPendulumEnv", "PendulumParams"]

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"

if PENDULUM_ID not in registry:
    register(
        id=PENDULUM_ID,
        entry_point="landscape_gym.envs.pendulum:InvertedPendulumEnv",
        max_episode_steps=100,
    )
