"""The benchmarks' env, made one way: Hopper-v5 at the paper's 20 Hz control rate (§8), as an ``EnvFactory``.

``termination=False`` (the default) turns Hopper's unhealthy-state termination off, so every method of a benchmark
simulates the same steps; ``fixed_start=True`` resets to the nominal pose every episode (a deterministic reset), so
repeated evaluations of one point are equal. The scripts import it as a sibling module (``python scripts/x.py``
puts ``scripts/`` first on ``sys.path``).
"""

from __future__ import annotations

from landscape_gym.envs.factory import EnvFactory, deterministic_reset

NO_TERMINATION = {"terminate_when_unhealthy": False}


def hopper(horizon: int, *, control_hz: int = 20, termination: bool = False, fixed_start: bool = True) -> EnvFactory:
    """Hopper-v5 episodes of ``horizon`` control steps at ``control_hz``."""
    return EnvFactory("Hopper-v5", control_hz=control_hz, max_episode_steps=horizon,
                      kwargs={} if termination else dict(NO_TERMINATION),
                      wrappers=(deterministic_reset(seed=0),) if fixed_start else ())
