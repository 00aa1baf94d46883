"""What the types of the ``landscape-gym`` config cannot check, checked right after Hydra composes it.

Holds:

- :func:`validate`: ranges (seeds, budgets, grid sizes, cadences, the SB3 hyperparameters of
  :func:`~landscape_gym.cli.algos.check_sb3_config`), one field against another, a registered env id and a
  horizon of at least one control step. Every error is a ``ValueError`` whose message names the config key and
  what is allowed, raised before anything is built or trained; the command prints it as one line.

Used by :mod:`landscape_gym.cli.run` (``landscape-gym``) and :mod:`landscape_gym.cli.slice` (``landscape-gym-slice``, on
the run's config with the overrides given). Re-exported by :mod:`landscape_gym.cli.config`.
"""

from __future__ import annotations

import math
import re
from typing import Any

from omegaconf import OmegaConf

from landscape_gym.cli.algos import check_sb3_config
from landscape_gym.cli.choices import Algorithm, Normalization, Run
from landscape_gym.common.validation import check_int, check_number, check_seed

__all__ = ["check_env", "validate"]


def validate(cfg: Any, *, build_env: bool = True) -> None:
    """Check what the types cannot: ranges, budgets, one field against another, a registered env id, the horizon.

    Raises ``ValueError`` before anything is built; every message names the key and what is allowed, so
    ``landscape-gym total_timesteps=0`` says ``total_timesteps``. (Choices and types are checked by OmegaConf when
    Hydra composes.) With ``build_env`` (the default) the env is then made once with its wrapper stack
    (:func:`check_env`): a wrapper the env cannot take and an algorithm its action space cannot train are refused
    too, before any training.
    """
    if cfg.run == Run.pendulum_study:
        check_int(cfg.pendulum_study.resolution, "pendulum_study.resolution", low=3)
        return
    # numpy's legacy seeding (np.random.seed, which SB3's set_random_seed calls) takes 0 .. 2**32 - 1
    check_int(cfg.seed, "seed", low=0, high=2**32 - 1)
    _check_device(cfg.device)
    for name, value in cfg.budgets.items():
        check_int(value, f"budgets.{name}", low=1)
    for key in ("total_timesteps", "threads"):
        check_int(OmegaConf.select(cfg, key, default=None), key, low=1)
    check_int(cfg.checkpoint_every, "checkpoint_every", low=1, optional=True)
    _validate_landscape(cfg.landscape, cfg.algo.name)
    check_number(cfg.horizon_s, "horizon_s", low=0, low_open=True, optional=True)
    check_int(cfg.horizon_steps, "horizon_steps", low=1, optional=True)
    if cfg.algo.name == Algorithm.cmaes:
        check_number(cfg.algo.sigma0, "algo.sigma0", low=0, low_open=True)
        check_int(cfg.algo.popsize, "algo.popsize", low=2, optional=True)
        check_int(cfg.algo.n_knots, "algo.n_knots", low=2, optional=True)
        from landscape_gym.cli.config import CMAESConfig  # here: landscape_gym.cli.config imports this module

        CMAESConfig.check_knots(cfg.algo)  # a spline needs algo.n_knots or algo.knots_per_second, not both
    else:
        check_sb3_config(cfg.algo)
    import gymnasium as gym

    import landscape_gym  # noqa: F401  (registers the pendulum env)

    if cfg.env.id not in gym.registry:
        close = [k for k in gym.registry if cfg.env.id.lower().split("-")[0] in k.lower()][:5]
        hint = f" Similar ids: {close}" if close else ""
        raise ValueError(f"`env.id` {cfg.env.id!r} is not a registered Gymnasium env id.{hint}")
    if cfg.env.control_hz is not None:
        check_number(cfg.env.control_hz, "env.control_hz", low=0, low_open=True)
    check_number(cfg.env.step_seconds, "env.step_seconds", low=0, low_open=True, optional=True)
    _validate_wrappers(cfg.wrappers)
    from landscape_gym.cli.run_env import horizon_steps_of

    horizon = horizon_steps_of(cfg)  # refuses a horizon_s of less than one control step, naming `horizon_s`
    if build_env:
        check_env(cfg, horizon)


def _check_device(device: Any) -> None:
    """``device``: what SB3's ``get_device`` takes: ``"auto"`` or a torch device string (``"cpu"``, ``"cuda:0"``)."""
    if device == "auto":
        return
    import torch

    try:
        torch.device(str(device))
    except (RuntimeError, ValueError, TypeError):
        raise ValueError(f"`device` should be 'auto' or a torch device ('cpu', 'cuda', 'cuda:0', 'mps'). Received "
                         f"{device!r}") from None


def _validate_landscape(ls: Any, algo: str) -> None:
    """The ``landscape.*`` keys."""
    for key in ("episodes", "slices"):
        check_int(ls[key], f"landscape.{key}", low=1)
    check_int(ls.resolution, "landscape.resolution", low=3)
    check_int(ls.final_resolution, "landscape.final_resolution", low=3, optional=True)
    check_int(ls.final_episodes, "landscape.final_episodes", low=1, optional=True)
    # 0 would be a cadence that never moves on (a slice at every step), not "no cadence": null is that.
    check_int(ls.every_timesteps, "landscape.every_timesteps", low=1, optional=True)
    check_number(ls.extent, "landscape.extent", low=0, low_open=True)
    for key in ("max_overhead", "max_eval_seconds", "blur"):
        check_number(ls[key], f"landscape.{key}", low=0, low_open=True, optional=True)
    check_seed(ls.seed, "landscape.seed", optional=True)
    if ls.color_limits is not None and not (isinstance(ls.color_limits, str) and ls.color_limits in ("first",
                                                                                                      "running")):
        from landscape_gym.plotting.color_scale import check_color_limits

        check_color_limits(list(ls.color_limits) if not isinstance(ls.color_limits, str) else ls.color_limits,
                           "landscape.color_limits")
    _validate_health(ls.health)
    if algo == Algorithm.cmaes and ls.normalization in ("filter", "layer"):
        flat = ", ".join(n for n in Normalization if n not in ("filter", "layer"))
        raise ValueError(f"`landscape.normalization`='{ls.normalization}' needs a network's filters; "
                         f"a trajectory is a flat vector: use one of {flat}")


def _validate_health(health: Any) -> None:
    """``landscape.health``: a list of distinct probes of :data:`landscape_gym.analysis.health.PROBES`."""
    from landscape_gym.analysis.health import PROBES

    given = [] if health is None else list(health)
    bad = [h for h in given if h not in PROBES]
    if bad or len(set(given)) != len(given):
        raise ValueError(f"`landscape.health` should be a list of distinct probes out of {list(PROBES)} (empty: "
                         f"none). Received {given!r}")


def _validate_wrappers(w: Any) -> None:
    """The numbers of the ``wrappers.*`` options that are switched on, by their keys (the wrappers check them again)."""
    if w.alive_bonus.enabled:
        check_number(w.alive_bonus.bonus, "wrappers.alive_bonus.bonus")
        check_number(w.alive_bonus.termination_penalty, "wrappers.alive_bonus.termination_penalty", low=0)
    t = w.termination
    if t.enabled and str(t.kind) == "healthy_range":
        for kind in ("qpos", "qvel"):
            for joint, bounds in dict(t[f"{kind}_ranges"]).items():
                _check_range(bounds, f"wrappers.termination.{kind}_ranges.{joint}")
    if t.enabled and str(t.kind) == "predicate" and not (isinstance(t.predicate, str) and ":" in t.predicate):
        raise ValueError("`wrappers.termination.predicate` should be a 'module:function' (obs, info, unwrapped_env) "
                         f"-> bool with wrappers.termination.kind=predicate. Received {t.predicate!r}")


def _check_range(bounds: Any, key: str) -> None:
    """``[lo, hi]`` with ``lo < hi`` (either may be infinite: no bound on that side)."""
    values = list(bounds)
    if len(values) != 2 or any(not isinstance(v, int | float) or math.isnan(v) for v in values):
        raise ValueError(f"`{key}` should be a pair [lo, hi] of numbers. Received {values}")
    if not values[0] < values[1]:
        raise ValueError(f"`{key}` should be a pair [lo, hi] with lo < hi. Received {values}")


# The config key of each wrapper of the stack (run_env.env_factory_from_config), by its class name.
_WRAPPER_KEYS = {"TargetStateActions": "wrappers.pd", "DeterministicReset": "wrappers.determinism",
                 "HealthyRangeTermination": "wrappers.termination", "ObservationBoundsTermination":
                 "wrappers.termination", "EarlyTermination": "wrappers.termination",
                 "ExponentiatedReward": "wrappers.exp_reward", "AliveBonus": "wrappers.alive_bonus"}
# The errors a wrapper or gymnasium.make raise for arguments they cannot take (an unknown joint, a missing module).
_BUILD_ERRORS = (ValueError, TypeError, KeyError, ImportError, AttributeError)


def check_env(cfg: Any, horizon: int | None = None) -> None:
    """Make the run's env once, wrapper by wrapper, and check that ``cfg.algo`` can train on it.

    A base env that ``gymnasium.make`` refuses names ``env.id`` / ``env.kwargs``; a wrapper that refuses the env
    or its arguments names its ``wrappers.<name>`` key (``wrappers.pd`` needs a MuJoCo env); an algorithm that
    cannot train on the action space names ``algo`` and the ones that can
    (:func:`~landscape_gym.cli.algos.check_action_space`); a dict observation space needs
    ``algo.policy=MultiInputPolicy``. Raises ``ValueError``; the env is closed again.
    """
    from landscape_gym.cli.algos import check_action_space
    from landscape_gym.cli.run_env import env_factory_from_config

    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=horizon, seed=cfg.seed)
    env_name = cfg.env.name
    try:
        env = make.replace(wrappers=())()
    except _BUILD_ERRORS as e:
        made = f"`env.id`={cfg.env.id!r} with env.kwargs={dict(cfg.env.kwargs)!r} cannot be made"
        raise ValueError(_renamed(e, "env", ("id", "kwargs", "control_hz"), made)) from None
    try:
        for spec in make.wrappers:
            name = spec.cls.rsplit(":", 1)[-1].rsplit(".", 1)[-1]
            key = _WRAPPER_KEYS.get(name, "wrappers")
            try:
                env = spec.build(env)
            except _BUILD_ERRORS as e:
                fields = tuple(spec.kwargs) + tuple(k.replace("_ranges", "") for k in spec.kwargs)
                raise ValueError(_renamed(e, key, fields, f"`{key}` ({name}) cannot wrap env={env_name}")) from None
        algo = str(cfg.algo.name)
        check_action_space(algo, env.action_space, env_name)
        import gymnasium as gym

        policy = getattr(cfg.algo, "policy", None)
        if isinstance(env.observation_space, gym.spaces.Dict) and policy in ("MlpPolicy", "CnnPolicy"):
            raise ValueError(f"`algo.policy`={policy} cannot read the dict observations of env={env_name} "
                             f"({env.observation_space}): use algo.policy=MultiInputPolicy")
        if algo != "cmaes":
            _check_policy(cfg.algo, env, env_name)
        else:
            _check_trajectory(cfg.algo, env, env_name, horizon)
    finally:
        env.close()


def _check_trajectory(algo: Any, env: Any, env_name: str, horizon: int | None) -> None:
    """CMA-ES on ``env``: ``algo.n_knots`` within the horizon, ``algo.engine=mujoco`` only where it reproduces the env
    (:func:`landscape_gym.engines.mujoco_model.fast_path_support`, what the objective's engine choice asks)."""
    steps = horizon if horizon is not None else getattr(env.spec, "max_episode_steps", None)
    if str(algo.parameterization) == "spline" and algo.n_knots is not None and steps is not None \
            and int(algo.n_knots) > int(steps):
        raise ValueError(f"`algo.n_knots` should be <= the horizon's {steps} control steps (a knot per step at "
                         f"most). Received {algo.n_knots}")
    if str(algo.engine) == "mujoco":
        from landscape_gym.engines.mujoco_model import fast_path_support

        ok, reason = fast_path_support(env)
        if not ok:
            raise ValueError(f"`algo.engine`=mujoco is not available for env={env_name}: {reason}; use "
                             "algo.engine=auto (the generic engine where MuJoCo's does not apply) or generic")


def _check_policy(algo: Any, env: Any, env_name: str) -> None:
    """Build the SB3 policy of ``algo`` on ``env``'s spaces once, as SB3 will, without and with
    ``algo.policy_kwargs``: a policy that cannot read the observations names ``algo.policy`` (``CnnPolicy`` needs
    images), keyword arguments it does not take name ``algo.policy_kwargs``.

    The policy is what ``<Algo>.policy_aliases[algo.policy]`` maps to, called as SB3's ``_setup_model`` calls it:
    ``(observation_space, action_space, lr_schedule, **policy_kwargs)``, with ``use_sde=False`` where the
    algorithm supports gSDE (PPO, A2C, SAC). No replay buffer, no optimizer step.
    """
    from omegaconf import OmegaConf
    from stable_baselines3.common.preprocessing import is_image_space

    from landscape_gym.cli.algos import sb3_class
    from landscape_gym.common.threads import torch_threads

    space = env.observation_space
    if str(algo.policy) == "CnnPolicy" and not is_image_space(space, check_channels=False):
        raise ValueError(f"`algo.policy`=CnnPolicy needs image observations (a uint8 Box of shape (H, W, C)); "
                         f"env={env_name} has {space}: use algo.policy=MlpPolicy")
    name = str(algo.name)
    cls = sb3_class(name)
    policy_cls = cls.policy_aliases[str(algo.policy)]
    base = {"use_sde": False} if name in ("ppo", "a2c", "sac") else {}
    kwargs = OmegaConf.to_container(algo.policy_kwargs) if OmegaConf.is_config(algo.policy_kwargs) else \
        dict(algo.policy_kwargs)
    lr = float(algo.learning_rate)
    for key, extra in (("algo.policy", {}), ("algo.policy_kwargs", kwargs)):
        if key == "algo.policy_kwargs" and not extra:
            return
        try:
            with torch_threads(1):  # a few small layers: not worth torch's thread pool (the run pins it later)
                policy_cls(env.observation_space, env.action_space, lambda _, lr=lr: lr, **{**base, **extra})
        except (TypeError, ValueError, AssertionError, KeyError, AttributeError) as e:
            text = " ".join(str(e).split()) or type(e).__name__
            given = f"={algo.policy}" if key == "algo.policy" else f"={extra!r}"
            raise ValueError(f"`{key}`{given} cannot build the {cls.__name__} policy {policy_cls.__name__} on "
                             f"env={env_name} ({env.observation_space} observations): {text}") from None


def _renamed(error: BaseException, prefix: str, fields: tuple[str, ...], context: str) -> str:
    """``error``'s message, the argument it names made a config key (`bonus` -> `wrappers.alive_bonus.bonus`).

    A message that starts with another name (or none) is put after ``context``.
    """
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, KeyError | ImportError | AttributeError):
        text = f"{type(error).__name__}: {text}"
    match = re.match(r"`([A-Za-z_][A-Za-z0-9_]*)((?:\[[^\]]*\])*)`", text)
    if match and match.group(1) in fields:
        return f"`{prefix}.{match.group(1)}{match.group(2)}`{text[match.end():]}"
    return f"{context}: {text}"
