"""The Stable-Baselines3 algorithms of the ``landscape-gym`` command: one structured config each, with SB3's defaults.

Holds:

- :class:`PPOConfig`, :class:`A2CConfig` (on-policy) and :class:`SACConfig`, :class:`TD3Config`,
  :class:`DDPGConfig` (off-policy, with a replay buffer): every SB3 algorithm that has an actor
  (:data:`landscape_gym.objectives.sb3_actor.SUPPORTED_ALGORITHMS`; DQN, whose Q-network the objectives slice
  too, is not an option of the command yet). Each field is a keyword argument
  of the SB3 class of the same name, with the default of its ``__init__`` (``stable_baselines3/<algo>/<algo>.py``,
  SB3 2.x), so ``algo=td3`` trains what ``TD3("MlpPolicy", env)`` trains.
- :data:`SB3_CLASSES`: ``algo.name`` -> the SB3 class name; :data:`OFF_POLICY`: the ones with a replay buffer.
- :func:`sb3_class`, :func:`sb3_kwargs`: the class and the constructor arguments of a config.
- :func:`check_sb3_config`: the ranges SB3 needs (or asserts deep inside ``learn()``), checked before anything is
  built, each error naming its key (``algo.n_steps``).

Example:
    >>> cfg = TD3Config()
    >>> sb3_class("td3").__name__, sb3_kwargs(cfg)["policy_delay"], cfg.learning_rate
    ('TD3', 2, 0.001)
    >>> cfg.gamma = 2.0
    >>> check_sb3_config(cfg)
    Traceback (most recent call last):
    ...
    ValueError: `algo.gamma` should be a finite number >= 0 and <= 1. Received 2.0
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from landscape_gym.cli.choices import Algorithm
from landscape_gym.common.validation import check_choice, check_int, check_number

__all__ = [
    "ACTION_SPACES",
    "OFF_POLICY",
    "POLICIES",
    "SB3_CLASSES",
    "A2CConfig",
    "DDPGConfig",
    "PPOConfig",
    "SACConfig",
    "SB3Config",
    "TD3Config",
    "check_action_space",
    "check_sb3_config",
    "sb3_class",
    "saved_algorithms",
    "sb3_kwargs",
]

SB3_CLASSES: dict[str, str] = {"ppo": "PPO", "a2c": "A2C", "sac": "SAC", "td3": "TD3", "ddpg": "DDPG"}
"""``algo.name`` -> the class of ``stable_baselines3`` that trains it."""
OFF_POLICY: frozenset[str] = frozenset({"sac", "td3", "ddpg"})
"""The algorithms with a replay buffer (saved with every checkpoint)."""
POLICIES: tuple[str, ...] = ("MlpPolicy", "CnnPolicy", "MultiInputPolicy")
"""SB3's policy names (every algorithm above registers these three)."""
_NOT_KWARGS = frozenset({"name", "n_envs", "policy_kwargs"})  # fields of ours that are no SB3 keyword


@dataclass
class SB3Config:
    """What every SB3 algorithm of the app has."""

    name: Algorithm = Algorithm.ppo
    """Algorithm name (fixed by the option)."""
    policy: str = "MlpPolicy"
    """SB3 policy class name."""
    learning_rate: float = 3e-4
    """Optimizer learning rate (> 0)."""
    gamma: float = 0.99
    """Discount factor, in [0, 1]."""
    n_envs: int = 1
    """Parallel training env copies (DummyVecEnv)."""
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    """SB3 policy_kwargs (e.g. {net_arch: [64, 64]}); empty keeps SB3's default network."""


@dataclass
class PPOConfig(SB3Config):
    """Stable-Baselines3 PPO with SB3's defaults (what the paper used)."""

    name: Algorithm = Algorithm.ppo
    """Algorithm name (fixed)."""
    n_steps: int = 2048
    """Env steps per rollout (per env)."""
    batch_size: int = 64
    """Minibatch size (> 1: SB3 normalizes the advantage over it)."""
    n_epochs: int = 10
    """Epochs over each rollout."""
    gae_lambda: float = 0.95
    """GAE lambda, in [0, 1]."""
    clip_range: float = 0.2
    """PPO clipping parameter (> 0)."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient (>= 0)."""
    vf_coef: float = 0.5
    """Value loss coefficient (>= 0)."""
    max_grad_norm: float = 0.5
    """Gradient clipping norm (> 0)."""


@dataclass
class A2CConfig(SB3Config):
    """Stable-Baselines3 A2C with SB3's defaults."""

    name: Algorithm = Algorithm.a2c
    """Algorithm name (fixed)."""
    learning_rate: float = 7e-4
    """RMSprop learning rate (> 0)."""
    n_steps: int = 5
    """Env steps per update (per env)."""
    gae_lambda: float = 1.0
    """GAE lambda, in [0, 1] (1: classic advantage)."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient (>= 0)."""
    vf_coef: float = 0.5
    """Value loss coefficient (>= 0)."""
    max_grad_norm: float = 0.5
    """Gradient clipping norm (> 0)."""
    rms_prop_eps: float = 1e-5
    """RMSprop epsilon (> 0)."""
    use_rms_prop: bool = True
    """RMSprop (true) or Adam (false)."""
    normalize_advantage: bool = False
    """Normalize the advantage."""


@dataclass
class OffPolicyConfig(SB3Config):
    """What SAC, TD3 and DDPG share: a replay buffer and soft target updates."""

    learning_rate: float = 1e-3
    """Adam learning rate (> 0)."""
    buffer_size: int = 1_000_000
    """Replay buffer size (saved with every checkpoint: it is what resuming an off-policy run needs)."""
    learning_starts: int = 100
    """Env steps before the first gradient step (>= 0)."""
    batch_size: int = 256
    """Minibatch size."""
    tau: float = 0.005
    """Target network soft-update coefficient, in [0, 1]."""
    train_freq: int = 1
    """Env steps between updates."""
    gradient_steps: int = 1
    """Gradient steps per update; -1: as many as env steps collected."""


@dataclass
class SACConfig(OffPolicyConfig):
    """Stable-Baselines3 SAC with SB3's defaults (what the paper used)."""

    name: Algorithm = Algorithm.sac
    """Algorithm name (fixed)."""
    learning_rate: float = 3e-4
    """Adam learning rate (> 0)."""
    ent_coef: str = "auto"
    """Entropy coefficient: "auto", "auto_0.1" (learned from 0.1) or a number written as a string ("0.2")."""


@dataclass
class TD3Config(OffPolicyConfig):
    """Stable-Baselines3 TD3 with SB3's defaults."""

    name: Algorithm = Algorithm.td3
    """Algorithm name (fixed)."""
    policy_delay: int = 2
    """Critic updates per actor (and target) update."""
    target_policy_noise: float = 0.2
    """Std of the target policy smoothing noise (>= 0)."""
    target_noise_clip: float = 0.5
    """Limit of the absolute value of that noise (>= 0)."""


@dataclass
class DDPGConfig(OffPolicyConfig):
    """Stable-Baselines3 DDPG with SB3's defaults (TD3 with one critic, no delay and no target noise)."""

    name: Algorithm = Algorithm.ddpg
    """Algorithm name (fixed)."""


def sb3_class(name: str) -> type:
    """The ``stable_baselines3`` class of ``algo.name`` (imported here: SB3 loads torch)."""
    import stable_baselines3

    return getattr(stable_baselines3, SB3_CLASSES[check_choice(name, "algo.name", tuple(SB3_CLASSES))])


def sb3_kwargs(algo: SB3Config) -> dict[str, Any]:
    """The keyword arguments of the SB3 constructor: every field but ``name``, ``n_envs``, ``policy_kwargs``.

    ``policy_kwargs`` becomes ``None`` when empty (SB3's default network); SAC's ``ent_coef`` is a float unless it
    is ``"auto..."``.
    """
    out = {f.name: getattr(algo, f.name) for f in dataclasses.fields(algo) if f.name not in _NOT_KWARGS}
    out["policy_kwargs"] = dict(algo.policy_kwargs) or None
    if isinstance(algo, SACConfig) and not str(algo.ent_coef).startswith("auto"):
        out["ent_coef"] = float(algo.ent_coef)
    return out


def _check_sac_ent_coef(value: str, key: str) -> None:
    """"auto", "auto_<x>" or "<x>", with x > 0 (SB3 asserts a positive initial value, and log(x) needs it)."""
    text = str(value)
    number = text[len("auto_"):] if text.startswith("auto_") else None if text == "auto" else text
    if number is None:
        return
    try:
        x = float(number)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"`{key}` should be 'auto', 'auto_<x>' or '<x>' with a number x > 0. Received {value!r}")


# (field, check keyword arguments): the bounds SB3 needs. A learning rate, clip range or gradient norm of 0 trains
# nothing; SB3 asserts batch_size > 1 for PPO (the advantage is normalized over a minibatch).
_INT_BOUNDS: dict[str, dict[str, int]] = {
    "n_envs": {"low": 1}, "n_steps": {"low": 1}, "n_epochs": {"low": 1}, "buffer_size": {"low": 1},
    "learning_starts": {"low": 0}, "train_freq": {"low": 1}, "policy_delay": {"low": 1},
}
_NUMBER_BOUNDS: dict[str, dict[str, Any]] = {
    "learning_rate": {"low": 0, "low_open": True}, "gamma": {"low": 0, "high": 1},
    "gae_lambda": {"low": 0, "high": 1}, "tau": {"low": 0, "high": 1}, "clip_range": {"low": 0, "low_open": True},
    "vf_coef": {"low": 0}, "max_grad_norm": {"low": 0, "low_open": True}, "rms_prop_eps": {"low": 0, "low_open": True},
    "target_policy_noise": {"low": 0}, "target_noise_clip": {"low": 0},
}


def check_sb3_config(algo: Any, prefix: str = "algo") -> None:
    """Refuse hyperparameters SB3 cannot train with, naming the key (``algo.learning_rate``) and what is allowed.

    Raises ``ValueError``. Works on the dataclass and on the composed ``DictConfig`` alike.
    """
    check_choice(algo.policy, f"{prefix}.policy", POLICIES)
    names = [k for k in (algo.keys() if hasattr(algo, "keys") else (f.name for f in dataclasses.fields(algo)))]
    for name in names:
        value, key = getattr(algo, name), f"{prefix}.{name}"
        if name in _INT_BOUNDS:
            check_int(value, key, **_INT_BOUNDS[name])
        elif name in _NUMBER_BOUNDS:
            check_number(value, key, **_NUMBER_BOUNDS[name])
    if isinstance(getattr(algo, "ent_coef", None), float | int):
        check_number(algo.ent_coef, f"{prefix}.ent_coef", low=0)
    elif "ent_coef" in names:
        _check_sac_ent_coef(algo.ent_coef, f"{prefix}.ent_coef")
    if "gradient_steps" in names and algo.gradient_steps != -1:
        check_int(algo.gradient_steps, f"{prefix}.gradient_steps", low=1)
    if "batch_size" in names:
        on_policy = "n_epochs" in names  # PPO: the advantage is normalized over a minibatch, which needs 2 samples
        check_int(algo.batch_size, f"{prefix}.batch_size", low=2 if on_policy else 1)
    if "n_epochs" in names and algo.n_steps * algo.n_envs < 2:
        raise ValueError(f"`{prefix}.n_steps` x `{prefix}.n_envs` should be > 1 (PPO normalizes the advantage over "
                         f"a rollout). Received {algo.n_steps} x {algo.n_envs}")


# -- what an algorithm can train on, and what a saved model was trained with -------------------------------------
ACTION_SPACES: dict[str, tuple[str, ...]] = {
    "ppo": ("Box", "Discrete", "MultiDiscrete", "MultiBinary"),
    "a2c": ("Box", "Discrete", "MultiDiscrete", "MultiBinary"),
    "sac": ("Box",), "td3": ("Box",), "ddpg": ("Box",), "cmaes": ("Box",),
}
"""``algo.name`` -> the ``gymnasium.spaces`` classes of the action spaces it trains on: the ``supported_action_spaces``
each SB3 class passes to its base class (``stable_baselines3/<algo>/<algo>.py``, SB3 2.x); CMA-ES perturbs an action
sequence continuously (:class:`~landscape_gym.objectives.trajectory.TrajectoryObjective` needs a ``Box``)."""


def check_action_space(algo: str, space: Any, env: str) -> None:
    """Refuse an ``algo`` that cannot train on the action ``space`` of ``env``, naming the key and the algos that can.

    >>> from gymnasium.spaces import Discrete
    >>> check_action_space("sac", Discrete(2), "cartpole")
    Traceback (most recent call last):
    ...
    ValueError: `algo=sac` needs a continuous (Box) action space; env=cartpole has Discrete(2): use algo=ppo or algo=a2c
    """
    kind = type(space).__name__
    allowed = ACTION_SPACES[str(algo)]
    if kind in allowed:
        return
    others = [f"algo={a}" for a, kinds in ACTION_SPACES.items() if kind in kinds]
    needs = "a continuous (Box) action space" if allowed == ("Box",) else f"an action space of {', '.join(allowed)}"
    hint = f": use {' or '.join(others)}" if others else f": no algorithm of the app trains on a {kind} action space"
    raise ValueError(f"`algo={algo}` needs {needs}; env={env} has {space}{hint}")


_SIGNATURES: dict[str, tuple[str, ...]] = {"PPO": ("clip_range", "n_epochs"), "SAC": ("target_entropy",),
                                           "TQC": ("top_quantiles_to_drop_per_net",), "TD3": ("policy_delay",)}
"""Attributes that only the models of one SB3 algorithm save (DDPG saves TD3's: it is a TD3 without its tricks)."""


def saved_algorithms(data: dict[str, Any]) -> tuple[str, ...]:
    """The SB3 algorithms a saved model's ``data`` (the JSON in its ``model.zip``) fits, the likeliest first.

    SB3 saves a model's attributes and its policy class (with its ``__module__``) in ``data``; the algorithms are told
    apart by the attributes only one of them has (PPO's ``clip_range`` and ``n_epochs``, SAC's ``target_entropy``,
    TQC's ``top_quantiles_to_drop_per_net``, TD3's ``policy_delay``). A2C saves an actor-critic policy without
    PPO's attributes. DDPG is TD3 with ``policy_delay=1``, ``target_noise_clip=0`` and one critic (SB3's ``DDPG``
    passes these to ``TD3``), so such a model is ``("DDPG", "TD3")`` and any other TD3-family model ``("TD3",)``.
    An empty tuple: none of these.
    """
    policy = data.get("policy_class")
    module = str(policy.get("__module__", "")) if isinstance(policy, dict) else ""
    has = set(data)
    if all(k in has for k in _SIGNATURES["TQC"]) or module.endswith("tqc.policies"):
        return ("TQC",)
    if all(k in has for k in _SIGNATURES["SAC"]) or module.endswith("sac.policies"):
        return ("SAC",)
    if all(k in has for k in _SIGNATURES["TD3"]) or module.endswith("td3.policies"):
        kwargs = data.get("policy_kwargs")
        critics = kwargs.get("n_critics", 2) if isinstance(kwargs, dict) else 2
        ddpg = data.get("policy_delay") == 1 and data.get("target_noise_clip") == 0 and critics == 1
        return ("DDPG", "TD3") if ddpg else ("TD3",)
    if all(k in has for k in _SIGNATURES["PPO"]):
        return ("PPO",)
    if {"n_steps", "gae_lambda", "vf_coef"} <= has:  # on-policy actor-critic without PPO's clipping: A2C
        return ("A2C",)
    return ()
