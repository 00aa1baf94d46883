"""Alive bonus and termination penalty (§7 of the paper).

* ``AliveBonus`` - add ``bonus`` to the reward of every step whose resulting state is not terminal, and
  subtract ``termination_penalty`` on the terminal step.

Semantics (the same as the core library's objectives, so that a landscape computed through these wrappers and
one computed by :mod:`landscape_gym.objectives` agree):

- on the terminating step the step's own reward *is* counted, then ``termination_penalty`` is subtracted
  (reward sense; in cost sense the penalty is added to the cost);
- ``bonus`` is added on every step with ``terminated=False``, so over an episode it sums to
  ``bonus × (number of non-terminal steps)``;
- truncation is not termination: a step that is only truncated (a time limit) still gets the bonus and no
  penalty; a step that is both terminated and truncated is terminal.

Order: the wrapper reads ``terminated``, so it must be outside (applied after) every wrapper that terminates
episodes, and outside :class:`ExponentiatedReward`, which replaces the reward. Those wrappers raise
``ValueError`` if they find an ``AliveBonus`` inside them.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
from gymnasium.core import ActType, ObsType

from landscape_gym.common.validation import check_number

__all__ = ["AliveBonus"]


class AliveBonus(gym.Wrapper[ObsType, ActType, ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Add a constant to every non-terminal step's reward and/or subtract a penalty on the terminal step.

    The paper (§7) shows that termination combined with costs (negative rewards) creates a false optimum that
    terminates as early as possible; an alive bonus for non-terminal states, or a penalty on the terminal step,
    removes it. See the module docstring for the exact semantics and the required wrapper order.

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> import landscape_gym
        >>> from landscape_gym.wrappers import ObservationBoundsTermination
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=1.0)
        >>> env = ObservationBoundsTermination(env, indices=[0], low=-2.0, high=2.0)
        >>> env = AliveBonus(env, bonus=5.0, termination_penalty=100.0)
        >>> _ = env.reset(seed=0)
        >>> rewards = []
        >>> while True:
        ...     obs, reward, terminated, truncated, info = env.step(np.array([0.0]))
        ...     rewards.append(reward)
        ...     if terminated or truncated:
        ...         break
        >>> len(rewards), round(rewards[0], 4), round(rewards[-1], 4)  # 47 steps alive, then the fall
        (48, 3.9983, -104.1571)

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(self, env: gym.Env[ObsType, ActType], bonus: float = 1.0, termination_penalty: float = 0.0) -> None:
        """Wrap ``env``.

        Args:
            env: the env to wrap (termination wrappers go inside it).
            bonus: added to the reward of each non-terminal step (finite; negative values are a per-step cost).
            termination_penalty: subtracted from the terminal step's reward (finite, >= 0: it is a penalty).
        """
        # A non-finite bonus makes every return inf/NaN, and a landscape of them is meaningless.
        checked_bonus = check_number(bonus, "bonus")
        # A negative penalty would reward termination: exactly the false optimum of §7 the penalty removes.
        checked_penalty = check_number(termination_penalty, "termination_penalty", low=0)
        gym.utils.RecordConstructorArgs.__init__(self, bonus=bonus, termination_penalty=termination_penalty)
        gym.Wrapper.__init__(self, env)
        self.bonus = checked_bonus
        self.termination_penalty = checked_penalty

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        shaped = float(reward) - self.termination_penalty if terminated else float(reward) + self.bonus
        return obs, shaped, terminated, truncated, info
