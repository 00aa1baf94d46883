"""The settings of a :class:`~landscape_gym.callbacks.logger.LandscapeLogger` (and the SB3 ``LandscapeCallback``)
in five groups, for code that keeps them apart or shares one group between runs:

- :class:`SliceSettings` (``slices=``): what a slice is: the grid, the evaluation episodes, the plane.
- :class:`Cadence` (``cadence=``): how often: every ``every_timesteps``, at the start, at the end.
- :class:`Analytics` (``analytics=``): what is analysed besides the grid: health probes, the optimizer's path.
- :class:`Storage` (``storage=``): where it is written: the run folder, the snapshots, the images' colour scale.
- :class:`Execution` (``execution=``): how slices run and what they may cost: the worker, its queue, the limits.

A group is plain data: its fields are the logger's keyword arguments of the same names, with the same defaults,
checked where the logger checks them. The plain keywords stay the common case
(``LandscapeLogger(env, every_timesteps=10_000, resolution=21)``); a group and one of its own keywords together
is a ``TypeError`` naming both::

    slices = SliceSettings(resolution=21, extent=0.5, n_episodes=5)
    LandscapeLogger("Hopper-v5", log_dir="runs/a", slices=slices, cadence=Cadence(every_timesteps=10_000))
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["GROUPS", "Analytics", "Cadence", "Execution", "SliceSettings", "Storage", "accepts_groups"]


@dataclass(frozen=True)
class SliceSettings:
    """What a slice is (the logger's arguments of the same names say more)."""

    resolution: int | tuple[int, int] = 11
    extent: float | tuple[float, float] = 1.0
    n_episodes: int = 1
    deterministic: bool = True
    max_steps: int | None = None
    normalization: str = "filter"
    bias: str = "zero"
    seed: int = 0
    renormalize: bool = False
    directions: str = "random"
    hessian_options: dict[str, Any] | None = None


@dataclass(frozen=True)
class Cadence:
    """How often a slice is taken, in the loop's step count."""

    every_timesteps: int = 50_000
    at_start: bool = True
    at_end: bool = True


@dataclass(frozen=True)
class Analytics:
    """What is analysed besides the grid's own health numbers."""

    health: tuple[str, ...] | str | None = ()
    path: bool = False
    path_every: int | None = None


@dataclass(frozen=True)
class Storage:
    """Where the landscapes are written, and the colour scale of their images."""

    log_dir: str | None = None
    save_dir: str | None = None
    save_model: bool = True
    hparams: dict[str, Any] | None = None
    color_limits: Any = "running"
    folder_in_use: str = "raise"


@dataclass(frozen=True)
class Execution:
    """How slices run (a background worker or the training thread) and what they may cost."""

    mode: str = "async"
    max_backlog: int = 4
    on_full: str = "wait"
    on_error: str = "warn"
    finish_timeout: float | None = None
    wait_at_end: bool = True
    max_overhead: float | None = None
    max_eval_seconds: float | None = None


GROUPS: dict[str, type] = {"slices": SliceSettings, "cadence": Cadence, "analytics": Analytics, "storage": Storage,
                           "execution": Execution}
"""The keyword of each group, and its class."""

_F = TypeVar("_F", bound=Callable[..., Any])


def accepts_groups(init: _F) -> _F:
    """Let ``init`` (the logger's ``__init__``) take the groups of :data:`GROUPS` by their keywords: each given
    group's fields become the keyword arguments of the same names before ``init`` runs (so every value is checked
    once, where the plain keyword is)."""

    @functools.wraps(init)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> None:
        for keyword, cls in GROUPS.items():
            group = kwargs.pop(keyword, None)
            if group is None:
                continue
            if not isinstance(group, cls):
                raise TypeError(f"`{keyword}` should be a {cls.__name__} or None. Received {type(group).__name__}")
            for name, value in vars(group).items():  # the fields, as they are (no copies)
                if name in kwargs:
                    raise TypeError(f"give `{name}` or `{keyword}=` (a {cls.__name__} holds it), not both")
                kwargs[name] = value
        init(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]
