"""The other ways to name an env that :func:`~landscape_gym.envs.factory.as_env_factory` accepts, as an ``EnvFactory``.

Holds:

- :func:`is_dotted_path`: whether a string names a Python callable (``"package.module:make_env"``) rather than an
  env id (``"Hopper-v5"``, or Gymnasium's own ``"module:EnvName-v0"``, whose name part is no identifier).
- :func:`factory_from_path`: ``EnvFactory(base="package.module:make_env")``, the callable checked to import now.
- :func:`factory_from_spec`: the :class:`~landscape_gym.envs.factory.EnvFactory` of a Gymnasium ``EnvSpec``, its
  JSON (``env.spec.to_json()``) or its dict: the env id, its ``gym.make`` kwargs and time limit, and the wrappers
  recorded in ``spec.additional_wrappers`` (``gymnasium.utils.RecordConstructorArgs``), innermost first. A zoo
  YAML can so give the eval env of a callback as the training env's spec, wrappers and all.

Both give plain data (the factory's ``to_dict()`` round-trips through JSON and is what a snapshot records), so a
snapshot of an env named either way can be sliced again later (``landscape-gym-slice``).

Example:
    >>> import gymnasium as gym
    >>> from landscape_gym.wrappers import AliveBonus
    >>> env = AliveBonus(gym.make("Pendulum-v1", max_episode_steps=50), bonus=2.0)
    >>> f = factory_from_spec(env.spec.to_json())
    >>> f.env_id, f.max_episode_steps, [(w.cls, dict(w.kwargs)) for w in f.wrappers]
    ('Pendulum-v1', 50, [('landscape_gym.wrappers.alive_bonus:AliveBonus', {'bonus': 2.0, 'termination_penalty': 0.0})])
    >>> is_dotted_path("my_pkg.envs:make_env"), is_dotted_path("ale_py:ALE/Pong-v5"), is_dotted_path("Hopper-v5")
    (True, False, False)
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

__all__ = ["factory_from_path", "factory_from_spec", "is_dotted_path"]


def is_dotted_path(text: str) -> bool:
    """``"module.sub:qualname"``: a module path and a qualified name of identifiers, with one ``:`` between."""
    module, sep, attr = str(text).partition(":")
    parts = [*module.split("."), *attr.split(".")]
    return bool(sep) and all(p.isidentifier() for p in parts)


def factory_from_path(path: str, name: str = "eval_env") -> Any:
    """``EnvFactory(base=path)`` for a zero-argument callable named by its dotted path, imported now to check it."""
    from landscape_gym.envs.factory import EnvFactory, _import

    target = _import(path, name)  # a ValueError naming `name` if it does not import
    if not callable(target):
        raise ValueError(f"`{name}` {path!r} names {type(target).__name__}, not a callable that makes an env")
    return EnvFactory(base=path)


def factory_from_spec(spec: Any, name: str = "eval_env") -> Any:
    """The :class:`~landscape_gym.envs.factory.EnvFactory` that ``gym.make(spec)`` describes.

    ``spec`` is a ``gymnasium.envs.registration.EnvSpec``, its JSON string, or the dict of that JSON. The id must
    be registered (import the package that registers it first); a wrapper of the stack that does not record its
    constructor arguments (no ``RecordConstructorArgs``) cannot be rebuilt and is refused, naming it.
    """
    import gymnasium as gym
    from gymnasium.envs.registration import EnvSpec

    from landscape_gym.envs.factory import EnvFactory, WrapperSpec

    if isinstance(spec, Mapping):  # a YAML mapping may leave out the wrappers (`EnvSpec.from_json` needs the key)
        spec = json.dumps({"additional_wrappers": [], **dict(spec)})
    if isinstance(spec, str):
        try:
            spec = EnvSpec.from_json(spec)
        except (ValueError, TypeError, KeyError) as e:
            raise ValueError(f"`{name}` is not a Gymnasium env spec JSON ({e})") from None
    if not isinstance(spec, EnvSpec):
        raise TypeError(f"`{name}` should be a gymnasium EnvSpec or its JSON. Received {type(spec).__name__}")
    if spec.id not in gym.registry:
        raise ValueError(f"`{name}`: the spec's env id {spec.id!r} is not registered; import the package that "
                         "registers it first")
    wrappers = []
    for w in spec.additional_wrappers:
        if w.kwargs is None:
            raise ValueError(f"`{name}`: the wrapper {w.name} ({w.entry_point}) of the spec does not record its "
                             "arguments (gymnasium.utils.RecordConstructorArgs), so it cannot be rebuilt")
        wrappers.append(WrapperSpec(w.entry_point, dict(w.kwargs)))
    return EnvFactory(spec.id, kwargs=dict(spec.kwargs), max_episode_steps=spec.max_episode_steps,
                      wrappers=tuple(wrappers))
