"""The env of a ``landscape-gym`` run, built from its config: the base env and its wrapper stack, as data.

Holds:

- :func:`env_factory_from_config`: ``env`` and ``wrappers`` of a :class:`~landscape_gym.cli.config.Config` as one
  :class:`~landscape_gym.envs.factory.EnvFactory`: the base env at its control rate and time limit, then the
  reformulation wrappers spelled out as :class:`~landscape_gym.envs.factory.WrapperSpec` entries, innermost first:
  PD targets (§5), deterministic reset (§9.4), early termination (§7), exponentiated reward (§6, eq 4), alive
  bonus and termination penalty (§7). The factory is plain data: it pickles to worker processes and
  round-trips through JSON (``to_dict``/``from_dict``).
- :func:`horizon_steps_of`: the episode length in control steps (``horizon_steps``, or ``horizon_s`` over the
  control step).

The training loops, the callbacks and the offline command all make the run's env through this one factory.

Example:
    >>> from landscape_gym.cli.config import EnvConfig, WrappersConfig
    >>> wrappers = WrappersConfig()
    >>> wrappers.determinism.enabled = True
    >>> make = env_factory_from_config(EnvConfig(name="hopper", id="Hopper-v5", control_hz=20), wrappers,
    ...                                max_episode_steps=100, seed=0)
    >>> [w.cls for w in make.wrappers]
    ['landscape_gym.wrappers:DeterministicReset']
    >>> env = make()
    >>> env.unwrapped.frame_skip, env.spec.max_episode_steps
    (25, 100)
"""

from __future__ import annotations

from typing import Any

from landscape_gym.cli.config import Config, EnvConfig, WrappersConfig
from landscape_gym.common.validation import check_int, check_seed
from landscape_gym.envs.factory import EnvFactory, WrapperSpec, deterministic_reset, horizon_in_steps

__all__ = ["env_factory_from_config", "horizon_steps_of"]

_WRAPPERS = "landscape_gym.wrappers"


def _ranges(ranges: dict[str, list[float]]) -> dict[str, list[float]] | None:
    """``{joint name or qpos/qvel index: [lo, hi]}``; a digit key stays a string (the wrapper reads it as an index)."""
    return {str(k): [float(v[0]), float(v[1])] for k, v in ranges.items()} or None


def _termination(t: Any) -> WrapperSpec:
    from landscape_gym.wrappers.termination import KINDS

    if t.kind == "healthy_range":
        kwargs: dict[str, Any] = {"qpos_ranges": _ranges(t.qpos_ranges), "qvel_ranges": _ranges(t.qvel_ranges),
                                  "use_env_is_healthy": bool(t.use_env_is_healthy)}
    elif t.kind == "observation_bounds":  # an empty bound is left out: the wrapper's default is -inf / +inf
        kwargs = {"indices": None if t.indices is None else [int(i) for i in t.indices]}
        kwargs.update({k: [float(b) for b in getattr(t, k)] for k in ("low", "high") if getattr(t, k)})
    else:
        kwargs = {"predicate": t.predicate}
    return WrapperSpec(f"{_WRAPPERS}:{KINDS[str(t.kind)]}", kwargs)


def env_factory_from_config(env_cfg: EnvConfig, wrappers_cfg: WrappersConfig, *, max_episode_steps: int | None,
                            seed: int) -> EnvFactory:
    """The run's env as an :class:`~landscape_gym.envs.factory.EnvFactory`: ``env_cfg``, then ``wrappers_cfg``.

    Args:
        env_cfg: the env (``gymnasium.make(env_cfg.id, **env_cfg.kwargs)`` at ``env_cfg.control_hz``).
        wrappers_cfg: which wrappers are on and their arguments; applied innermost first: pd, determinism,
            termination, exp_reward, alive_bonus.
        max_episode_steps: the time limit (the horizon), or ``None`` for the env's own.
        seed: the seed of every reset when ``determinism`` is on.

    Every value is a plain ``str``, number, list or dict (choices are passed by value), so the factory is JSON data.
    """
    from omegaconf import OmegaConf

    if OmegaConf.is_config(env_cfg):
        env_cfg = OmegaConf.to_object(env_cfg)
    if OmegaConf.is_config(wrappers_cfg):
        wrappers_cfg = OmegaConf.to_object(wrappers_cfg)
    check_int(max_episode_steps, "max_episode_steps", low=1, optional=True)
    seed = check_seed(seed)
    w = wrappers_cfg
    stack: list[WrapperSpec] = []
    if w.pd.enabled:  # actions are target joint positions (§5)
        stack.append(WrapperSpec(f"{_WRAPPERS}:TargetStateActions", {
            "kp": float(w.pd.kp), "kd": float(w.pd.kd), "update": str(w.pd.update),
            "env_action": str(w.pd.env_action)}))
    if w.determinism.enabled:  # the same initial state every episode (§9.4); "auto": zero noise where the env has it
        zero = w.determinism.zero_reset_noise
        stack.append(deterministic_reset(seed, zero_reset_noise="auto" if zero is None else bool(zero)))
    if w.termination.enabled:  # early termination (§7)
        stack.append(_termination(w.termination))
    if w.exp_reward.enabled:  # exponentiated reward (§6, eq 4)
        r = w.exp_reward
        stack.append(WrapperSpec(f"{_WRAPPERS}:ExponentiatedReward", {
            "cost_terms": r.cost_terms, "weights": dict(r.weights) or None, "mode": str(r.mode),
            "cost_kwargs": dict(r.cost_kwargs) or None}))
    if w.alive_bonus.enabled:  # alive bonus and termination penalty (§7)
        a = w.alive_bonus
        stack.append(WrapperSpec(f"{_WRAPPERS}:AliveBonus", {
            "bonus": float(a.bonus), "termination_penalty": float(a.termination_penalty)}))
    return EnvFactory(env_cfg.id, kwargs=dict(env_cfg.kwargs), control_hz=env_cfg.control_hz,
                      max_episode_steps=max_episode_steps, wrappers=tuple(stack))


def horizon_steps_of(cfg: Config) -> int | None:
    """The episode length in control steps: ``horizon_steps``, or ``horizon_s`` over the control step, or None.

    The control step is ``env.step_seconds``, else ``1 / env.control_hz``, else the ``dt`` of the env itself. A
    ``horizon_s`` shorter than one control step is refused (``ValueError`` naming ``horizon_s``).
    """
    if cfg.horizon_steps is not None:
        return int(cfg.horizon_steps)
    if cfg.horizon_s is None:
        return None
    dt = cfg.env.step_seconds or (1.0 / cfg.env.control_hz if cfg.env.control_hz else None)
    if dt is None:
        probe = env_factory_from_config(cfg.env, WrappersConfig(), max_episode_steps=None, seed=cfg.seed)()
        dt = getattr(probe.unwrapped, "dt", None)
        probe.close()
    if dt is None:
        raise ValueError(f"`horizon_s` needs the control step of {cfg.env.id!r}: set env.step_seconds, or give "
                         "horizon_steps instead")
    return horizon_in_steps(cfg.horizon_s, float(dt))  # refuses less than one step, naming `horizon_s`
