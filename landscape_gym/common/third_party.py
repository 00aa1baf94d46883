"""Third-party output that no user can act on, filtered at every entry point that runs envs.

Holds:

- :func:`quiet_third_party_noise`: MuJoCo's C-level warnings are routed into Python's ``warnings`` (so they can
  be filtered like any other) and one precise filter hides MuJoCo's ``settotalmass`` deprecation notice, printed
  at every ``gym.make`` of HalfCheetah-v5 about Gymnasium's own model file. The commands call it at their entry
  points (:mod:`landscape_gym.cli.console`), the SB3 callback's worker process at its start-up
  (:func:`landscape_gym.callbacks.background.serve`). Idempotent, per process.
- :class:`MujocoWarning`: the category MuJoCo's C warnings are issued under.
- :data:`SETTOTALMASS`: the notice's start (a regular expression).

MuJoCo prints its warnings from C (``mju_warning``: "WARNING: compiler attribute 'settotalmass' is deprecated ...")
straight to the terminal, so ``warnings.filterwarnings`` cannot see them. ``mujoco.set_mju_user_warning`` installs
a Python callback that receives every such message instead of the print (checked in MuJoCo's ``bindings_test.py``,
``test_mju_user_warning_callback_receives_warnings``); ours issues it as a :class:`MujocoWarning`. Every other
MuJoCo warning (an unstable simulation, ...) is still shown, once per message, by Python's default filter.

A foundation module: standard library only at module level; mujoco is imported when the function runs.
"""

from __future__ import annotations

import sys
import warnings

__all__ = ["SETTOTALMASS", "MujocoWarning", "quiet_third_party_noise"]

SETTOTALMASS = r"compiler attribute 'settotalmass' is deprecated"
"""The start of MuJoCo's deprecation notice about Gymnasium's ``half_cheetah.xml`` (a regular expression)."""

_installed = False


class MujocoWarning(UserWarning):
    """A warning MuJoCo issued from C (``mju_warning``), routed into Python's ``warnings``."""


def _forward(message: str) -> None:
    try:
        warnings.warn(message.strip(), MujocoWarning, stacklevel=2)
    except Exception:  # `-W error`: never raise back into MuJoCo's C code; print it as MuJoCo would have
        print(f"WARNING: {message.strip()}", file=sys.stderr)


def quiet_third_party_noise() -> None:
    """Route MuJoCo's C warnings into ``warnings`` and filter the ``settotalmass`` notice (idempotent)."""
    global _installed
    if _installed:
        return
    _installed = True
    warnings.filterwarnings("ignore", message=SETTOTALMASS, category=MujocoWarning)
    try:
        import mujoco
    except ImportError:  # pragma: no cover - mujoco is a dependency
        return
    mujoco.set_mju_user_warning(_forward)
