"""Early termination of episodes (§7, §9.1 of the paper).

* ``EarlyTermination`` - terminate when a user predicate ``(obs, info, env.unwrapped) -> bool`` holds.
* ``ObservationBoundsTermination`` - terminate when an observation leaves ``[low, high]`` (the pendulum's
  ``|α| > 2`` of §7 is ``indices=[0], low=-2, high=2``).
* ``HealthyRangeTermination`` - terminate when MuJoCo joint positions/velocities leave "healthy" ranges, or
  when the env's own ``is_healthy`` is false.
* ``ContactTermination`` - terminate when a MuJoCo body other than the allowed ones (the feet) touches the
  ground (§9.1: "termination takes place when a body part other than the feet touches the ground").
* ``KINDS`` - the names a config gives the first three (``healthy_range``, ``observation_bounds``, ``predicate``),
  each with its wrapper's class name.

Semantics shared by all of them: the condition is checked on the state *after* each step;
``terminated = inner_terminated or condition``; ``truncated`` is passed through untouched (a time limit stays a
time limit); the step's reward is passed through unchanged (a termination penalty is :class:`AliveBonus`'s job);
``info["early_termination"]`` says whether this wrapper's condition held. Because ``AliveBonus`` reads
``terminated``, it must be applied *outside* (after) every termination wrapper; a termination wrapper that finds
an ``AliveBonus`` inside it raises ``ValueError`` (the bonus would be paid on the terminal step).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.core import ActType, ObsType

from landscape_gym.common.validation import check_array, check_bool, check_int, check_mapping
from landscape_gym.wrappers._utils import find_inner_wrapper, mujoco_unwrapped, require_mujoco, resolve_callable

__all__ = [
    "KINDS",
    "ContactTermination",
    "EarlyTermination",
    "HealthyRangeTermination",
    "ObservationBoundsTermination",
]

KINDS: dict[str, str] = {  # a config's name of each termination (`wrappers.termination.kind`) -> its wrapper
    "healthy_range": "HealthyRangeTermination",
    "observation_bounds": "ObservationBoundsTermination",
    "predicate": "EarlyTermination",
}


class _TerminationWrapper(gym.Wrapper[ObsType, ActType, ObsType, ActType]):
    """Step logic shared by the termination wrappers; subclasses implement :meth:`should_terminate`."""

    def __init__(self, env: gym.Env[ObsType, ActType]) -> None:
        from landscape_gym.wrappers.alive_bonus import AliveBonus

        if find_inner_wrapper(env, AliveBonus) is not None:
            raise ValueError(
                f"{type(self).__name__} is applied outside an AliveBonus, which then cannot see this termination "
                "and pays the bonus on the terminal step. Apply AliveBonus after (outside) the termination wrapper."
            )
        gym.Wrapper.__init__(self, env)

    def should_terminate(self, obs: ObsType, info: dict[str, Any]) -> bool:
        raise NotImplementedError

    def step(self, action: ActType) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        fired = bool(self.should_terminate(obs, info))
        info["early_termination"] = fired
        return obs, reward, bool(terminated) or fired, truncated, info


class EarlyTermination(_TerminationWrapper[ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Terminate the episode when ``predicate(obs, info, env.unwrapped)`` is true after a step.

    The predicate sees the observation and info of the step and the unwrapped env (its state: ``.state`` of the
    pendulum, ``.data`` of a MuJoCo env). From YAML, give it as a ``"package.module:function"`` string.

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=1.0)
        >>> env = EarlyTermination(env, predicate=lambda obs, info, u: abs(u.state[0]) > 2.0)
        >>> _ = env.reset(seed=0)
        >>> steps = 0
        >>> while True:
        ...     obs, reward, terminated, truncated, info = env.step(np.array([0.0]))
        ...     steps += 1
        ...     if terminated or truncated:
        ...         break
        >>> steps, terminated, round(float(obs[0]), 4)
        (48, True, 2.0389)

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, ActType],
        predicate: Callable[[Any, dict[str, Any], gym.Env], bool] | str | None = None,
    ) -> None:
        """Wrap ``env``.

        Args:
            env: the env to wrap.
            predicate: ``(obs, info, unwrapped_env) -> bool``, or a ``"module:function"`` string naming one.
        """
        if predicate is None:
            raise ValueError("`predicate` should be a callable (obs, info, unwrapped_env) -> bool. Received None")
        fn = resolve_callable(predicate, "predicate")
        gym.utils.RecordConstructorArgs.__init__(self, predicate=predicate)
        _TerminationWrapper.__init__(self, env)
        self.predicate = fn

    def should_terminate(self, obs: ObsType, info: dict[str, Any]) -> bool:
        return bool(self.predicate(obs, info, self.env.unwrapped))


class ObservationBoundsTermination(_TerminationWrapper[ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Terminate when an observation component leaves ``[low, high]`` (strictly below ``low`` or above ``high``).

    ``indices`` picks components of the (flat ``Box``) observation; ``low``/``high`` are scalars or one value per
    picked component. The pendulum study of §7 terminates when ``|α| > 2``.

    Example:
        >>> import gymnasium as gym
        >>> import landscape_gym
        >>> env = gym.make("landscape_gym/InvertedPendulum-v0", initial_angle=1.0)
        >>> env = ObservationBoundsTermination(env, indices=[0], low=-2.0, high=2.0)
        >>> _ = env.reset(seed=0)
        >>> [env.step(np.array([0.0]))[2] for _ in range(48)][-3:]
        [False, False, True]

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, ActType],
        low: float | Sequence[float] = -np.inf,
        high: float | Sequence[float] = np.inf,
        indices: Sequence[int] | None = None,
    ) -> None:
        """Wrap ``env``.

        Args:
            env: the env to wrap; its observation space must be a 1-D ``Box``.
            low: lower bound(s); the episode terminates when a component is ``< low``.
            high: upper bound(s); the episode terminates when a component is ``> high``.
            indices: the observation components to check (all of them when ``None``).
        """
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise TypeError(f"ObservationBoundsTermination needs a 1-D Box observation space. Received {space}")
        size = space.shape[0]
        if indices is not None and (isinstance(indices, str) or not isinstance(indices, Sequence | np.ndarray)):
            raise ValueError(f"`indices` should be a list of ints. Received {indices!r}")
        # Each entry an int (a float index 0.5 would silently become 0, a bool True the component 1).
        idx = np.arange(size) if indices is None else np.array([check_int(i, "indices") for i in indices],
                                                               dtype=np.int64)
        if idx.size == 0 or (idx < -size).any() or (idx >= size).any():
            raise ValueError(
                f"`indices` should be non-empty indices into an observation of size {size}. Received {indices}"
            )
        lo, hi = check_array(low, "low", finite=False), check_array(high, "high", finite=False)
        if lo.ndim > 1 or hi.ndim > 1 or lo.size not in (1, idx.size) or hi.size not in (1, idx.size):
            raise ValueError(
                f"`low` and `high` should be scalars or have one value per index ({idx.size}). "
                f"Received low={low}, high={high}"
            )
        lo, hi = np.broadcast_to(lo.reshape(-1), idx.shape), np.broadcast_to(hi.reshape(-1), idx.shape)
        # NaN bounds would make every comparison false, i.e. silently never terminate.
        if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
            raise ValueError(f"`low` should be <= `high` (and not NaN). Received low={low}, high={high}")
        gym.utils.RecordConstructorArgs.__init__(
            self, low=low, high=high, indices=None if indices is None else [int(i) for i in idx]
        )
        _TerminationWrapper.__init__(self, env)
        self.indices, self.low, self.high = idx, lo.copy(), hi.copy()

    def should_terminate(self, obs: ObsType, info: dict[str, Any]) -> bool:
        x = np.asarray(obs, dtype=np.float64)[self.indices]
        return bool((x < self.low).any() or (x > self.high).any())


def _joint_address(model: Any, key: str | int | np.integer, kind: str) -> int:
    """Index into ``qpos`` (kind "qpos") or ``qvel`` ("qvel") for a joint name or a raw index."""
    import mujoco

    size = model.nq if kind == "qpos" else model.nv
    if isinstance(key, str) and not key.lstrip("-").isdigit():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, key)
        if jid < 0:
            names = [model.joint(j).name for j in range(model.njnt)]
            raise ValueError(f"Unknown joint {key!r} in `{kind}_ranges`. The model's joints are {names}")
        if int(model.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise ValueError(f"Joint {key!r} is not a hinge or slide joint: give its {kind} index as an int instead")
        return int(model.jnt_qposadr[jid] if kind == "qpos" else model.jnt_dofadr[jid])
    index = int(key)
    if not -size <= index < size:
        raise ValueError(f"`{kind}_ranges` index {index} is out of range for {kind} of size {size}")
    return index % size


class HealthyRangeTermination(_TerminationWrapper[ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Terminate a MuJoCo episode when a joint position or velocity leaves its healthy open interval.

    Healthy means ``lo < value < hi`` for every entry of ``qpos_ranges`` and ``qvel_ranges`` (keys: joint names
    of hinge/slide joints, or raw ``qpos``/``qvel`` indices), as the Gymnasium v5 envs define it. With
    ``use_env_is_healthy=True`` the env's own ``is_healthy`` property (Hopper, Walker2d, Ant, Humanoid, ...) is
    required too, which is useful on an env made with ``terminate_when_unhealthy=False``. Hopper-v5's default
    torso ranges are ``{"rootz": (0.7, inf), "rooty": (-0.2, 0.2)}``.

    Example:
        >>> import gymnasium as gym
        >>> env = gym.make("HalfCheetah-v5")
        >>> env = HealthyRangeTermination(env, qpos_ranges={"rooty": (-0.5, 0.5)})  # torso pitch
        >>> _ = env.reset(seed=0)
        >>> _ = env.action_space.seed(0)
        >>> for t in range(1000):
        ...     obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        ...     if terminated or truncated:
        ...         break
        >>> t, terminated, bool(abs(env.unwrapped.data.qpos[2]) >= 0.5)
        (238, True, True)

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, ActType],
        qpos_ranges: Mapping[str | int, Sequence[float]] | None = None,
        qvel_ranges: Mapping[str | int, Sequence[float]] | None = None,
        use_env_is_healthy: bool = False,
    ) -> None:
        """Wrap ``env``.

        Args:
            env: a MuJoCo env.
            qpos_ranges: ``{joint name or qpos index: (lo, hi)}``.
            qvel_ranges: ``{joint name or qvel index: (lo, hi)}``.
            use_env_is_healthy: also terminate when the env's ``is_healthy`` is false.
        """
        unwrapped = require_mujoco(env, "HealthyRangeTermination")
        qpos_ranges = check_mapping(qpos_ranges, "qpos_ranges") or None
        qvel_ranges = check_mapping(qvel_ranges, "qvel_ranges") or None
        use_env_is_healthy = check_bool(use_env_is_healthy, "use_env_is_healthy")
        if not qpos_ranges and not qvel_ranges and not use_env_is_healthy:
            raise ValueError("Give `qpos_ranges`, `qvel_ranges` or `use_env_is_healthy=True`; nothing would be checked")
        if use_env_is_healthy and not hasattr(unwrapped, "is_healthy"):
            raise ValueError(f"`use_env_is_healthy=True` but {type(unwrapped).__name__} has no `is_healthy`")
        checks = []
        for kind, ranges in (("qpos", qpos_ranges), ("qvel", qvel_ranges)):
            for key, bounds in (ranges or {}).items():
                if isinstance(key, bool) or not isinstance(key, str | int | np.integer):
                    raise ValueError(f"`{kind}_ranges` keys should be joint names or int indices. Received {key!r}")
                pair = check_array(bounds, f"{kind}_ranges[{key!r}]", finite=False)
                if pair.shape != (2,) or not pair[0] < pair[1]:  # NaN fails `<` too
                    raise ValueError(f"`{kind}_ranges[{key!r}]` should be (lo, hi) with lo < hi. Received {bounds}")
                lo, hi = float(pair[0]), float(pair[1])
                checks.append((kind, _joint_address(unwrapped.model, key, kind), lo, hi))
        gym.utils.RecordConstructorArgs.__init__(
            self, qpos_ranges=qpos_ranges, qvel_ranges=qvel_ranges, use_env_is_healthy=use_env_is_healthy
        )
        _TerminationWrapper.__init__(self, env)
        self.checks = checks
        self.use_env_is_healthy = bool(use_env_is_healthy)

    def is_healthy(self) -> bool:
        """Whether the current MuJoCo state is inside every range (and the env's ``is_healthy``, if used)."""
        data = mujoco_unwrapped(self.env).data
        for kind, index, lo, hi in self.checks:
            value = (data.qpos if kind == "qpos" else data.qvel)[index]
            if not lo < value < hi:
                return False
        return bool(mujoco_unwrapped(self.env).is_healthy) if self.use_env_is_healthy else True

    def should_terminate(self, obs: ObsType, info: dict[str, Any]) -> bool:
        return not self.is_healthy()


def _body_names(value: Any, name: str) -> tuple[str, ...]:
    """A body name or a list of them as a tuple of strings."""
    if isinstance(value, str):
        return (value,)
    if not isinstance(value, Sequence) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"`{name}` should be a body name or a list of body names. Received {value!r}")
    return tuple(value)


class ContactTermination(_TerminationWrapper[ObsType, ActType], gym.utils.RecordConstructorArgs):
    """Terminate a MuJoCo episode when a body other than the allowed ones touches the ground (§9.1).

    After each step, every active contact between a ground body (default: the world body, which holds the
    floor) and another body is inspected; the episode terminates if that body is not in ``allowed_bodies``.
    Contacts between two bodies of the agent are ignored. The default ``allowed_bodies=None`` allows the bodies
    whose name contains ``"foot"`` (Hopper: ``foot``; Walker2d: ``foot``, ``foot_left``; HalfCheetah: ``bfoot``,
    ``ffoot``; Humanoid: ``right_foot``, ``left_foot``).

    Example:
        >>> import gymnasium as gym
        >>> env = ContactTermination(gym.make("Hopper-v5", terminate_when_unhealthy=False))
        >>> env.allowed_bodies
        ('foot',)
        >>> _ = env.reset(seed=0)
        >>> for t in range(1000):
        ...     obs, reward, terminated, truncated, info = env.step(np.zeros(3))
        ...     if terminated or truncated:
        ...         break
        >>> t, terminated, env.touching_bodies()
        (241, True, ('torso',))

    Change logs:
     * v0.1.0 - Initially added
    """

    def __init__(
        self,
        env: gym.Env[ObsType, ActType],
        allowed_bodies: Sequence[str] | None = None,
        ground_bodies: Sequence[str] = ("world",),
    ) -> None:
        """Wrap ``env``.

        Args:
            env: a MuJoCo env.
            allowed_bodies: names of the bodies that may touch the ground (default: names containing "foot").
            ground_bodies: names of the bodies that count as ground (default: the world body).
        """
        import mujoco

        unwrapped = require_mujoco(env, "ContactTermination")
        model = unwrapped.model
        names = [model.body(b).name for b in range(model.nbody)]
        if allowed_bodies is None:
            allowed = tuple(n for n in names if "foot" in n)
            if not allowed:
                raise ValueError(f"No body name contains 'foot'; give `allowed_bodies` from {names}")
        else:
            allowed = _body_names(allowed_bodies, "allowed_bodies")
        ground = _body_names(ground_bodies, "ground_bodies")
        for what, group in (("allowed_bodies", allowed), ("ground_bodies", ground)):
            unknown = [n for n in group if n not in names]
            if unknown or not group:
                raise ValueError(f"`{what}` should name bodies of the model {names}. Received {list(group)}")
        gym.utils.RecordConstructorArgs.__init__(self, allowed_bodies=allowed_bodies, ground_bodies=ground_bodies)
        _TerminationWrapper.__init__(self, env)
        self.allowed_bodies, self.ground_bodies = allowed, ground
        body_id = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in names}
        self._ground_ids = frozenset(body_id[n] for n in ground)
        self._allowed_ids = frozenset(body_id[n] for n in allowed) | self._ground_ids

    def touching_bodies(self) -> tuple[str, ...]:
        """Names of the disallowed bodies touching the ground now (sorted, unique)."""
        unwrapped = mujoco_unwrapped(self.env)
        model, data = unwrapped.model, unwrapped.data
        n = int(data.ncon)
        b1 = model.geom_bodyid[np.asarray(data.contact.geom1[:n], dtype=np.int64)]
        b2 = model.geom_bodyid[np.asarray(data.contact.geom2[:n], dtype=np.int64)]
        found = set()
        for first, second in zip(b1.tolist(), b2.tolist(), strict=True):
            for ground, other in ((first, second), (second, first)):
                if ground in self._ground_ids and other not in self._allowed_ids:
                    found.add(model.body(other).name)
        return tuple(sorted(found))

    def should_terminate(self, obs: ObsType, info: dict[str, Any]) -> bool:
        return bool(self.touching_bodies())
