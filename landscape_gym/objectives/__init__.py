"""Objectives: a batch of parameter vectors ``X`` of shape ``(K, d)`` in, ``K`` values out, and which way is better.

- :mod:`~landscape_gym.objectives.base`: :class:`Objective`, the contract, and :class:`ObjectiveWrapper`.
- :mod:`~landscape_gym.objectives.torch_objective`: :class:`TorchObjective`, an objective in torch (its Hessian by
  autograd).
- :mod:`~landscape_gym.objectives.pendulum`: :class:`PendulumTrajectory` and :class:`PendulumPolicy`, the paper's
  inverted pendulum (§3–§7).
- :mod:`~landscape_gym.objectives.trajectory`: :class:`TrajectoryObjective`, open-loop actions, PD targets or spline
  knots of any Gymnasium env.
- :mod:`~landscape_gym.objectives.policy`: :class:`SB3PolicyObjective`, a Stable-Baselines3 actor's parameters.
- :mod:`~landscape_gym.objectives.torch_policy`: :class:`TorchPolicyObjective`, any ``torch.nn.Module`` policy.
- :mod:`~landscape_gym.objectives.episodes`: :class:`EpisodeObjective`, what the episode-return objectives share.
- :mod:`~landscape_gym.objectives.synthetic`: the §10 test functions.
- :mod:`~landscape_gym.objectives.splines` and :mod:`~landscape_gym.objectives.diagnostics`: Catmull-Rom knots to
  actions, and per-point episode statistics.

Each name is imported from its module on first use (``from landscape_gym.objectives import TrajectoryObjective``),
so importing one module of this package loads no other.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

_PUBLIC: dict[str, str] = {
    "Objective": "base",
    "ObjectiveWrapper": "base",
    "TorchObjective": "torch_objective",
    "PendulumTrajectory": "pendulum",
    "PendulumPolicy": "pendulum",
    "TrajectoryObjective": "trajectory",
    "SB3PolicyObjective": "policy",
    "TorchPolicyObjective": "torch_policy",
    "FrozenObsNormalization": "torch_policy",
    "EpisodeObjective": "episodes",
    "IllConditionedQuadratic": "synthetic",
    "Rastrigin": "synthetic",
    "Bimodal": "synthetic",
}

__all__ = list(_PUBLIC)

if TYPE_CHECKING:
    from landscape_gym.objectives.base import Objective as Objective
    from landscape_gym.objectives.base import ObjectiveWrapper as ObjectiveWrapper
    from landscape_gym.objectives.episodes import EpisodeObjective as EpisodeObjective
    from landscape_gym.objectives.pendulum import PendulumPolicy as PendulumPolicy
    from landscape_gym.objectives.pendulum import PendulumTrajectory as PendulumTrajectory
    from landscape_gym.objectives.policy import SB3PolicyObjective as SB3PolicyObjective
    from landscape_gym.objectives.synthetic import Bimodal as Bimodal
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic as IllConditionedQuadratic
    from landscape_gym.objectives.synthetic import Rastrigin as Rastrigin
    from landscape_gym.objectives.torch_objective import TorchObjective as TorchObjective
    from landscape_gym.objectives.torch_policy import FrozenObsNormalization as FrozenObsNormalization
    from landscape_gym.objectives.torch_policy import TorchPolicyObjective as TorchPolicyObjective
    from landscape_gym.objectives.trajectory import TrajectoryObjective as TrajectoryObjective


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})
