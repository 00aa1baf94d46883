"""How the package makes envs: one picklable, plain-data factory type for every objective, callback and worker.

Holds:

- :class:`WrapperSpec`: one wrapper of a stack as data: its class by dotted path (``"module:Class"``) and its
  keyword arguments.
- :class:`EnvFactory`: a zero-argument, picklable env factory: ``gym.make(env_id, **kwargs)`` (or a user
  factory ``base``), at an optional control rate and time limit, then its wrapper stack, innermost first. It is
  plain data, so it pickles to worker processes, round-trips through JSON (:meth:`EnvFactory.to_dict` /
  :meth:`EnvFactory.from_dict`, what a snapshot records to rebuild its eval env) and is part of every
  objective's fingerprint.
- :func:`as_env_factory`: what every ``eval_env``/``make_env`` argument goes through: an env id, a dotted path
  to a factory, a Gymnasium ``EnvSpec`` or its JSON (:mod:`landscape_gym.envs.specs`), an :class:`EnvFactory`, a
  dict of one, or a user callable.
- :func:`make_env`: ``gym.make`` at a control rate from a fixed initial state (a one-call convenience).
- :func:`frame_skip_for`: the MuJoCo ``frame_skip`` that gives a control rate (the paper uses 20 Hz).
- :func:`build_env`: one env from a factory, with an unknown env id or ``gym.make`` argument named in the error.

Example:
    >>> f = EnvFactory("Hopper-v5", control_hz=20, wrappers=(deterministic_reset(seed=0),))
    >>> env = f()
    >>> env.unwrapped.frame_skip, type(env).__name__
    (25, 'DeterministicReset')
    >>> EnvFactory.from_dict(f.to_dict()) == f
    True
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from landscape_gym.common.validation import check_bool, check_int, check_number, check_seed

__all__ = [
    "EnvFactory",
    "WrapperSpec",
    "as_env_factory",
    "build_env",
    "describe_env_factory",
    "deterministic_reset",
    "frame_skip_for",
    "make_env",
]

_TIMESTEPS: dict[str, float] = {}


def _import(path: str, name: str) -> Any:
    module_name, sep, attr = path.partition(":")
    if not sep:
        module_name, _, attr = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as e:
        raise ValueError(f"`{name}` could not be imported from {path!r} ({e})") from e


def dotted_path(obj: Any) -> str:
    """``"module:qualname"`` of a class or function defined at module level."""
    return f"{obj.__module__}:{obj.__qualname__}"


@dataclass(frozen=True)
class WrapperSpec:
    """One wrapper of a stack: ``cls`` by dotted path (``"landscape_gym.wrappers:AliveBonus"``) and its kwargs."""

    cls: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.cls, str):  # a class given directly is stored by its path
            object.__setattr__(self, "cls", dotted_path(self.cls))
        object.__setattr__(self, "kwargs", dict(self.kwargs))

    def __hash__(self) -> int:
        return hash((self.cls, json.dumps(self.kwargs, sort_keys=True, default=repr)))

    def build(self, env: gym.Env) -> gym.Env:
        """``cls(env, **kwargs)``."""
        target = _import(self.cls, "wrappers")
        return target(env, **dict(self.kwargs))

    def to_dict(self) -> dict[str, Any]:
        return {"cls": self.cls, "kwargs": dict(self.kwargs)}


def deterministic_reset(seed: int = 0, zero_reset_noise: bool | str = "auto") -> WrapperSpec:
    """The spec of :class:`~landscape_gym.wrappers.DeterministicReset` (zero reset noise where the env has it)."""
    return WrapperSpec("landscape_gym.wrappers:DeterministicReset",
                       {"seed": check_seed(seed), "zero_reset_noise": zero_reset_noise})


def _model_timestep(env_id: str, kwargs: Mapping[str, Any]) -> float:
    """The physics timestep of a registered MuJoCo env (``model.opt.timestep``), cached per env id and model."""
    key = env_id if not kwargs.get("xml_file") else f"{env_id}:{kwargs['xml_file']}"
    if key not in _TIMESTEPS:
        extra = {"xml_file": kwargs["xml_file"]} if kwargs.get("xml_file") else {}
        env = gym.make(env_id, **extra)
        try:
            model = getattr(env.unwrapped, "model", None)
            if model is None:
                raise ValueError(
                    f"`control_hz` needs a MuJoCo env (its rate is set through `frame_skip`); {env_id!r} is "
                    f"{type(env.unwrapped).__name__}. Give `control_hz=None` and the env's own step."
                )
            _TIMESTEPS[key] = float(model.opt.timestep)
        finally:
            env.close()
    return _TIMESTEPS[key]


def frame_skip_for(timestep: float, control_hz: float, rtol: float = 0.05) -> int:
    """``round(1 / (control_hz · timestep))``: physics substeps per control step.

    The rate actually obtained is ``1 / (frame_skip · timestep)``; it must lie within ``rtol`` of the request.

    >>> frame_skip_for(0.002, 20)   # Hopper-v5, Walker2d-v5
    25
    >>> frame_skip_for(0.01, 20)    # HalfCheetah-v5
    5
    >>> frame_skip_for(0.003, 20)   # Humanoid-v5: 1 / (17 · 3 ms) = 19.6 Hz
    17
    """
    control_hz = check_number(control_hz, "control_hz", low=0, low_open=True)
    timestep = check_number(timestep, "timestep", low=0, low_open=True)
    fs = max(1, int(round(1.0 / (control_hz * timestep))))
    actual = 1.0 / (fs * timestep)
    if abs(actual - control_hz) > rtol * control_hz:
        raise ValueError(
            f"`control_hz`={control_hz} cannot be reached with timestep {timestep} s: the nearest frame_skip {fs} "
            f"gives {actual:.4g} Hz. Choose a rate whose period is a multiple of the timestep"
        )
    return fs


@dataclass(frozen=True)
class EnvFactory:
    """A picklable zero-argument env factory: the base env, then ``wrappers`` innermost first.

    Args:
        env_id: a registered Gymnasium env id, made with ``gym.make(env_id, **kwargs)``.
        kwargs: extra ``gym.make`` arguments.
        control_hz: control rate of a MuJoCo env, set through ``frame_skip`` (:func:`frame_skip_for`).
        max_episode_steps: the time limit (``gym.make``'s), e.g. the horizon of a trajectory.
        wrappers: the wrapper stack as :class:`WrapperSpec` entries, innermost first.
        base: instead of ``env_id``, a zero-argument callable returning the base env (it must pickle for worker
            processes; a module-level function or a dotted path string does).
    """

    env_id: str | None = None
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    control_hz: float | None = None
    max_episode_steps: int | None = None
    wrappers: tuple[WrapperSpec, ...] = ()
    base: Callable[[], gym.Env] | str | None = None

    def __post_init__(self) -> None:
        if (self.env_id is None) == (self.base is None):
            raise ValueError(f"Give exactly one of `env_id` and `base`. Received {self.env_id!r} and {self.base!r}")
        if self.env_id is not None and not isinstance(self.env_id, str):
            raise TypeError(f"`env_id` should be a registered env id string. Received {self.env_id!r}")
        if self.base is not None and not (callable(self.base) or isinstance(self.base, str)):
            raise TypeError(f"`base` should be a zero-argument callable or a dotted path. Received {self.base!r}")
        if self.base is not None and (self.kwargs or self.control_hz is not None):
            # They are gym.make arguments: a user factory makes its env itself, so they would be silently ignored.
            raise ValueError("`kwargs` and `control_hz` are used only with `env_id`; a `base` factory makes its env "
                             f"itself. Received kwargs={dict(self.kwargs)!r}, control_hz={self.control_hz!r}")
        if self.control_hz is not None:
            object.__setattr__(self, "control_hz", check_number(self.control_hz, "control_hz", low=0, low_open=True))
        check_int(self.max_episode_steps, "max_episode_steps", low=1, optional=True)
        if self.control_hz is not None and "frame_skip" in self.kwargs:
            raise ValueError("Give `control_hz` or `frame_skip` (in kwargs), not both")
        specs = tuple(w if isinstance(w, WrapperSpec) else WrapperSpec(**w) for w in self.wrappers)
        object.__setattr__(self, "wrappers", specs)
        object.__setattr__(self, "kwargs", dict(self.kwargs))

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(strict=False), sort_keys=True, default=repr))

    @property
    def id(self) -> str | None:
        """The registered id of the base env (``None`` for a user factory without a spec)."""
        if self.env_id is not None:
            return self.env_id
        spec = getattr(self.base, "spec", None)
        return getattr(spec, "id", None)

    def _base_env(self) -> gym.Env:
        if self.env_id is None:
            if self.base is None:  # __post_init__ refuses this
                raise ValueError("Give exactly one of `env_id` and `base`. Received None and None")
            base = _import(self.base, "base") if isinstance(self.base, str) else self.base
            env = base()
            if not isinstance(env, gym.Env):
                raise TypeError(f"`base` should return a gymnasium.Env. It returned {type(env).__name__}")
            if self.max_episode_steps is not None:
                env = gym.wrappers.TimeLimit(env, max_episode_steps=int(self.max_episode_steps))
            return env
        kwargs = dict(self.kwargs)
        if self.control_hz is not None:
            kwargs["frame_skip"] = frame_skip_for(_model_timestep(self.env_id, kwargs), self.control_hz)
        if self.max_episode_steps is not None:
            kwargs["max_episode_steps"] = int(self.max_episode_steps)
        return gym.make(self.env_id, **kwargs)

    def __call__(self) -> gym.Env:
        env = self._base_env()
        for spec in self.wrappers:
            env = spec.build(env)
        return env

    def wrapped(self, *specs: WrapperSpec) -> EnvFactory:
        """A copy with ``specs`` added outermost."""
        return dataclasses.replace(self, wrappers=(*self.wrappers, *specs))

    def replace(self, **changes: Any) -> EnvFactory:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self, strict: bool = True) -> dict[str, Any]:
        """Plain JSON data that :meth:`from_dict` turns back into an equal factory.

        A user ``base`` callable is stored by its dotted path; with ``strict`` one that has none (a lambda, a
        closure) is refused, since it could not be rebuilt.
        """
        base: str | None = None
        if self.base is not None:
            if isinstance(self.base, str):
                base = self.base
            else:
                qualname = getattr(self.base, "__qualname__", "")
                if strict and ("<" in qualname or not qualname):
                    raise ValueError(
                        f"the env factory's `base` {self.base!r} has no importable dotted path; give a module-level "
                        "function (or its 'module:name' string) to record how the env is made"
                    )
                base = dotted_path(self.base) if qualname else repr(self.base)
        return {
            "env_id": self.env_id,
            "kwargs": dict(self.kwargs),
            "control_hz": self.control_hz,
            "max_episode_steps": self.max_episode_steps,
            "wrappers": [w.to_dict() for w in self.wrappers],
            "base": base,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EnvFactory:
        """The factory :meth:`to_dict` described."""
        allowed = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - allowed
        if unknown:
            raise ValueError(f"unknown env factory field(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        fields = dict(data)
        fields["wrappers"] = tuple(WrapperSpec(**w) for w in fields.get("wrappers", ()))
        return cls(**fields)


def describe_env_factory(factory: Callable[[], gym.Env]) -> dict[str, Any]:
    """Plain JSON data naming how an env factory makes its env (part of an objective's ``metadata()``).

    An :class:`EnvFactory` gives its :meth:`~EnvFactory.to_dict`; a user callable its dotted path (stable across
    processes, unlike its ``repr``), so a chunk store of one env is never mistaken for another's.
    """
    if isinstance(factory, EnvFactory):
        return factory.to_dict(strict=False)
    target = getattr(factory, "func", factory)  # functools.partial
    qualname = getattr(target, "__qualname__", None) or type(target).__qualname__
    module = getattr(target, "__module__", None) or type(target).__module__
    out: dict[str, Any] = {"factory": f"{module}:{qualname}"}
    if isinstance(factory, functools.partial):  # its bound arguments make the env too (repr where not JSON)
        bound = {"args": list(factory.args), "keywords": dict(factory.keywords)}
        out["partial"] = json.loads(json.dumps(bound, sort_keys=True, default=repr))
    return out


def _decoded(env: Any, name: str) -> Any:
    """An env given as data (JSON text, a mapping, an ``EnvSpec``) as its factory; anything else as it is."""
    from gymnasium.envs.registration import EnvSpec

    from landscape_gym.envs import specs as env_specs

    if isinstance(env, str) and env.strip().startswith("{"):  # JSON: a spec (`env.spec.to_json()`) or a factory
        try:
            env = json.loads(env)
        except json.JSONDecodeError as e:
            raise ValueError(f"`{name}` looks like JSON but is not ({e})") from None
    if isinstance(env, Mapping):
        if "factory" in env:
            if env.get("partial"):  # its bound arguments are recorded for the fingerprint, as reprs: not rebuildable
                raise ValueError(f"`{name}` {env['factory']!r} was a functools.partial; a snapshot cannot rebuild "
                                 "it: give a module-level function (or an EnvFactory) as the eval env")
            env = env_specs.factory_from_path(str(env["factory"]), name)
        elif "entry_point" in env or ("id" in env and "env_id" not in env):
            env = env_specs.factory_from_spec(env, name)
        else:
            env = EnvFactory.from_dict(env)
    elif isinstance(env, EnvSpec):
        env = env_specs.factory_from_spec(env, name)
    return env


def as_env_factory(env: Any, env_kwargs: Mapping[str, Any] | None = None, name: str = "eval_env"
                   ) -> Callable[[], gym.Env]:
    """A zero-argument env factory from any of the ways to name an env:

    - an env id (``"Hopper-v5"``): ``EnvFactory(env_id, kwargs=env_kwargs)``;
    - a dotted path to a zero-argument factory (``"package.module:make_env"``): ``EnvFactory(base=path)``;
    - a Gymnasium ``EnvSpec``, its JSON (``env.spec.to_json()``) or dict: the id, kwargs, time limit and wrapper
      stack it records (:func:`landscape_gym.envs.specs.factory_from_spec`);
    - an :class:`EnvFactory`, its :meth:`~EnvFactory.to_dict`, or ``{"factory": "module:qualname"}`` (what a
      snapshot records for a user callable, :func:`describe_env_factory`);
    - a user callable, as it is.

    ``env_kwargs`` is refused with anything but an id.
    """
    from landscape_gym.envs import specs as env_specs

    env = _decoded(env, name)
    if isinstance(env, str):
        if env_specs.is_dotted_path(env) and env not in gym.registry:
            env = env_specs.factory_from_path(env, name)
        else:
            return EnvFactory(env, kwargs=dict(env_kwargs or {}))
    if isinstance(env, gym.Env) or not callable(env):
        raise TypeError(
            f"`{name}` should be an env id string, a dotted path to an env factory, an env spec, an EnvFactory or a "
            f"zero-argument callable returning a gymnasium.Env (a fresh env per call). Received {env!r}"
        )
    if env_kwargs:
        raise ValueError(f"`env_kwargs` is only used with an env id string for `{name}`; put them in your factory")
    return env


def make_env(env_id: str, *, control_hz: float | None = None, deterministic: bool = True, seed: int = 0,
             max_episode_steps: int | None = None, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id)`` at a control rate, started from a fixed state.

    ``control_hz`` (MuJoCo envs only) sets ``frame_skip`` by :func:`frame_skip_for`; ``deterministic`` wraps
    the env in :class:`~landscape_gym.wrappers.DeterministicReset` with ``seed`` and, where the env has a reset
    noise scale, zero reset noise (the nominal initial pose, as the paper's §9.4 removes the initial state
    randomization). Other keyword arguments go to ``gym.make``.

    Example:
        >>> env = make_env("Hopper-v5", control_hz=20)
        >>> env.unwrapped.frame_skip, env.unwrapped.dt
        (25, 0.05)
        >>> obs, _ = env.reset()
        >>> obs[:3]
        array([1.25, 0.  , 0.  ])
    """
    wrappers = (deterministic_reset(seed),) if check_bool(deterministic, "deterministic") else ()
    factory = EnvFactory(env_id, kwargs=kwargs, control_hz=control_hz, max_episode_steps=max_episode_steps,
                         wrappers=wrappers)
    try:
        return factory()
    except gym.error.Error as err:  # NameNotFound, VersionNotFound, ...: gymnasium's messages name no argument
        raise ValueError(f"`env_id` should be a registered Gymnasium env id. Received {env_id!r}: {err}") from None


def horizon_in_steps(horizon_s: float, dt: float) -> int:
    """``round(horizon_s / dt)`` control steps; refused when that is less than one step."""
    horizon_s = check_number(horizon_s, "horizon_s", low=0, low_open=True)
    steps = int(round(horizon_s / float(dt)))
    if steps < 1 or not math.isfinite(horizon_s):
        raise ValueError(f"`horizon_s`={horizon_s} is less than one control step of {dt} s; give a longer horizon")
    return steps


def build_env(factory: Callable[[], gym.Env], *, name: str = "eval_env", kwargs_name: str = "env_kwargs") -> gym.Env:
    """``factory()``, with the errors of a misspelt env id or ``gym.make`` argument naming the argument they came from.

    Gymnasium's own messages (``NameNotFound``, "unexpected keyword argument ... was raised from the environment
    creator") say what is wrong but not which argument of ours holds it; ``name`` is the argument the factory came
    from and ``kwargs_name`` the one its ``gym.make`` arguments came from.

    Example:
        >>> build_env(EnvFactory("Hoper-v5"), name="make_env")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: `make_env` 'Hoper-v5' is not a registered Gymnasium env id (Environment `Hoper` doesn't exist...
    """
    try:
        env = factory()
    except gym.error.UnregisteredEnv as e:
        env_id = getattr(factory, "env_id", None)
        raise ValueError(f"`{name}` {env_id!r} is not a registered Gymnasium env id ({e})") from None
    except TypeError as e:
        kwargs = dict(getattr(factory, "kwargs", None) or {})
        if kwargs and "unexpected keyword argument" in str(e):
            raise TypeError(f"`{kwargs_name}` {kwargs!r} holds an argument the env does not take ({e})") from None
        raise
    if not isinstance(env, gym.Env):
        raise TypeError(f"`{name}` should make a gymnasium.Env. It made {type(env).__name__}")
    return env
