"""The actor of a Stable-Baselines3 policy as an objective: parameters in, mean episode return out.

Holds:

- :class:`SB3PolicyObjective`: ``objective(X)`` takes K flat parameter vectors of the model's *actor*
  (the weights that map an observation to an action; critics never) and returns the mean undiscounted
  return of N evaluation episodes of each, on a separate evaluation env. The K policies run together:
  their weights are stacked into ``(K, out, in)`` tensors and every control step is one batched forward
  pass (``torch.baddbmm`` per layer) for all K·N env copies of an :class:`~landscape_gym.rollout.EnvPool`;
  the parameters are never loaded into the model.
- :func:`actor_parameters`: the actor's current parameters as one flat float64 vector, with the names and
  shapes of the tensors it concatenates (``shapes`` is what filter normalization needs:
  ``random_plane(center, normalization="filter", shapes=objective.shapes)``).

Which parameters make up the actor (the algorithms this supports):

- ``ActorCriticPolicy`` (PPO, A2C): ``mlp_extractor.policy_net`` and ``action_net``. The state-independent
  ``log_std`` of a Gaussian policy is not part of the vector; stochastic evaluation uses its value at the
  last :meth:`SB3PolicyObjective.snapshot`.
- ``policy.actor`` of SAC (and TQC): ``latent_pi`` and ``mu``; the ``log_std`` head is held at its snapshot
  value and used only by stochastic evaluation.
- ``policy.actor`` of TD3 and DDPG: ``mu`` (deterministic only).

Actions follow ``model.predict``: the mean action (deterministic) or a sample, ``tanh`` where the action
distribution squashes (SAC, gSDE with ``squash_output``), then unscaled to the action bounds when the policy
squashes its output, else clipped to them; the argmax of the logits for ``Discrete`` action spaces.
Observations are normalized with frozen ``VecNormalize`` statistics (``obs_rms``, ``clip_obs``,
``epsilon``) copied at the last snapshot. Results equal ``model.predict`` up to float32 rounding (bitwise
for most layer sizes; the BLAS kernel of a batched product can differ from the single one in the last bit).

Episodes: episode ``i`` of every point resets its env copy with seed ``seed + i`` (common random numbers: the
same N initial states at every grid point). When all N resets give the same observation (an env under
:class:`landscape_gym.wrappers.DeterministicReset`) and the policy is deterministic, the N episodes would be
identical, so one is simulated (``effective_episodes == 1``). Stochastic evaluation draws its action noise
from ``numpy.random.default_rng(noise_seed)``, the same sequence for every point. An episode stops at its
first ``terminated`` or ``truncated`` or after ``max_steps``.

Simulation (``backend``): an :class:`~landscape_gym.rollout.EnvPool` of env copies (any env), or, for
Hopper-v5, Walker2d-v5 and HalfCheetah-v5 without reward-changing wrappers,
:class:`~landscape_gym.objectives.mujoco_fast.MujocoClosedLoop`: the physics of every live episode on a pool of
threads, observations, rewards and termination recomputed from the states (the same returns to the last bit
of the physics). ``"auto"`` picks the closed loop where it applies. The objective pickles (detached actor
tensors, frozen statistics, the env factory), so the ``"processes"`` and ``"ray"`` backends of
:func:`landscape_gym.landscape.evaluate` run it in worker processes, each single-threaded.

SB3 and torch are imported inside the functions that need them, so ``import landscape_gym`` stays light.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.objectives.base import Objective
from landscape_gym.rollout import EnvPool

__all__ = ["BACKENDS", "SUPPORTED_ALGORITHMS", "GymMake", "SB3PolicyObjective", "actor_parameters", "make_env_factory"]

SUPPORTED_ALGORITHMS: tuple[str, ...] = ("PPO", "A2C", "SAC", "TD3", "DDPG", "TQC")
"""Algorithms whose actor this module reads (any ``ActorCriticPolicy`` or a policy with an MLP ``actor``)."""

# Parameter-free elementwise modules that can be applied to a (K, M, n) tensor as they are.
_ELEMENTWISE = (
    "Tanh", "ReLU", "ReLU6", "LeakyReLU", "ELU", "SELU", "CELU", "GELU", "SiLU", "Mish", "Sigmoid", "Softplus",
    "Softsign", "Hardtanh", "Hardswish", "Hardsigmoid", "Tanhshrink", "Identity",
)
BACKENDS: tuple[str, ...] = ("auto", "generic", "mujoco")
"""Rollout backends: the MuJoCo closed loop where supported, else the env pool (``"auto"``), or one of them."""

_LOG_STD_MIN, _LOG_STD_MAX = -20.0, 2.0  # SAC's clamp of its log_std head (stable_baselines3.sac.policies)


def make_env_factory(eval_env: str | Callable[[], gym.Env], env_kwargs: dict[str, Any] | None = None
                     ) -> Callable[[], gym.Env]:
    """A zero-argument env factory from an env id (made with ``env_kwargs``) or a factory (returned as is)."""
    if isinstance(eval_env, str):
        return GymMake(eval_env, dict(env_kwargs or {}))
    if isinstance(eval_env, gym.Env) or not callable(eval_env):
        raise TypeError(
            "`eval_env` should be an env id string or a zero-argument callable returning a gymnasium.Env (a fresh "
            f"env per call: the objective makes one copy per episode and point). Received {eval_env!r}"
        )
    if env_kwargs:
        raise ValueError("`env_kwargs` is only used with an env id string for `eval_env`; put them in your factory")
    return eval_env


@dataclass(frozen=True)
class GymMake:
    """A picklable zero-argument env factory: ``gym.make(env_id, **kwargs)``."""

    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __call__(self) -> gym.Env:
        return gym.make(self.env_id, **self.kwargs)


@dataclass
class _Actor:
    """The pieces of an SB3 actor that its batched forward pass needs (plain data, copied from the model)."""

    params: list[Any]  # the actor's torch Parameters, in vector order (live references, read only)
    names: list[str]
    shapes: list[tuple[int, ...]]
    layers: list[tuple[Any, ...]]  # ("linear", weight index, bias index or None) or ("module", module)
    latent_end: int  # layers[:latent_end] is the latent network (SAC's log_std head reads its output)
    squash: bool  # the action distribution applies tanh to its Gaussian
    post: str  # "clip", "unscale" or "argmax"
    noise: str | None  # "gaussian", "squashed", "categorical", or None (no stochastic evaluation)
    algorithm: str
    log_std: Any = None  # ActorCriticPolicy Gaussian log_std Parameter
    log_std_head: Any = None  # SAC log_std Linear
    extra: dict[str, Any] = field(default_factory=dict)

    def frozen(self) -> _Actor:
        """A copy holding detached clones of the tensors (picklable, independent of the model)."""
        return dataclasses.replace(
            self,
            params=[p.detach().cpu().clone() for p in self.params],
            layers=[tuple(layer) for layer in self.layers],
            log_std=None if self.log_std is None else self.log_std.detach().cpu().clone(),
            log_std_head=None if self.log_std_head is None else copy.deepcopy(self.log_std_head).cpu(),
        )


def _policy_of(model: Any) -> Any:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.policies import BasePolicy

    if isinstance(model, BaseAlgorithm):
        return model.policy
    if isinstance(model, BasePolicy):
        return model
    raise TypeError(f"`model` should be a stable_baselines3 algorithm or policy. Received {type(model).__name__}")


def _chain(module: Any) -> list[Any]:
    import torch.nn as nn

    if isinstance(module, nn.Sequential):
        out: list[Any] = []
        for m in module:
            out.extend(_chain(m))
        return out
    return [module]


def _algorithm_name(model: Any) -> str:
    from stable_baselines3.common.base_class import BaseAlgorithm

    return type(model).__name__ if isinstance(model, BaseAlgorithm) else type(model).__name__.replace("Policy", "")


def _inspect_actor(model: Any) -> _Actor:
    """Find the actor's module chain and action head, refusing what the batched forward cannot replicate."""
    import torch.nn as nn
    from stable_baselines3.common import distributions as D
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.preprocessing import is_image_space
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = _policy_of(model)
    algorithm = _algorithm_name(model)
    if not isinstance(policy.observation_space, gym.spaces.Box) or is_image_space(policy.observation_space):
        raise ValueError(
            "the policy objective supports flat Box observations (no images, dicts or discrete observations). "
            f"The model's observation space is {policy.observation_space}"
        )
    supported = ", ".join(SUPPORTED_ALGORITHMS)
    if isinstance(policy, ActorCriticPolicy):
        if any(hasattr(policy, a) for a in ("lstm_actor", "lstm")):
            raise ValueError(f"recurrent policies are not supported (supported algorithms: {supported})")
        features = policy.pi_features_extractor
        latent = _chain(policy.mlp_extractor.policy_net)
        head = _chain(policy.action_net)
        dist = policy.action_dist
        log_std_head = None
    else:
        actor = getattr(policy, "actor", None)
        if actor is None or not isinstance(actor, nn.Module):
            raise ValueError(
                f"{algorithm}'s policy ({type(policy).__name__}) has no actor: a landscape of policy parameters needs "
                f"an actor network mapping observations to actions (supported algorithms: {supported}; value-based "
                "methods such as DQN have none)"
            )
        features = actor.features_extractor
        if hasattr(actor, "latent_pi"):  # SAC / TQC actor
            latent = _chain(actor.latent_pi)
            head = _chain(actor.mu)
            dist = actor.action_dist
            log_std_head = actor.log_std if isinstance(actor.log_std, nn.Linear) else None
        elif hasattr(actor, "mu"):  # TD3 / DDPG actor: mu ends in Tanh
            latent, head, dist, log_std_head = [], _chain(actor.mu), None, None
        else:
            raise ValueError(f"{type(actor).__name__} is not an actor this objective knows (supported: {supported})")
    if not isinstance(features, FlattenExtractor):
        raise ValueError(
            "the actor's features extractor should be a FlattenExtractor (an MLP policy). "
            f"It is {type(features).__name__}"
        )

    named = {id(p): n for n, p in policy.named_parameters()}
    params: list[Any] = []
    layers: list[tuple[Any, ...]] = []
    for m in latent + head:
        if isinstance(m, nn.Linear):
            wi = len(params)
            params.append(m.weight)
            bi = None
            if m.bias is not None:
                bi = len(params)
                params.append(m.bias)
            layers.append(("linear", wi, bi))
        elif type(m).__name__ in _ELEMENTWISE and not list(m.parameters()) and not list(m.buffers()):
            layers.append(("module", copy.deepcopy(m)))
        else:
            raise ValueError(
                f"the actor holds a {type(m).__name__} module; the batched forward replicates Linear layers and "
                f"parameter-free elementwise activations ({', '.join(_ELEMENTWISE)})"
            )
    if not params:
        raise ValueError("the actor has no parameters")

    space = policy.action_space
    noise: str | None
    squash = False
    log_std = None
    if isinstance(space, gym.spaces.Box):
        if dist is None:
            noise = None
        elif isinstance(dist, D.SquashedDiagGaussianDistribution):
            noise, squash = "squashed", True
        elif isinstance(dist, D.DiagGaussianDistribution):
            noise, log_std = "gaussian", policy.log_std
        elif isinstance(dist, D.StateDependentNoiseDistribution):
            noise, squash = None, dist.bijector is not None  # gSDE: deterministic evaluation only
        else:
            raise ValueError(f"the actor's action distribution {type(dist).__name__} is not supported for a Box space")
        post = "unscale" if policy.squash_output else "clip"
    elif isinstance(space, gym.spaces.Discrete):
        if not isinstance(dist, D.CategoricalDistribution):
            raise ValueError(f"the actor's action distribution {type(dist).__name__} is not supported")
        noise, post = "categorical", "argmax"
    else:
        raise ValueError(
            f"the policy objective supports Box and Discrete action spaces. The model's action space is {space}"
        )
    return _Actor(
        params=params,
        names=[named.get(id(p), f"param{i}") for i, p in enumerate(params)],
        shapes=[tuple(int(s) for s in p.shape) for p in params],
        layers=layers,
        latent_end=len(latent),
        squash=squash,
        post=post,
        noise=noise if noise != "squashed" or log_std_head is not None else None,
        algorithm=algorithm,
        log_std=log_std,
        log_std_head=log_std_head,
    )


def actor_parameters(model: Any) -> tuple[np.ndarray, list[str], list[tuple[int, ...]]]:
    """The actor's parameters as one flat float64 vector (C order, tensor after tensor), names and shapes.

    Example:
        >>> import torch; _ = torch.manual_seed(0)
        >>> from stable_baselines3 import PPO
        >>> model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[4]), device="cpu")
        >>> vec, names, shapes = actor_parameters(model)
        >>> vec.shape, names[0], shapes[:2]
        ((21,), 'mlp_extractor.policy_net.0.weight', [(4, 3), (4,)])
    """
    actor = _inspect_actor(model)
    return _flatten(actor.params), list(actor.names), list(actor.shapes)


def _flatten(params: Sequence[Any]) -> np.ndarray:
    return np.concatenate([p.detach().cpu().double().numpy().ravel() for p in params])


def _same_space(a: gym.Space, b: gym.Space) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, gym.spaces.Box):
        return a.shape == b.shape and np.array_equal(a.low, b.low) and np.array_equal(a.high, b.high)
    if isinstance(a, gym.spaces.Discrete):
        return int(a.n) == int(b.n) and int(a.start) == int(b.start)
    return a == b


class SB3PolicyObjective(Objective):
    """Mean return of N episodes as a function of an SB3 actor's flat parameter vector (``sense="max"``).

    Args:
        model: a stable_baselines3 algorithm (or its policy); see the module docstring for the supported ones.
        eval_env: an env id string (made with ``env_kwargs``) or a zero-argument factory returning a fresh
            gymnasium env: the evaluation env, never the training env. It must repeat a rollout from the same
            reset seed (checked here; wrap it in :class:`landscape_gym.wrappers.DeterministicReset` if not).
        n_episodes: episodes per point, reset with seeds ``seed, seed + 1, ...`` (>= 1).
        max_steps: control steps per episode; default the env's ``max_episode_steps``.
        deterministic: use the mean action (``True``) or sample actions (``False``).
        seed: first reset seed (an int >= 0).
        noise_seed: seed of the action noise of stochastic evaluation (default ``seed``).
        vec_normalize: ``"auto"`` (the model's ``VecNormalize``, if any, read at each :meth:`snapshot`), a
            ``VecNormalize`` whose statistics are copied, or ``None`` (no observation normalization).
        check_determinism: run the eval env twice from the same seed here and refuse one that does not repeat.
        env_kwargs: ``gym.make`` arguments when ``eval_env`` is an env id.
        center: the slice center; default the actor's current parameters.
        backend: how episodes are simulated: ``"generic"`` (an :class:`~landscape_gym.rollout.EnvPool` of env
            copies), ``"mujoco"`` (:class:`~landscape_gym.objectives.mujoco_fast.MujocoClosedLoop`: physics on
            ``threads`` threads, observations and rewards recomputed from the states, the same returns; Hopper,
            Walker2d and HalfCheetah v5 only) or ``"auto"`` (``"mujoco"`` where supported, else ``"generic"``; the
            reason is in ``backend_reason``).
        threads: physics threads of the ``"mujoco"`` backend; default all cores in this process, and 1 in a copy
            sent to a worker process (the ``"processes"`` and ``"ray"`` backends of
            :func:`landscape_gym.landscape.evaluate` run one worker per core).

    Pickling (the ``"processes"`` and ``"ray"`` execution backends send the objective to workers): the copy
    keeps detached clones of the actor tensors, the frozen normalization statistics and the env factory (an
    env id becomes a picklable :class:`GymMake`; a factory you give must itself be picklable, e.g.
    :class:`~landscape_gym.objectives.trajectory.EnvFactory`), never the model; it can evaluate but not
    :meth:`snapshot`.

    Attributes ``shapes`` and ``names`` describe the tensors of the vector; ``effective_episodes`` is the
    number of episodes actually simulated per point (1 when N identical episodes were detected);
    ``simulated_steps`` counts the control steps simulated so far.

    Example:
        >>> import torch; _ = torch.manual_seed(0)
        >>> from stable_baselines3 import PPO
        >>> model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu")
        >>> f = SB3PolicyObjective(model, "Pendulum-v1", n_episodes=2, max_steps=20)
        >>> values = f(np.stack([f.center, f.center + 0.1]))
        >>> values.shape, f.effective_episodes, f.sense
        ((2,), 2, 'max')
    """

    def __init__(
        self,
        model: Any,
        eval_env: str | Callable[[], gym.Env],
        *,
        n_episodes: int = 1,
        max_steps: int | None = None,
        deterministic: bool = True,
        seed: int = 0,
        noise_seed: int | None = None,
        vec_normalize: Any = "auto",
        check_determinism: bool = True,
        env_kwargs: dict[str, Any] | None = None,
        center: np.ndarray | None = None,
        backend: str = "auto",
        threads: int | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"`backend` should be one of {BACKENDS}. Received {backend!r}")
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int | np.integer)
                                    or threads < 1):
            raise ValueError(f"`threads` should be None (all cores) or an int >= 1. Received {threads!r}")
        if isinstance(n_episodes, bool) or not isinstance(n_episodes, int | np.integer) or n_episodes < 1:
            raise ValueError(f"`n_episodes` should be an int >= 1. Received {n_episodes!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"`seed` should be an int >= 0. Received {seed!r}")
        if max_steps is not None and (not isinstance(max_steps, int | np.integer) or max_steps < 1):
            raise ValueError(f"`max_steps` should be None (the env's limit) or an int >= 1. Received {max_steps!r}")
        self._actor = _inspect_actor(model)
        self._model = model
        self.make_env = make_env_factory(eval_env, env_kwargs)
        probe = self.make_env()
        if not isinstance(probe, gym.Env):
            raise TypeError(f"`eval_env` should return a gymnasium.Env. It returned {type(probe).__name__}")
        policy = _policy_of(model)
        self.action_space = policy.action_space
        self.observation_space = policy.observation_space
        if not _same_space(probe.action_space, policy.action_space):
            raise ValueError(
                f"the eval env's action space {probe.action_space} is not the one the actor serves "
                f"({policy.action_space}); give an eval env of the task the model was trained on"
            )
        if getattr(probe.observation_space, "shape", None) != policy.observation_space.shape:
            raise ValueError(
                f"the eval env's observation space {probe.observation_space} does not match the model's "
                f"({policy.observation_space})"
            )
        if not deterministic and self._actor.noise is None:
            raise ValueError(
                f"`deterministic=False` is not available for this actor ({self._actor.algorithm}: "
                "a deterministic actor or gSDE); use deterministic=True"
            )
        if max_steps is None:
            spec_steps = getattr(probe.spec, "max_episode_steps", None) if probe.spec is not None else None
            if spec_steps is None:
                raise ValueError("`max_steps` is required: the eval env has no max_episode_steps")
            max_steps = int(spec_steps)
        self.max_steps = int(max_steps)
        self.n_episodes = int(n_episodes)
        self.deterministic = bool(deterministic)
        self.seed = int(seed)
        self.noise_seed = int(seed if noise_seed is None else noise_seed)
        self.env_id = probe.spec.id if probe.spec is not None else type(probe.unwrapped).__name__

        if check_determinism:
            from landscape_gym.wrappers.determinism import check_determinism as _check

            report = _check(self.make_env, n_steps=min(self.max_steps, 50), seed=self.seed)
            if not report.exact:
                raise ValueError(
                    f"the eval env {self.env_id!r} is not deterministic: two fresh copies reset with seed {self.seed} "
                    f"and given the same actions differ (max |Δobs| {report.max_abs_observation_diff:.3g}, "
                    f"max |Δreward| {report.max_abs_reward_diff:.3g}). A landscape needs the same point to give the "
                    "same value: wrap the env in landscape_gym.wrappers.DeterministicReset (zero_reset_noise=True "
                    "for a fixed initial state) and check it with landscape_gym.wrappers.check_determinism"
                )
        first = [np.asarray(probe.reset(seed=self.seed + i)[0], dtype=np.float64).ravel()
                 for i in range(self.n_episodes)]
        self.backend, self.backend_reason = self._select_backend(backend, probe)
        probe.close()
        identical = all(np.array_equal(first[0], o) for o in first[1:])
        self.effective_episodes = 1 if (identical and self.deterministic) else self.n_episodes

        self._vec_normalize = vec_normalize
        self._obs_stats: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self._read_normalization()
        self.threads = None if threads is None else int(threads)
        self._pool: EnvPool | None = None
        self._fast: Any = None
        self.simulated_steps = 0
        self.last_eval_seconds = 0.0
        vec = _flatten(self._actor.params)
        super().__init__(
            dim=vec.size,
            center=vec if center is None else center,
            sense="max",
            name=f"{self._actor.algorithm.lower()}-policy-{self.env_id}",
            label="mean return",
        )

    @staticmethod
    def _select_backend(requested: str, probe: gym.Env) -> tuple[str, str]:
        if requested == "generic":
            return "generic", "requested"
        from landscape_gym.objectives.mujoco_fast import fast_path_support

        ok, reason = fast_path_support(probe)
        if ok:
            return "mujoco", "closed loop: " + reason.replace("mujoco.rollout", "threaded mj_step")
        if requested == "mujoco":
            raise ValueError(f"`backend='mujoco'` is not available for this eval env: {reason}")
        return "generic", reason

    def _rollouts(self) -> Any:
        """The engine with ``rollout(k, act, max_steps, seed)``: the env pool or the MuJoCo closed loop."""
        # A forked worker (the "processes" backend forks on Linux) inherits these engines unpickled: the closed
        # loop rebuilds its threads there itself, one physics thread per worker unless `threads` was given.
        if self.backend == "mujoco":
            if self._fast is None:
                from landscape_gym.objectives.mujoco_fast import MujocoClosedLoop

                self._fast = MujocoClosedLoop(self.make_env, threads=self.threads)
            return self._fast
        if self._pool is None:
            self._pool = EnvPool(self.make_env)
        return self._pool

    def __getstate__(self) -> dict[str, Any]:
        # A worker's copy: plain tensors and statistics, no model; env copies and threads are rebuilt there.
        state = self.__dict__.copy()
        state.update(_model=None, _vec_normalize=None, _actor=self._actor.frozen(), _pool=None, _fast=None,
                     _frozen=True)
        return state

    # -- the model side --------------------------------------------------------------------------------
    @property
    def shapes(self) -> list[tuple[int, ...]]:
        """Shapes of the actor tensors the vector concatenates (for filter normalization)."""
        return list(self._actor.shapes)

    @property
    def horizon_steps(self) -> int:
        """The most control steps one point can cost (``max_steps`` times the simulated episodes)."""
        return self.max_steps * self.effective_episodes

    @property
    def names(self) -> list[str]:
        """Names of those tensors in the model's policy."""
        return list(self._actor.names)

    def parameters(self) -> np.ndarray:
        """The actor's current parameters as a flat float64 vector (a copy)."""
        return _flatten(self._actor.params)

    def snapshot(self) -> np.ndarray:
        """Set ``center`` to the actor's current parameters and freeze the current normalization statistics.

        Also refreshes the noise-scale parameters that stochastic evaluation holds fixed. Returns the center.
        """
        if getattr(self, "_frozen", False):
            raise RuntimeError("this is a pickled copy of the objective without the model; snapshot the original")
        self.center = self.parameters()
        self._read_normalization()
        return self.center.copy()

    def _read_normalization(self) -> None:
        vn = self._vec_normalize
        if isinstance(vn, str):
            if vn != "auto":
                raise ValueError(f"`vec_normalize` should be 'auto', None or a VecNormalize. Received {vn!r}")
            get = getattr(self._model, "get_vec_normalize_env", None)
            vn = get() if callable(get) else None
        if vn is None or vn is False:
            self._obs_stats = None
            return
        from stable_baselines3.common.vec_env import VecNormalize

        if not isinstance(vn, VecNormalize):
            raise TypeError(f"`vec_normalize` should be 'auto', None or a VecNormalize. Received {type(vn).__name__}")
        if not vn.norm_obs:
            self._obs_stats = None
            return
        if isinstance(vn.obs_rms, dict):
            raise ValueError("VecNormalize with dict observations is not supported")
        self._obs_stats = (np.array(vn.obs_rms.mean, dtype=np.float64), np.array(vn.obs_rms.var, dtype=np.float64),
                           float(vn.epsilon), float(vn.clip_obs))

    # -- the batched forward pass ----------------------------------------------------------------------
    def _unflatten(self, X: np.ndarray) -> list[Any]:
        import torch

        k = X.shape[0]
        out, offset = [], 0
        for shape in self._actor.shapes:
            n = int(np.prod(shape)) if shape else 1
            out.append(torch.from_numpy(np.ascontiguousarray(X[:, offset:offset + n], dtype=np.float32))
                       .reshape(k, *shape))
            offset += n
        return out

    def _preprocess(self, obs: np.ndarray) -> np.ndarray:
        if self._obs_stats is None:
            return obs.astype(np.float32)
        mean, var, eps, clip = self._obs_stats
        return np.clip((obs - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)

    def _forward(self, weights: list[Any], obs: Any) -> tuple[Any, Any]:
        """Latent and output of K stacked actors; ``obs`` is a float32 tensor (K, M, obs_dim)."""
        import torch

        h, latent = obs, obs
        for i, layer in enumerate(self._actor.layers):
            if i == self._actor.latent_end:
                latent = h
            if layer[0] == "linear":
                w = weights[layer[1]].transpose(1, 2)
                h = torch.bmm(h, w) if layer[2] is None else torch.baddbmm(weights[layer[2]].unsqueeze(1), h, w)
            else:
                h = layer[1](h)
        if self._actor.latent_end >= len(self._actor.layers):
            latent = h
        return latent, h

    def _actions(self, weights: list[Any], obs: np.ndarray, k: int, noise: np.ndarray | None) -> np.ndarray:
        """Actions of K actors for their M = rows/K observations each (rows ordered actor-major)."""
        import torch

        x = torch.from_numpy(self._preprocess(obs)).reshape(k, -1, obs.shape[-1])
        latent, out = self._forward(weights, x)
        out = out.reshape(-1, out.shape[-1])
        actor = self._actor
        if actor.post == "argmax":
            probs = torch.softmax(out, dim=1)
            if noise is not None:  # Gumbel-max sampling with the shared noise
                return torch.argmax(out + torch.from_numpy(noise.astype(np.float32)), dim=1).numpy()
            return torch.argmax(probs, dim=1).numpy()
        if noise is not None:
            eps = torch.from_numpy(noise.astype(np.float32))
            if actor.noise == "gaussian":
                out = out + torch.exp(actor.log_std.detach().cpu().float()) * eps
            elif actor.noise == "squashed":
                head = actor.log_std_head
                log_std = torch.nn.functional.linear(latent.reshape(-1, latent.shape[-1]),
                                                     head.weight.detach().cpu().float(),
                                                     head.bias.detach().cpu().float())
                out = out + torch.exp(torch.clamp(log_std, _LOG_STD_MIN, _LOG_STD_MAX)) * eps
        if actor.squash:
            out = torch.tanh(out)
        actions = out.numpy()
        space = self.action_space
        if actor.post == "unscale":
            return space.low + (0.5 * (actions + 1.0) * (space.high - space.low))
        return np.clip(actions, space.low, space.high)

    def predict(self, X: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions of K parameter vectors on observations ``obs`` (M, obs_dim): shape (K, M, ...).

        The same computation the rollouts use, exposed to compare with ``model.predict(obs, deterministic=True)``.
        """
        import torch

        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, int(np.prod(self.observation_space.shape)))
        k, m = X.shape[0], obs.shape[0]
        with torch.no_grad():
            acts = self._actions(self._unflatten(X), np.tile(obs, (k, 1)), k, None)
        return acts.reshape(k, m, *self.action_space.shape)

    # -- the objective ---------------------------------------------------------------------------------
    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        import torch

        t0 = time.perf_counter()
        k, n = X.shape[0], self.effective_episodes
        threads = torch.get_num_threads()
        # One thread: torch's default thread count made PPO training 8x slower on the 2-core machines this
        # runs on, and the forward passes here are small; the caller's setting is restored below.
        torch.set_num_threads(1)
        try:
            with torch.no_grad():
                weights = self._unflatten(X)
                rng = None if self.deterministic else np.random.default_rng(self.noise_seed)
                act_dim = int(self.action_space.n) if self._actor.post == "argmax" else int(
                    np.prod(self.action_space.shape))

                def act(obs: np.ndarray, t: int) -> np.ndarray:
                    noise = None
                    if rng is not None:
                        if self._actor.post == "argmax":
                            eps = -np.log(-np.log(rng.uniform(1e-12, 1.0, (n, act_dim))))
                        else:
                            eps = rng.standard_normal((n, act_dim))
                        noise = np.tile(eps, (k, 1))
                    return self._actions(weights, obs, k, noise)

                seeds = [self.seed + i for _ in range(k) for i in range(n)]
                result = self._rollouts().rollout(k * n, act, max_steps=self.max_steps, seed=seeds)
        finally:
            torch.set_num_threads(threads)
        self.simulated_steps += result.steps
        self.last_eval_seconds = time.perf_counter() - t0
        return result.returns.reshape(k, n).mean(axis=1)

    def metadata(self) -> dict[str, Any]:
        return {
            **super().metadata(),
            "kind": "sb3-policy",
            "algorithm": self._actor.algorithm,
            "env_id": self.env_id,
            "n_episodes": self.n_episodes,
            "effective_episodes": self.effective_episodes,
            "max_steps": self.max_steps,
            "deterministic": self.deterministic,
            "seed": self.seed,
            "noise_seed": self.noise_seed,
            "obs_normalization": self._obs_stats is not None,
            "parameter_names": self.names,
            "parameter_shapes": [list(s) for s in self.shapes],
            "backend": self.backend,
        }

    def close(self) -> None:
        """Close the evaluation env copies and the physics threads."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        if self._fast is not None:
            self._fast.close()
            self._fast = None
