"""Landscape logging for training loops (installed as ``landscape_gym.callbacks``).

* :class:`LandscapeLogger` - landscapes from any training loop: ``logger.step(global_step, policy)`` with a torch
  module; the worker, cadence, faults, files and TensorBoard layout of every adapter below (:mod:`.logger`).
* :class:`SliceSettings`, :class:`Cadence`, :class:`Analytics`, :class:`Storage`, :class:`Execution` - the logger's
  and the callback's settings in groups (``slices=``, ``cadence=``, ...), beside the plain keywords
  (:mod:`.settings`).
* :class:`LandscapeCallback` - a Stable-Baselines3 callback, a thin adapter over the logger: a 2D slice of the
  return landscape around the policy every N timesteps, into the run's TensorBoard (:mod:`.sb3`).
* :class:`CMAESLandscapeHook` - the same for the trajectory CMA-ES driver's per-generation hook
  (:mod:`.cmaes_hook`).
* :class:`LandscapeTensorBoardWriter` - one landscape as image, mesh and scalars under a fixed tag layout
  (:mod:`.tensorboard`).
* :class:`SliceFaults`, :class:`LandscapeWarning`, :class:`SliceError`, :data:`ON_ERROR` - skipped, late and
  failed slices: counted, warned about once, written to TensorBoard (:mod:`.faults`).
* :data:`MODES`, :data:`ON_FULL` - the SB3 callback's ``mode`` and ``on_full`` choices; its background worker
  process is :mod:`.background`, the queue around it :mod:`.runner`.
* :func:`load_snapshot_document` - a snapshot folder's ``snapshot.json`` (:mod:`.snapshot`).

All of them take their slices through :func:`landscape_gym.grid.slicing.take_slice` and time them with
:class:`landscape_gym.common.triggers.EveryN`. ``LandscapeCallback`` is imported on first use, so the CMA-ES hook does
not need Stable-Baselines3.

This folder is the package ``landscape_gym.callbacks`` (the ``package-dir`` mapping of ``pyproject.toml``);
imported under any other name (``import callbacks`` from the repository root) it refuses to load, since that
would be a second copy of every module and class.
"""

if __name__ != "landscape_gym.callbacks":
    raise ImportError(
        f"this folder is the package `landscape_gym.callbacks`, imported here as {__name__!r}: "
        "`import landscape_gym.callbacks` instead (a second copy under another name would hold different classes)"
    )

from typing import Any

from .background import MODES, ON_FULL
from .cmaes_hook import CMAESLandscapeHook
from .faults import ON_ERROR, LandscapeWarning, SliceError, SliceFaults
from .logger import LandscapeLogger
from .settings import Analytics, Cadence, Execution, SliceSettings, Storage
from .snapshot import load_snapshot_document
from .tensorboard import SCALAR_TAGS, TAGS, LandscapeTensorBoardWriter, landscape_scalars

__all__ = [
    "MODES",
    "ON_ERROR",
    "ON_FULL",
    "SCALAR_TAGS",
    "TAGS",
    "Analytics",
    "CMAESLandscapeHook",
    "Cadence",
    "Execution",
    "LandscapeCallback",
    "LandscapeLogger",
    "LandscapeTensorBoardWriter",
    "LandscapeWarning",
    "SliceError",
    "SliceFaults",
    "SliceSettings",
    "Storage",
    "landscape_scalars",
    "load_snapshot_document",
]


def __getattr__(name: str) -> Any:
    if name == "LandscapeCallback":
        from landscape_gym.callbacks.sb3 import LandscapeCallback

        return LandscapeCallback
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
