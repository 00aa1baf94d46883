"""landscape-gym: see why movement-control optimization is hard.

Random 2D slices of optimization objectives (Li et al. 2018) as applied to movement control by
Hämäläinen, Toikka, Babadi and Liu, "Visualizing Movement Control Optimization Landscapes" (arXiv 1909.07869).

The public face, ``import landscape_gym as lg``::

    f = lg.PendulumTrajectory(horizon=100, action_mode="torque", reward_mode="cost")
    plane = lg.random_plane(f.center, seed=0)
    ls = lg.evaluate(f, plane, extent=0.5, resolution=51)
    lg.save_figure(lg.landscape_figure(ls), "slice.png")

Every name of :data:`__all__` but :data:`__version__` is imported from its module on first use (the module's
``__getattr__``), so ``import landscape_gym`` loads none of torch, stable-baselines3, mujoco, cma, hydra or
tensorboard; it registers the package's Gymnasium envs and the deprecated module paths of version 0.1
(:mod:`landscape_gym.common.deprecation`) and does nothing else.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

from landscape_gym import envs  # noqa: F401  (registers landscape_gym/InvertedPendulum-v0)
from landscape_gym.common import deprecation as _deprecation

_deprecation.install()  # the module paths of 0.1 (landscape_gym.landscape, ...) import the new modules, warning

try:
    __version__ = version("landscape-gym")  # the one version source: pyproject.toml, through the package metadata
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

# name -> the module that defines it (tests/test_public_api.py pins this table).
_PUBLIC: dict[str, str] = {
    # objectives: a batch X of shape (K, d) -> K values
    "Objective": "landscape_gym.objectives.base",
    "PendulumTrajectory": "landscape_gym.objectives.pendulum",
    "PendulumPolicy": "landscape_gym.objectives.pendulum",
    "TrajectoryObjective": "landscape_gym.objectives.trajectory",
    "SB3PolicyObjective": "landscape_gym.objectives.policy",
    "TorchPolicyObjective": "landscape_gym.objectives.torch_policy",
    "make_env": "landscape_gym.envs.factory",
    # planes
    "Plane": "landscape_gym.grid.planes",
    "random_plane": "landscape_gym.grid.planes",
    "eigenvector_plane": "landscape_gym.grid.planes",
    "make_plane": "landscape_gym.analysis.plane_kinds",
    # taking, saving and loading a landscape
    "evaluate": "landscape_gym.grid.landscape",
    "Landscape": "landscape_gym.grid.landscape",
    "load_landscape": "landscape_gym.grid.landscape",
    "load_run": "landscape_gym.runs.data",
    "find_runs": "landscape_gym.runs.data",
    # numbers about a landscape
    "hessian": "landscape_gym.analysis",
    "condition_number": "landscape_gym.analysis",
    "kappa_2d": "landscape_gym.analysis",
    # plotting one
    "landscape_figure": "landscape_gym.plotting",
    "save_figure": "landscape_gym.plotting",
    # optimizing: CMA-ES, and the landscape logging of training loops
    "run_cmaes": "landscape_gym.cmaes",
    "LandscapeLogger": "landscape_gym.callbacks",
    "LandscapeCallback": "landscape_gym.callbacks",
    "CMAESLandscapeHook": "landscape_gym.callbacks",
}

__all__ = ["__version__", *_PUBLIC]

if TYPE_CHECKING:  # what type checkers and IDEs see (`X as X`: a re-export); at run time, imported on first use
    from landscape_gym.analysis import condition_number as condition_number
    from landscape_gym.analysis import hessian as hessian
    from landscape_gym.analysis import kappa_2d as kappa_2d
    from landscape_gym.analysis.plane_kinds import make_plane as make_plane
    from landscape_gym.callbacks import CMAESLandscapeHook as CMAESLandscapeHook
    from landscape_gym.callbacks import LandscapeCallback as LandscapeCallback
    from landscape_gym.callbacks import LandscapeLogger as LandscapeLogger
    from landscape_gym.cmaes import run_cmaes as run_cmaes
    from landscape_gym.envs.factory import make_env as make_env
    from landscape_gym.grid.landscape import Landscape as Landscape
    from landscape_gym.grid.landscape import evaluate as evaluate
    from landscape_gym.grid.landscape import load_landscape as load_landscape
    from landscape_gym.grid.planes import Plane as Plane
    from landscape_gym.grid.planes import eigenvector_plane as eigenvector_plane
    from landscape_gym.grid.planes import random_plane as random_plane
    from landscape_gym.objectives.base import Objective as Objective
    from landscape_gym.objectives.pendulum import PendulumPolicy as PendulumPolicy
    from landscape_gym.objectives.pendulum import PendulumTrajectory as PendulumTrajectory
    from landscape_gym.objectives.policy import SB3PolicyObjective as SB3PolicyObjective
    from landscape_gym.objectives.torch_policy import TorchPolicyObjective as TorchPolicyObjective
    from landscape_gym.objectives.trajectory import TrajectoryObjective as TrajectoryObjective
    from landscape_gym.plotting import landscape_figure as landscape_figure
    from landscape_gym.plotting import save_figure as save_figure
    from landscape_gym.runs.data import find_runs as find_runs
    from landscape_gym.runs.data import load_run as load_run


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None and f"{__name__}.{name}" in _deprecation.MOVED_MODULES:  # landscape_gym.landscape, ...
        return import_module(f"{__name__}.{name}")
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_PUBLIC})
