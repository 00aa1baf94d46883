"""The actor of a Stable-Baselines3 policy as an objective: parameters in, mean episode return out.

Holds:

- :class:`SB3PolicyObjective`: ``objective(X)`` takes K flat parameter vectors of the model's *actor*
  (the weights that map an observation to an action; critics never) and returns the mean undiscounted
  return of N evaluation episodes of each, on a separate evaluation env. The K policies run together:
  every control step is one batched forward pass of the K stacked actors
  (:class:`~landscape_gym.objectives.sb3_actor.BatchedActor`: which parameters make up the actor, how actions
  follow ``model.predict``) for all K·N episodes of a rollout engine; the parameters are never loaded into the
  model.

Two paths (``batching_used``, and ``batching_reason`` for why): an MLP actor (a ``FlattenExtractor``, ``Linear``
layers and parameter-free activations) runs on the hand-stacked pass above (``"stacked"``). Every other feed-forward
policy goes through the generic torch path (``"vmap"``): ``CnnPolicy`` on image observations, ``MultiInputPolicy``
(``Dict`` observations of ``Box`` entries), any features extractor, layers the stacked pass does not replicate, and
DQN (its greedy policy, the argmax of ``q_net``; the vector spans ``q_net``, never ``q_net_target``). There the
policy's own submodules (:func:`~landscape_gym.objectives.sb3_actor.torch_actor`: the features extractor, the latent
net and the action head, with ``model.predict``'s observation preprocessing: channels-last images transposed as
``VecTransposeImage`` does, uint8 images scaled to [0, 1]) run in a
:class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective`, whose rollouts, batching
(``torch.func.vmap``), snapshots and pickled copies this objective uses. Stochastic evaluation on that path samples
the torch distribution (PPO's and A2C's Gaussian and categorical policies) with torch's generator seeded with
``noise_seed``, not the stacked path's numpy noise; DQN, gSDE and off-policy actors there evaluate deterministically.
Recurrent policies are refused: their action depends on a hidden state carried from step to step, which a parameter
vector alone does not give.

Observations are normalized with frozen ``VecNormalize`` statistics (``obs_rms``, ``clip_obs``, ``epsilon``)
copied at the last snapshot; stochastic evaluation scales its noise by the actor's noise-scale parameters
(``log_std``, SAC's ``log_std`` head) copied at the same moment, so training that goes on between a snapshot and its
evaluation changes neither.

**Metadata** (the chunk store's fingerprint): the evaluation settings, the env factory, the actor's layer chain, and
SHA-256 digests of the frozen normalization statistics and (stochastic evaluation) of the noise-scale parameters; on
the generic path the policy module's structure and a digest of its frozen tensors (``log_std``, buffers) in place of
the layer chain.

Episodes: episode ``i`` of every point resets its env copy with seed ``seed + i`` (common random numbers: the
same N initial states at every grid point). When all N resets give the same observation (an env under
:class:`landscape_gym.wrappers.DeterministicReset`) and the policy is deterministic, the N episodes would be
identical, so one is simulated (``effective_episodes == 1``). Stochastic evaluation draws its action noise
from ``numpy.random.default_rng(noise_seed)``, the same sequence for every point. An episode stops at its
first ``terminated`` or ``truncated`` or after ``max_steps``. The same episodes give per-point statistics (length,
termination fraction, return spread: :meth:`SB3PolicyObjective.evaluate_with_diagnostics`).

Simulation (``engine``, chosen by :class:`~landscape_gym.engines.selection.EngineChoice`): an
:class:`~landscape_gym.engines.env_pool.EnvPool` of env copies (any env), or, for Hopper-v5, Walker2d-v5 and
HalfCheetah-v5 without reward-changing wrappers, :class:`~landscape_gym.engines.mujoco_closed_loop.MujocoClosedLoop`:
the physics of every live episode on a pool of threads, observations, rewards and termination recomputed from the
states (the same returns to the last bit of the physics). ``"auto"`` picks the closed loop where it applies. The
objective pickles (detached actor tensors, frozen statistics, the env factory), so the ``"processes"`` and
``"ray"`` backends of :func:`landscape_gym.grid.landscape.evaluate` run it in worker processes, each single-threaded.

SB3 and torch are imported inside the functions that need them, so ``import landscape_gym`` stays light.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.common.threads import torch_threads
from landscape_gym.common.validation import check_bool, check_choice, check_int, check_mapping, check_seed
from landscape_gym.engines import ENGINES, EngineChoice, RolloutEngine, RolloutResult
from landscape_gym.envs.factory import as_env_factory, build_env
from landscape_gym.objectives.episodes import EpisodeObjective, episode_limit
from landscape_gym.objectives.sb3_actor import (
    BatchedActor,
    _algorithm_name,
    check_not_recurrent,
    digest,
    inspect_actor,
    policy_of,
    same_space,
    stacked_refusal,
    torch_actor,
)

__all__ = ["SB3PolicyObjective"]


def _check_eval_env(probe: Any, policy: Any, *, observations: bool = True) -> None:
    """Refuse an eval env that is not a gymnasium env or does not serve the actor's spaces (``observations=False``:
    the action space only; the generic path maps the observations itself, with
    :func:`~landscape_gym.objectives.sb3_actor.observation_layout`)."""
    if not isinstance(probe, gym.Env):
        raise TypeError(f"`eval_env` should return a gymnasium.Env. It returned {type(probe).__name__}")
    if not same_space(probe.action_space, policy.action_space):
        raise ValueError(
            f"`eval_env` has the action space {probe.action_space}, not the one the actor serves "
            f"({policy.action_space}); give an eval env of the task the model was trained on"
        )
    if observations and getattr(probe.observation_space, "shape", None) != policy.observation_space.shape:
        raise ValueError(
            f"`eval_env` has the observation space {probe.observation_space}, not the model's "
            f"({policy.observation_space})"
        )


class _FlatObservations:
    """An env factory whose envs flatten their ``Dict`` observations (``gymnasium.wrappers.FlattenObservation``): the
    rollout engines step with rows of flat observations; the policy module splits them back (picklable)."""

    def __init__(self, make: Callable[[], gym.Env]) -> None:
        self.make = make

    def __call__(self) -> gym.Env:
        return gym.wrappers.FlattenObservation(self.make())


class SB3PolicyObjective(EpisodeObjective):
    """Mean return of N episodes as a function of an SB3 actor's flat parameter vector (``sense="max"``).

    Args:
        model: a stable_baselines3 algorithm (or its policy): an MLP actor (PPO, A2C, SAC, TD3, DDPG, TQC) on the
            stacked path; ``CnnPolicy``, ``MultiInputPolicy``, any features extractor, and DQN on the generic
            torch path (see the module docstring and :mod:`landscape_gym.objectives.sb3_actor`).
        eval_env: an env id string (made with ``env_kwargs``), an :class:`~landscape_gym.envs.factory.EnvFactory`
            or a zero-argument factory returning a fresh gymnasium env: the evaluation env, never the training
            env. It must repeat a rollout from the same reset seed (checked here; wrap it in
            :class:`landscape_gym.wrappers.DeterministicReset` if not).
        n_episodes: episodes per point, reset with seeds ``seed, seed + 1, ...`` (>= 1).
        max_steps: control steps per episode; default the env's ``max_episode_steps``.
        deterministic: use the mean action (``True``) or sample actions (``False``).
        seed: first reset seed (an int >= 0).
        noise_seed: seed of the action noise of stochastic evaluation (default ``seed``).
        vec_normalize: ``"auto"`` (the model's ``VecNormalize``, if any, read at each :meth:`snapshot`), a
            ``VecNormalize`` whose statistics are copied, or ``None`` (no observation normalization).
        check_determinism: run the eval env twice from the same seed here and refuse one that does not repeat
            (:func:`landscape_gym.wrappers.require_determinism`).
        env_kwargs: ``gym.make`` arguments when ``eval_env`` is an env id.
        center: the slice center; default the actor's current parameters.
        engine: how episodes are simulated, one of :data:`~landscape_gym.engines.ENGINES`: ``"generic"`` (an
            :class:`~landscape_gym.engines.env_pool.EnvPool` of env copies), ``"mujoco"``
            (:class:`~landscape_gym.engines.mujoco_closed_loop.MujocoClosedLoop`: physics on ``threads`` threads,
            observations and rewards recomputed from the states, the same returns; Hopper, Walker2d and
            HalfCheetah v5 only) or ``"auto"`` (``"mujoco"`` where supported, else ``"generic"``; the reason is in
            ``engine_reason``).
        threads: physics threads of the ``"mujoco"`` engine; default all cores in this process, and 1 in a copy
            sent to a worker process (the ``"processes"`` and ``"ray"`` backends of
            :func:`landscape_gym.grid.landscape.evaluate` run one worker per core).

    Pickling (the ``"processes"`` and ``"ray"`` execution backends send the objective to workers): the copy
    keeps detached clones of the actor tensors, the frozen normalization statistics and the env factory (an
    env id becomes a picklable :class:`~landscape_gym.envs.factory.EnvFactory`; a factory you give must itself
    be picklable, e.g. an ``EnvFactory``), never the model; it can evaluate but not :meth:`snapshot`.

    Attributes ``shapes`` and ``names`` describe the tensors of the vector (named as in
    ``policy.named_parameters()``); ``batching_used`` is ``"stacked"`` or ``"vmap"`` (the generic path) and
    ``batching_reason`` why; ``effective_episodes`` is the
    number of episodes actually simulated per point (1 when N identical episodes were detected: ``exact``, a fixed
    start under a deterministic policy); ``simulated_steps`` counts the control steps simulated so far.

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
        engine: str = "auto",
        threads: int | None = None,
    ) -> None:
        engine = check_choice(engine, "engine", ENGINES)
        threads = check_int(threads, "threads", low=1, optional=True)
        self.n_episodes = check_int(n_episodes, "n_episodes", low=1)
        self.seed = check_seed(seed)
        noise_seed = check_seed(noise_seed, "noise_seed", optional=True)
        max_steps = check_int(max_steps, "max_steps", low=1, optional=True)
        deterministic = check_bool(deterministic, "deterministic")
        check_determinism = check_bool(check_determinism, "check_determinism")
        if isinstance(vec_normalize, str) and vec_normalize != "auto":
            raise ValueError(f"`vec_normalize` should be 'auto', None or a VecNormalize. Received {vec_normalize!r}")
        check_not_recurrent(policy_of(model))
        why = stacked_refusal(policy_of(model))
        self._generic: Any = None  # the TorchPolicyObjective of the generic path
        self.batching_used = "stacked" if why is None else "vmap"
        self.batching_reason = "an MLP actor" if why is None else why  # why the path (see the class docstring)
        if why is not None:
            vec = self._init_generic(model, why, eval_env, env_kwargs, max_steps=max_steps, deterministic=deterministic,
                                     noise_seed=noise_seed, vec_normalize=vec_normalize,
                                     check_determinism=check_determinism, center=center, engine=engine, threads=threads)
            super().__init__(dim=vec.size, center=vec if center is None else center, sense="max", name=self.name,
                             label="mean return")
            return
        self._actor: BatchedActor | None = inspect_actor(model)
        self._model = model
        self.make_env = as_env_factory(eval_env, check_mapping(env_kwargs, "env_kwargs"))
        probe = build_env(self.make_env, name="eval_env", kwargs_name="env_kwargs")
        policy = policy_of(model)
        _check_eval_env(probe, policy)
        self.action_space = policy.action_space
        self.observation_space = policy.observation_space
        if not deterministic and self._actor.noise is None:
            raise ValueError(
                f"`deterministic=False` is not available for this actor ({self._actor.algorithm}: "
                "a deterministic actor or gSDE); use deterministic=True"
            )
        self.max_steps = episode_limit(probe, max_steps, "eval env")
        self.deterministic = bool(deterministic)
        self.noise_seed = self.seed if noise_seed is None else noise_seed
        self.env_id = probe.spec.id if probe.spec is not None else type(probe.unwrapped).__name__
        name = f"{self._actor.algorithm.lower()}-policy-{self.env_id}"
        if check_determinism:
            from landscape_gym.wrappers.determinism import require_determinism

            require_determinism(self.make_env, seed=self.seed, n_steps=min(self.max_steps, 50), name="eval_env")
        first = [np.asarray(probe.reset(seed=self.seed + i)[0], dtype=np.float64).ravel()
                 for i in range(max(self.n_episodes, 2))]  # two at least: is the start fixed?
        self.engine_choice = EngineChoice(engine, self.make_env, threads=threads, probe=probe,
                                          subject="this eval env", owner=name)
        self.engine, self.engine_reason = self.engine_choice.name, self.engine_choice.reason
        probe.close()
        self.count_episodes(first)
        self._vec_normalize = vec_normalize
        self._obs_stats: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self._eval_actor: BatchedActor | None = self._actor.frozen()  # noise scales as of the last snapshot
        self._read_normalization()
        self.simulated_steps = 0
        self.last_eval_seconds = 0.0
        vec = self._actor.parameters()
        super().__init__(dim=vec.size, center=vec if center is None else center, sense="max", name=name,
                         label="mean return")

    def _init_generic(self, model: Any, why: str, eval_env: Any, env_kwargs: dict[str, Any] | None, *,
                      max_steps: int | None, deterministic: bool, noise_seed: int | None, vec_normalize: Any,
                      check_determinism: bool, center: np.ndarray | None, engine: str, threads: int | None
                      ) -> np.ndarray:
        """The generic path: the policy as a :class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective`
        that this objective's rollouts, snapshots and pickled copies go through. Returns the center vector."""
        from landscape_gym.objectives.torch_policy import TorchPolicyObjective

        policy = policy_of(model)
        algorithm = _algorithm_name(model)
        self._actor, self._eval_actor, self._model = None, None, model
        self.make_env = as_env_factory(eval_env, check_mapping(env_kwargs, "env_kwargs"))
        probe = build_env(self.make_env, name="eval_env", kwargs_name="env_kwargs")
        try:
            _check_eval_env(probe, policy, observations=False)
            actor = torch_actor(model, probe.observation_space)
            if not deterministic and actor.noise is None:
                what = {"q-network": "the greedy policy of a Q-network; its epsilon-greedy exploration is not a "
                                     "function of its parameters", "actor": "an off-policy actor on the generic path"}
                raise ValueError(f"`deterministic=False` is not available for this policy ({algorithm}: "
                                 f"{what.get(actor.kind, 'gSDE')}); use deterministic=True")
            if max_steps is None:
                max_steps = getattr(probe.spec, "max_episode_steps", None) if probe.spec is not None else None
                if max_steps is None:
                    raise ValueError("`max_steps` is required: the eval env has no max_episode_steps")
            self._env_obs_shape = tuple(getattr(probe.observation_space, "shape", None) or ())
            self.env_id = probe.spec.id if probe.spec is not None else type(probe.unwrapped).__name__
        finally:
            probe.close()
        self.action_space = policy.action_space
        self.observation_space = policy.observation_space
        self.algorithm = algorithm
        self.max_steps = int(max_steps)
        self.deterministic = bool(deterministic)
        self.noise_seed = self.seed if noise_seed is None else noise_seed
        self.name = f"{algorithm.lower()}-policy-{self.env_id}"
        self._policy_class = type(policy).__name__
        self._actor_kind, self._noise = actor.kind, actor.noise
        make = _FlatObservations(self.make_env) if actor.flatten else self.make_env
        if check_determinism:
            from landscape_gym.wrappers.determinism import require_determinism

            require_determinism(make, seed=self.seed, n_steps=min(self.max_steps, 50), name="eval_env")
        self._vec_normalize = vec_normalize
        self._obs_stats = None
        self._read_normalization()
        try:
            self._generic = TorchPolicyObjective(
                actor.module, make, output=actor.output, params=actor.params, obs_transform=self._obs_transform(),
                n_episodes=self.n_episodes, max_steps=self.max_steps, deterministic=self.deterministic, seed=self.seed,
                noise_seed=self.noise_seed, check_determinism=False, center=center, engine=engine, threads=threads,
                clip_actions=actor.clip_actions, batching="vmap")
        except ValueError as err:
            raise ValueError(f"{algorithm}'s policy goes through the generic torch path ({why}), which cannot "
                             f"evaluate it: {err}") from err
        generic = self._generic
        self.engine_choice, self.engine = generic.engine_choice, generic.engine
        self.engine_reason = generic.engine_reason
        self.exact, self.effective_episodes = generic.exact, generic.effective_episodes
        self.simulated_steps = 0
        self.last_eval_seconds = 0.0
        return generic.parameters()

    def _obs_transform(self) -> Any:
        """The generic path's observation transform: the frozen normalization statistics, or None."""
        from landscape_gym.objectives.torch_policy import FrozenObsNormalization

        if self._obs_stats is None:
            return None
        mean, var, eps, clip = self._obs_stats
        if mean.shape != self._env_obs_shape:
            raise ValueError(f"`vec_normalize` normalizes observations of shape {mean.shape}, not the eval env's "
                             f"{self._env_obs_shape}")
        return FrozenObsNormalization(mean, var, epsilon=eps, clip=clip)

    def __getstate__(self) -> dict[str, Any]:
        # A worker's copy: plain tensors and statistics, no model (the engine choice leaves its engine behind).
        return {**self.__dict__, "_model": None, "_vec_normalize": None,
                "_actor": None if self._actor is None else self._actor.frozen(), "_frozen": True}

    # -- the model side --------------------------------------------------------------------------------
    @property
    def shapes(self) -> list[tuple[int, ...]]:
        """Shapes of the actor tensors the vector concatenates (for filter normalization)."""
        if self._generic is not None:
            return self._generic.shapes
        assert self._actor is not None
        return list(self._actor.shapes)

    @property
    def horizon_steps(self) -> int:
        """The most control steps one point can cost (``max_steps`` times the simulated episodes)."""
        return self.max_steps * self.effective_episodes

    @property
    def names(self) -> list[str]:
        """Names of those tensors in the model's policy."""
        if self._generic is not None:
            return self._generic.names
        assert self._actor is not None
        return list(self._actor.names)

    def parameters(self) -> np.ndarray:
        """The actor's current parameters as a flat float64 vector (a copy)."""
        if self._generic is not None:
            return self._generic.parameters()
        assert self._actor is not None
        return self._actor.parameters()

    def snapshot(self) -> np.ndarray:
        """Set ``center`` to the actor's current parameters and freeze the current normalization statistics.

        Also refreshes the noise-scale parameters that stochastic evaluation holds fixed. Returns the center.
        """
        if getattr(self, "_frozen", False):
            raise RuntimeError("this is a pickled copy of the objective without the model; snapshot the original")
        if self._generic is not None:
            self._read_normalization()
            self._generic.obs_transform = self._obs_transform()
            self.center = self._generic.snapshot()
            return self.center.copy()
        assert self._actor is not None
        self.center = self.parameters()
        self._read_normalization()
        self._eval_actor = self._actor.frozen()
        return self.center.copy()

    def snapshot_state(self) -> dict[str, Any]:
        """:meth:`snapshot` as plain data: what a pickled copy needs to evaluate around the current policy.

        ``{"center", "obs_stats", "noise"}``: the center, the frozen normalization statistics (or None) and the
        noise-scale tensors of stochastic evaluation (PPO's ``log_std``, SAC's ``log_std`` head), numpy copies.
        :meth:`apply_snapshot_state` puts them into a pickled copy (the SB3 callback's background worker).
        """
        if self._generic is not None:
            if getattr(self, "_frozen", False):
                raise RuntimeError("this is a pickled copy of the objective without the model; snapshot the original")
            self._read_normalization()
            self._generic.obs_transform = self._obs_transform()
            inner = self._generic.snapshot_state()
            self.center = np.array(inner["center"])
            return {"center": inner["center"], "obs_stats": self._obs_stats_copy(), "state": inner["state"]}
        center = self.snapshot()
        assert self._actor is not None
        noise: dict[str, Any] = {}
        if self._actor.log_std is not None:
            noise["log_std"] = self._actor.log_std.detach().cpu().numpy().copy()
        if self._actor.log_std_head is not None:
            noise["log_std_head"] = {k: v.detach().cpu().numpy().copy()
                                     for k, v in self._actor.log_std_head.state_dict().items()}
        return {"center": center, "obs_stats": self._obs_stats_copy(), "noise": noise}

    def _obs_stats_copy(self) -> tuple[Any, ...] | None:
        return None if self._obs_stats is None else tuple(
            s.copy() if isinstance(s, np.ndarray) else s for s in self._obs_stats)

    def apply_snapshot_state(self, state: dict[str, Any]) -> None:
        """Evaluate around a snapshot of :meth:`snapshot_state` from now on (a pickled copy only).

        The original reads its model at each :meth:`snapshot`; loading a state into it would write the model's
        noise-scale tensors, so it refuses.
        """
        if not getattr(self, "_frozen", False):
            raise RuntimeError("apply_snapshot_state is for a pickled copy; the original reads its model (snapshot)")
        import torch

        center = np.asarray(state["center"], dtype=np.float64)
        if center.shape != (self.dim,):
            raise ValueError(f"the snapshot's `center` should have shape ({self.dim},). Received {center.shape}")
        if self._generic is not None:
            self._generic.apply_snapshot_state({"center": center, "state": state["state"]})
            self.center = center.copy()
            self._obs_stats = state["obs_stats"]
            self._generic.obs_transform = self._obs_transform()
            return
        assert self._actor is not None
        self.center = center.copy()
        self._obs_stats = state["obs_stats"]
        noise = state.get("noise") or {}
        if "log_std" in noise:
            self._actor.log_std = torch.from_numpy(np.array(noise["log_std"]))
        if "log_std_head" in noise:
            self._actor.log_std_head.load_state_dict({k: torch.from_numpy(np.array(v))
                                                      for k, v in noise["log_std_head"].items()})
        self._eval_actor = self._actor.frozen()  # what the rollouts and metadata() read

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
    def _preprocess(self, obs: np.ndarray) -> np.ndarray:
        if self._obs_stats is None:
            return obs.astype(np.float32)
        mean, var, eps, clip = self._obs_stats
        return np.clip((obs - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)

    def _actions(self, weights: list[Any], obs: np.ndarray, k: int, noise: np.ndarray | None) -> np.ndarray:
        """Actions of K actors for their M = rows/K observations each (rows ordered actor-major)."""
        assert self._eval_actor is not None  # the stacked path
        return self._eval_actor.actions(weights, self._preprocess(obs), k, noise, self.action_space)

    def predict(self, X: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions of K parameter vectors on observations ``obs`` (M, obs_dim): shape (K, M, ...).

        The same computation the rollouts use, exposed to compare with ``model.predict(obs, deterministic=True)``. On
        the generic path ``obs`` are the eval env's observations in its own shape (``(M, H, W, C)`` images as the env
        gives them; a ``Dict`` as ``gymnasium.spaces.flatten`` flattens it).
        """
        import torch

        if self._generic is not None:  # obs in the eval env's shape (a Dict flattened)
            return self._generic.predict(X, obs)
        assert self._actor is not None
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, int(np.prod(self.observation_space.shape)))
        k, m = X.shape[0], obs.shape[0]
        with torch.no_grad():
            acts = self._actions(self._actor.unflatten(X), np.tile(obs, (k, 1)), k, None)
        return acts.reshape(k, m, *self.action_space.shape)

    # -- the objective ---------------------------------------------------------------------------------
    def rollout_engine(self) -> RolloutEngine:
        """The engine the episodes run on (built on first use; see ``engine`` and ``engine_reason``)."""
        return self.engine_choice.get()

    def _rollouts(self, X: np.ndarray) -> RolloutResult:
        """The K·N episodes of a batch, point-major (counted in ``simulated_steps`` and ``last_eval_seconds``)."""
        import torch

        if self._generic is not None:  # TorchPolicyObjective's rollouts
            result: RolloutResult = self._generic._rollouts(X)
            self.simulated_steps += result.steps
            self.last_eval_seconds = self._generic.last_eval_seconds
            return result
        assert self._actor is not None
        t0 = time.perf_counter()
        k, n = X.shape[0], self.effective_episodes
        with torch_threads(1), torch.no_grad():
            weights = self._actor.unflatten(X)
            rng = None if self.deterministic else np.random.default_rng(self.noise_seed)
            argmax = self._actor.post == "argmax"
            act_dim = int(self.action_space.n) if argmax else int(np.prod(self.action_space.shape))

            def act(obs: np.ndarray, t: int) -> np.ndarray:
                noise = None
                if rng is not None:
                    if argmax:
                        eps = -np.log(-np.log(rng.uniform(1e-12, 1.0, (n, act_dim))))
                    else:
                        eps = rng.standard_normal((n, act_dim))
                    noise = np.tile(eps, (k, 1))
                return self._actions(weights, obs, k, noise)

            return self.run_episodes(act, k, t0)

    def metadata(self) -> dict[str, Any]:
        """The evaluation settings, env, actor structure and digests of the frozen statistics (see the module doc);
        on the generic path the policy module's structure and the digest of its frozen tensors (``log_std``,
        buffers), from its TorchPolicyObjective, in place of the layer chain."""
        stats = None
        if self._obs_stats is not None:
            mean, var, eps, clip = self._obs_stats
            stats = {"epsilon": eps, "clip_obs": clip, "sha256": digest(mean, var)}
        noise: dict[str, Any] | None = None
        if self._generic is not None:
            inner = self._generic.metadata()
            algorithm = self.algorithm
            noise = None if self.deterministic else {"kind": self._noise, "sampler": "torch"}
            actor_doc = {"batching": "vmap", "policy": self._policy_class, "kind": self._actor_kind,
                         "output": inner["output"], "clip_actions": inner["clip_actions"],
                         "structure_sha256": inner["structure_sha256"], "frozen_sha256": inner["frozen_sha256"]}
        else:
            actor = self._eval_actor
            assert actor is not None and self._actor is not None
            algorithm = self._actor.algorithm
            if not self.deterministic:
                noise = {"kind": actor.noise, "sha256": digest(*actor.noise_tensors())}
            actor_doc = {"layers": [layer[0] if layer[0] == "linear" else type(layer[1]).__name__
                                    for layer in actor.layers], "squash": actor.squash, "post": actor.post}
        return {
            **super().metadata(),
            "kind": "sb3-policy",
            "algorithm": algorithm,
            "obs_normalization": self._obs_stats is not None,
            "obs_statistics": stats,
            "action_noise": noise,
            "actor": actor_doc,
        }

    def close(self) -> None:
        """Close the evaluation env copies and the physics threads."""
        self.engine_choice.close()
