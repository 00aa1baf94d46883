"""Landscape logging for training loops (installed as ``landscape_gym.callbacks``).

* :class:`LandscapeCallback` - a Stable-Baselines3 callback: a 2D slice of the return landscape around the
  policy every N timesteps, into the run's TensorBoard (:mod:`.sb3`).
* :class:`CMAESLandscapeHook` - the same for the trajectory CMA-ES driver's per-generation hook (:mod:`.cmaes`).
* :class:`LandscapeTensorBoardWriter` - one landscape as image, mesh and scalars under a fixed tag layout
  (:mod:`.tensorboard`).

``LandscapeCallback`` is imported on first use, so the CMA-ES hook does not need Stable-Baselines3.
"""

from typing import Any

from .cmaes import CMAESLandscapeHook
from .tensorboard import SCALAR_TAGS, TAGS, LandscapeTensorBoardWriter, landscape_scalars

__all__ = [
    "SCALAR_TAGS",
    "TAGS",
    "CMAESLandscapeHook",
    "LandscapeCallback",
    "LandscapeTensorBoardWriter",
    "landscape_scalars",
]


def __getattr__(name: str) -> Any:
    if name == "LandscapeCallback":
        from landscape_gym.callbacks.sb3 import LandscapeCallback

        return LandscapeCallback
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
