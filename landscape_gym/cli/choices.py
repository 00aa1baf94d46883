"""The choices of the ``landscape-gym`` config, each an Enum built from the constant of the module that implements it.

Holds:

- :class:`Choice`: the base of every choice Enum: a ``str`` equal to its member name, printed as it
  (``f"{Variant.sep}"`` and ``str(Variant.sep)`` are ``"sep"``, ``Variant.sep == "sep"``, JSON writes ``"sep"``).
- :data:`ALGORITHMS`, :data:`RUNS`: the app's own lists (``algo.name``, ``run``).
- One Enum per choice field of :mod:`landscape_gym.cli.config`: :data:`Run`, :data:`Algorithm`, :data:`Variant`
  (:data:`landscape_gym.cmaes.VARIANTS`), :data:`Parameterization`
  (:data:`landscape_gym.objectives.trajectory.PARAMETERIZATIONS`), :data:`Engine`
  (:data:`landscape_gym.engines.ENGINES`), :data:`Normalization` (``"auto"`` and
  :data:`landscape_gym.grid.planes.NORMALIZATIONS`), :data:`TerminationKind`
  (:data:`landscape_gym.wrappers.termination.KINDS`), :data:`ExpRewardMode`
  (:data:`landscape_gym.wrappers.exp_reward.MODES`), :data:`PDUpdate` and :data:`PDEnvAction`
  (:data:`landscape_gym.wrappers.pd_control.UPDATES`, ``ENV_ACTIONS``), :data:`SliceMode` and :data:`OnError`
  (:data:`landscape_gym.callbacks.background.MODES`, :data:`landscape_gym.callbacks.faults.ON_ERROR`).

A field typed by one of them makes OmegaConf convert the YAML string by member name when Hydra composes, so a
misspelt choice fails there, naming the key and the allowed values, exactly like a misspelt key. Because a member is
a ``str``, code downstream of the config receives the same strings as the YAML gives.

Example:
    >>> from omegaconf import OmegaConf
    >>> from landscape_gym.cli.config import CMAESConfig
    >>> cfg = OmegaConf.structured(CMAESConfig)
    >>> cfg.variant = "sep"
    >>> cfg.variant == "sep", f"{cfg.variant}"
    (True, 'sep')
    >>> cfg.variant = "sepp"  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    omegaconf.errors.ValidationError: Invalid value 'sepp', expected one of [full, sep, vkd]
    ...
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum

from landscape_gym.callbacks.background import MODES as SLICE_MODES
from landscape_gym.callbacks.faults import ON_ERROR
from landscape_gym.cmaes import VARIANTS
from landscape_gym.engines import ENGINES
from landscape_gym.grid.planes import NORMALIZATIONS
from landscape_gym.objectives.trajectory import PARAMETERIZATIONS
from landscape_gym.wrappers import exp_reward, pd_control, termination

__all__ = [
    "ALGORITHMS",
    "RUNS",
    "Algorithm",
    "Choice",
    "Engine",
    "ExpRewardMode",
    "Normalization",
    "OnError",
    "PDEnvAction",
    "PDUpdate",
    "Parameterization",
    "Run",
    "SliceMode",
    "TerminationKind",
    "Variant",
]

ALGORITHMS: tuple[str, ...] = ("ppo", "a2c", "sac", "td3", "ddpg", "cmaes")  # the SB3 ones: app_algos.SB3_CLASSES
RUNS: tuple[str, ...] = ("train", "pendulum_study")


class Choice(str, Enum):
    """A config choice: a ``str`` equal to its member name (``enum.StrEnum`` of Python 3.11, here for 3.10 too)."""

    __str__ = str.__str__
    __format__ = str.__format__


def _choices(name: str, values: Iterable[str]) -> type[Choice]:
    return Choice(name, {v: v for v in values}, module=__name__, qualname=name)  # type: ignore[return-value]


Run = _choices("Run", RUNS)
Algorithm = _choices("Algorithm", ALGORITHMS)
Variant = _choices("Variant", VARIANTS)
# PD targets are the `wrappers=pd` option of the app, so the objective's own "pd" and "pd_spline" are not offered.
Parameterization = _choices("Parameterization", (p for p in PARAMETERIZATIONS if not p.startswith("pd")))
Engine = _choices("Engine", ENGINES)
Normalization = _choices("Normalization", ("auto", *NORMALIZATIONS))  # auto: filter (a policy), unit (a trajectory)
TerminationKind = _choices("TerminationKind", termination.KINDS)
ExpRewardMode = _choices("ExpRewardMode", exp_reward.MODES)
PDUpdate = _choices("PDUpdate", pd_control.UPDATES)
PDEnvAction = _choices("PDEnvAction", pd_control.ENV_ACTIONS)
SliceMode = _choices("SliceMode", SLICE_MODES)
OnError = _choices("OnError", ON_ERROR)
