"""Any torch policy as an objective: the parameters of a ``torch.nn.Module`` in, mean episode return out.

Holds:

- :data:`OUTPUTS`: what the module's forward pass returns, the values of ``output=``: ``"action"`` (actions),
  ``"distribution"`` (a ``torch.distributions.Distribution`` over actions) or ``"q_values"`` (one value per
  action of a ``Discrete`` space; the policy is its greedy argmax).
- :class:`TorchPolicyObjective`: ``objective(X)`` takes K flat vectors of the module's parameters that span the
  landscape (all of them, or a named subset such as the actor of an actor-critic agent; the others stay at their
  values) and returns the mean undiscounted return of N episodes of each on an evaluation env. Every control step
  is one batched forward pass of the K policies through :func:`torch.func.functional_call` under
  :func:`torch.func.vmap`, for any architecture (convolutions, normalization layers, custom ``forward`` code); the
  parameters are never loaded into the module.
  A plain MLP (an ``nn.Sequential`` of ``Linear`` layers and activations, every parameter in the vector) runs
  instead on the hand-stacked path of SB3 actors (:class:`~landscape_gym.objectives.sb3_actor.BatchedActor`: the K
  weight matrices stacked, one ``torch.baddbmm`` per layer), which ``scripts/bench_torch_policy.py`` measures faster
  for MLPs up to K in the hundreds (``batching=``, :data:`BATCHINGS`).
- :class:`FrozenObsNormalization`: an observation transform of frozen running statistics,
  ``clip((obs - mean) / sqrt(var + epsilon), -clip, clip)`` (the form of SB3's ``VecNormalize`` and Gymnasium's
  ``NormalizeObservation``), picklable and fingerprinted.

How a forward pass becomes actions:

- ``"action"``: the output is the action, shape ``(M, *action_shape)`` for M observations (``(M,)`` integer
  actions for a ``Discrete`` space); deterministic evaluation only.
- ``"distribution"``: deterministic evaluation takes the distribution's ``mode`` (the mean of a Gaussian; for a
  ``TransformedDistribution`` without one, the mode of its base pushed through its transforms, e.g. ``tanh`` of
  the Gaussian mean of a squashed policy); stochastic evaluation (``deterministic=False``) draws a sample: a
  reparameterized ``rsample()`` where the distribution has one, Gumbel-max on the logits of a ``Categorical``.
  The random numbers come from torch's generator seeded with ``noise_seed`` at the start of each evaluation,
  inside :func:`torch.random.fork_rng` (the caller's global RNG is left as it was), and ``vmap`` runs with
  ``randomness="same"``: every point sees the same noise (common random numbers), whatever the batch size.
- ``"q_values"``: the output is ``(M, n)`` action values; the action is their argmax (deterministic only).

Box actions are clipped to the action space's bounds (``clip_actions=True``, what ``model.predict`` and CleanRL's
``ClipAction`` do), unless the module bounds them itself.

The module is evaluated as a frozen copy on the CPU in eval mode (``module.eval()``: dropout off, batch norm on
its running statistics), copied at construction and at each :meth:`TorchPolicyObjective.snapshot`; training that
goes on between a snapshot and its evaluation changes nothing. Observations (float64 from the env, in the
observation space's shape) pass through ``obs_transform`` first, then are cast to the module's dtype.

Episodes, engines, determinism check, diagnostics and pickling follow
:class:`~landscape_gym.objectives.policy.SB3PolicyObjective`: episode ``i`` of every point resets with seed
``seed + i``, one episode stands for N when the starts are identical and the policy deterministic
(``effective_episodes``), the rollouts run on the engine :class:`~landscape_gym.engines.EngineChoice` picks, and a
pickled copy holds the frozen module copy (its class must be importable), the transform and the env factory.

**Metadata** (the chunk store's fingerprint): the evaluation settings, the env factory, the module's class and a
digest of its structure, the names and shapes of the parameters of the vector, a digest of the frozen parameters
and buffers outside it, and the observation transform (its own ``metadata()`` where it has one, else its name).

torch is imported inside the functions that need it, so importing this module stays light.
"""

from __future__ import annotations

import copy
import hashlib
import pickle
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.common.threads import torch_threads
from landscape_gym.common.validation import (
    check_array,
    check_bool,
    check_callable,
    check_choice,
    check_int,
    check_mapping,
    check_number,
    check_seed,
)
from landscape_gym.engines import ENGINES, EngineChoice, RolloutEngine, RolloutResult
from landscape_gym.envs.factory import as_env_factory, build_env
from landscape_gym.objectives.episodes import EpisodeObjective, episode_limit
from landscape_gym.objectives.sb3_actor import digest

__all__ = ["BATCHINGS", "OUTPUTS", "FrozenObsNormalization", "TorchPolicyObjective"]

OUTPUTS: tuple[str, ...] = ("action", "distribution", "q_values")
"""What the module returns (``output=``): actions, a ``torch.distributions.Distribution``, or Q-values."""

BATCHINGS: tuple[str, ...] = ("auto", "vmap", "stacked")
"""How K parameter vectors run in one forward pass (``batching=``): ``"vmap"`` (``torch.func``, any module),
``"stacked"`` (the weights of a chain of ``Linear`` layers stacked, one ``torch.baddbmm`` per layer) or ``"auto"``
(``"stacked"`` where it applies: it is faster for MLPs, see ``scripts/bench_torch_policy.py``)."""


class FrozenObsNormalization:
    """``clip((obs - mean) / sqrt(var + epsilon), -clip, clip)`` with frozen statistics (``clip=None``: no clip).

    Example:
        >>> norm = FrozenObsNormalization(mean=[1.0, 0.0], var=[4.0, 1.0], epsilon=0.0, clip=1.5)
        >>> norm(np.array([[3.0, 5.0]])).tolist()
        [[1.0, 1.5]]
    """

    def __init__(self, mean: Any, var: Any, *, epsilon: float = 1e-8, clip: float | None = None) -> None:
        self.mean = check_array(mean, "mean").copy()
        self.var = check_array(var, "var").copy()
        if self.var.shape != self.mean.shape:
            raise ValueError(f"`var` should have the shape of `mean` {self.mean.shape}. Received {self.var.shape}")
        if np.any(self.var < 0):
            raise ValueError("`var` should be >= 0 (variances). Received negative entries")
        self.epsilon = check_number(epsilon, "epsilon", low=0)
        self.clip = check_number(clip, "clip", low=0, low_open=True, optional=True)

    @classmethod
    def from_running_stats(cls, rms: Any, *, epsilon: float = 1e-8, clip: float | None = None
                           ) -> FrozenObsNormalization:
        """Copies of the ``mean`` and ``var`` of a running-statistics object (SB3's ``VecNormalize.obs_rms``,
        Gymnasium's ``NormalizeObservation.obs_rms``) as they are now."""
        if not (hasattr(rms, "mean") and hasattr(rms, "var")):
            raise ValueError(f"`rms` should have `mean` and `var` attributes (running statistics). Received {rms!r}")
        return cls(np.array(rms.mean, dtype=np.float64), np.array(rms.var, dtype=np.float64), epsilon=epsilon,
                   clip=clip)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        out = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return out if self.clip is None else np.clip(out, -self.clip, self.clip)

    def metadata(self) -> dict[str, Any]:
        """The statistics as a digest, with epsilon and the clip (JSON)."""
        return {"kind": "normalization", "epsilon": self.epsilon, "clip": self.clip,
                "sha256": digest(self.mean, self.var)}


def _selected(named: list[tuple[str, Any]], params: Any) -> list[str]:
    """The names of ``module.named_parameters()`` that ``params`` selects (see :class:`TorchPolicyObjective`)."""
    names = [n for n, _ in named]
    if params is None:
        return names
    if isinstance(params, str):
        params = [params]
    if not isinstance(params, Sequence) or not params or not all(isinstance(p, str) and p for p in params):
        raise ValueError("`params` should be None (all parameters) or a non-empty list of parameter names or "
                         f"module prefixes of module.named_parameters(). Received {params!r}")
    chosen: set[str] = set()
    for p in params:
        prefix = p if p.endswith(".") else p + "."
        hit = [n for n in names if n == p or n.startswith(prefix)]
        if not hit:
            shown = names if len(names) <= 12 else [*names[:12], f"... ({len(names)} in all)"]
            raise ValueError(f"`params` entry {p!r} matches no parameter of the module; allowed: the names of "
                             f"module.named_parameters() or their module prefixes, {shown}")
        chosen.update(hit)
    return [n for n in names if n in chosen]  # the module's order, whatever the order of `params`


def _mode(dist: Any) -> Any:
    """The distribution's mode; for a transformed one without it, the base's mode through the transforms."""
    import torch.distributions as D

    try:
        return dist.mode
    except NotImplementedError:
        if isinstance(dist, D.TransformedDistribution):
            x = _mode(dist.base_dist)
            for t in dist.transforms:
                x = t(x)
            return x
        if isinstance(dist, D.Independent):
            return _mode(dist.base_dist)
        raise ValueError(f"`output='distribution'`: {type(dist).__name__} has no mode for deterministic evaluation; "
                         "return a distribution with a mode or use deterministic=False") from None


def _sample(dist: Any) -> Any:
    """One sample of ``dist`` from the global generator (Gumbel-max for a Categorical, else ``rsample``)."""
    import torch
    import torch.distributions as D

    if isinstance(dist, D.Categorical):
        u = torch.rand(dist.logits.shape, dtype=dist.logits.dtype).clamp_(min=1e-12)
        return torch.argmax(dist.logits - torch.log(-torch.log(u)), dim=-1)
    if dist.has_rsample:
        return dist.rsample()
    raise ValueError(f"`deterministic=False` samples with rsample() or, for a Categorical, Gumbel-max; "
                     f"{type(dist).__name__} has neither: use deterministic=True")


def _stacked_actor(module: Any, names: list[str], output: str, obs_shape: tuple[int, ...]) -> tuple[Any, str]:
    """``(actor, reason)``: the module as a hand-stacked :class:`~landscape_gym.objectives.sb3_actor.BatchedActor`
    where that replicates it (a plain chain of ``Linear`` layers and parameter-free elementwise activations, every
    parameter in the vector, flat observations, actions or Q-values out), else ``(None, why not)``."""
    import torch.nn as nn

    from landscape_gym.objectives.sb3_actor import BatchedActor, _chain, _layers

    if output == "distribution":
        return None, "the module returns a distribution"
    if len(obs_shape) != 1:
        return None, f"the observations are not flat vectors (shape {obs_shape})"

    def odd(m: Any) -> Any:  # the first module that is not plain (a subclass may override forward: classes only)
        if type(m) is nn.Sequential:
            return next((o for o in map(odd, m) if o is not None), None)
        return None if type(m) is nn.Linear or not list(m.parameters()) else m

    bad = odd(module)
    if bad is not None:
        where = "" if bad is module else f" (it holds a {type(bad).__name__})"
        return None, f"{type(module).__name__} is not a chain of Linear layers and activations{where}"
    try:
        params, layers = _layers(_chain(module))
    except ValueError as e:
        return None, str(e)
    by_name = dict(module.named_parameters())
    if [id(p) for p in params] != [id(by_name[n]) for n in names]:
        return None, "the vector does not hold every parameter of the chain"
    return BatchedActor(params=params, names=list(names), shapes=[tuple(p.shape) for p in params], layers=layers,
                        latent_end=len(layers), squash=False, post="clip", noise=None,
                        algorithm=type(module).__name__), "a chain of Linear layers and activations"


def _detached_copy(module: Any) -> Any:
    """A deep copy of ``module``. ``copy.deepcopy`` refuses a module that keeps a tensor of its last forward pass
    with its autograd graph (skrl's policies keep their last distribution); pickling copies such a tensor's data
    without the graph, so that is the fallback."""
    try:
        return copy.deepcopy(module)
    except RuntimeError as deep_error:
        try:
            return pickle.loads(pickle.dumps(module))
        except Exception as pickle_error:
            raise ValueError(f"`module` cannot be copied for evaluation: deepcopy says {deep_error}; pickle says "
                             f"{pickle_error}") from None


def _structure_digest(module: Any) -> str:
    return hashlib.sha256(repr(module).encode()).hexdigest()[:16]


def _describe(transform: Any) -> Any:
    if transform is None:
        return None
    meta = getattr(transform, "metadata", None)
    if callable(meta):
        return meta()
    kind = type(transform)
    name = getattr(transform, "__qualname__", None) or kind.__qualname__
    return {"callable": f"{getattr(transform, '__module__', kind.__module__)}:{name}"}


class TorchPolicyObjective(EpisodeObjective):
    """Mean return of N episodes as a function of a torch policy's parameters (``sense="max"``).

    Args:
        module: a ``torch.nn.Module`` whose ``forward(obs)`` maps a float tensor of M observations
            ``(M, *observation_shape)`` to what ``output`` names.
        env: the evaluation env: anything :func:`~landscape_gym.envs.factory.as_env_factory` takes (an env id,
            made with ``env_kwargs``; a dotted path to a factory; an env spec; an
            :class:`~landscape_gym.envs.factory.EnvFactory`; a zero-argument callable returning a fresh env). It
            must repeat a rollout from the same reset seed (checked unless ``check_determinism=False``).
        output: one of :data:`OUTPUTS`: ``"action"``, ``"distribution"`` or ``"q_values"`` (no default: the
            module's contract is stated, then checked on a first forward pass).
        params: which parameters span the landscape: ``None`` (all of ``module.named_parameters()``) or a list of
            exact parameter names and module prefixes (``"actor"`` or ``"actor."`` selects ``actor.0.weight``,
            ``actor.0.bias``, ...; not ``actor_logstd``). The vector holds them in the module's order; every other
            parameter, and every buffer, keeps its value at the last snapshot.
        obs_transform: ``None`` or a callable applied to the float64 observations ``(M, *observation_shape)``
            before the forward pass (e.g. :class:`FrozenObsNormalization`); it must be picklable for the
            ``"processes"`` and ``"ray"`` backends.
        n_episodes: episodes per point (an int >= 1).
        max_steps: control steps per episode; default the env's ``max_episode_steps``.
        deterministic: evaluate the deterministic policy (mode, greedy action) or, for ``output="distribution"``,
            sample actions.
        seed: the reset seed of episode 0 (episode ``i`` uses ``seed + i``).
        noise_seed: the seed of the action noise of stochastic evaluation; default ``seed``.
        check_determinism: refuse an env whose two copies disagree on the same actions from the same seed.
        env_kwargs: ``gym.make`` arguments when ``env`` is an env id.
        center: the slice center; default the selected parameters' current values.
        engine: one of :data:`~landscape_gym.engines.ENGINES` (see
            :class:`~landscape_gym.objectives.policy.SB3PolicyObjective`).
        threads: physics threads of the ``"mujoco"`` engine.
        clip_actions: clip Box actions to the action space's bounds.
        batching: one of :data:`BATCHINGS`: ``"vmap"``, ``"stacked"`` (refused, with the reason, for a module it
            cannot replicate) or ``"auto"``; the path taken and why are ``batching_used`` and ``batching_reason``.

    Attributes ``names`` and ``shapes`` describe the tensors of the vector (``shapes`` is what filter
    normalization needs); ``effective_episodes``, ``exact`` and ``simulated_steps`` are those of
    :class:`~landscape_gym.objectives.policy.SB3PolicyObjective`.

    Example:
        >>> import torch
        >>> _ = torch.manual_seed(0)
        >>> actor = torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))
        >>> f = TorchPolicyObjective(actor, "Pendulum-v1", output="action", n_episodes=2, max_steps=20)
        >>> f(np.stack([f.center, f.center + 0.1])).shape, f.dim, f.names[0]
        ((2,), 41, '0.weight')
    """


    def __init__(
        self,
        module: Any,
        env: Any,
        *,
        output: str,
        params: Sequence[str] | str | None = None,
        obs_transform: Callable[[np.ndarray], np.ndarray] | None = None,
        n_episodes: int = 1,
        max_steps: int | None = None,
        deterministic: bool = True,
        seed: int = 0,
        noise_seed: int | None = None,
        check_determinism: bool = True,
        env_kwargs: dict[str, Any] | None = None,
        center: np.ndarray | None = None,
        engine: str = "auto",
        threads: int | None = None,
        clip_actions: bool = True,
        batching: str = "auto",
    ) -> None:
        import torch

        if not isinstance(module, torch.nn.Module):
            raise ValueError(f"`module` should be a torch.nn.Module. Received {type(module).__name__}")
        self.output = check_choice(output, "output", OUTPUTS)
        engine = check_choice(engine, "engine", ENGINES)
        threads = check_int(threads, "threads", low=1, optional=True)
        self.n_episodes = check_int(n_episodes, "n_episodes", low=1)
        self.seed = check_seed(seed)
        noise_seed = check_seed(noise_seed, "noise_seed", optional=True)
        max_steps = check_int(max_steps, "max_steps", low=1, optional=True)
        self.deterministic = check_bool(deterministic, "deterministic")
        check_determinism = check_bool(check_determinism, "check_determinism")
        self.clip_actions = check_bool(clip_actions, "clip_actions")
        self.batching = check_choice(batching, "batching", BATCHINGS)
        if obs_transform is not None:
            check_callable(obs_transform, "obs_transform", "None or a callable obs -> obs (a numpy array)")
        self.obs_transform = obs_transform
        if not self.deterministic and self.output != "distribution":
            raise ValueError(f"`deterministic=False` needs output='distribution' (a module returning "
                             f"{self.output!r} has no action noise); use deterministic=True")
        self._select_parameters(module, params)
        self._module: Any = module
        self.make_env = as_env_factory(env, check_mapping(env_kwargs, "env_kwargs"), name="env")
        probe = build_env(self.make_env, name="env", kwargs_name="env_kwargs")
        self._take_spaces(probe)
        self._freeze()
        self._check_output()
        self.max_steps = episode_limit(probe, max_steps, "env")
        self.noise_seed = self.seed if noise_seed is None else noise_seed
        self.env_id = probe.spec.id if probe.spec is not None else type(probe.unwrapped).__name__
        name = f"{type(module).__name__.lower()}-policy-{self.env_id}"
        first = [np.asarray(probe.reset(seed=self.seed + i)[0], dtype=np.float64)
                 for i in range(max(self.n_episodes, 2))]  # two at least: is the start fixed?
        self._check_forward(np.stack(first[:2]))
        if check_determinism:
            from landscape_gym.wrappers.determinism import require_determinism

            require_determinism(self.make_env, seed=self.seed, n_steps=min(self.max_steps, 50), name="env")
        self.engine_choice = EngineChoice(engine, self.make_env, threads=threads, probe=probe,
                                          subject="this env", owner=name)
        self.engine, self.engine_reason = self.engine_choice.name, self.engine_choice.reason
        probe.close()
        self.count_episodes(first)
        self.simulated_steps = 0
        self.last_eval_seconds = 0.0
        vec = self.parameters()
        super().__init__(dim=vec.size, center=vec if center is None else center, sense="max", name=name,
                         label="mean return")

    def _select_parameters(self, module: Any, params: Sequence[str] | str | None) -> None:
        """The parameters that span the landscape (``params``: all by default), with their shapes and dtypes."""
        named = list(module.named_parameters())
        if not named:
            raise ValueError("`module` should have parameters (it has none to span a landscape)")
        self.param_names = _selected(named, params)
        by_name = dict(named)
        self._shapes = [tuple(int(s) for s in by_name[n].shape) for n in self.param_names]
        self._dtypes = [by_name[n].dtype for n in self.param_names]
        if not all(d.is_floating_point for d in self._dtypes):
            raise ValueError("`params` should select floating-point parameters only")

    def _take_spaces(self, probe: gym.Env) -> None:
        """The env's spaces: a Box of observations (any shape), Box or Discrete actions."""
        observation_space, action_space = probe.observation_space, probe.action_space
        if not isinstance(observation_space, gym.spaces.Box):
            raise ValueError(f"`env` should have a Box observation space (any shape). It has {observation_space}")
        if not isinstance(action_space, gym.spaces.Box | gym.spaces.Discrete):
            raise ValueError(f"`env` should have a Box or Discrete action space. It has {action_space}")
        self.observation_space: gym.spaces.Box = observation_space
        self.action_space: gym.spaces.Box | gym.spaces.Discrete = action_space

    def _check_output(self) -> None:
        """The batching asked for is available, and Q-values come with discrete actions."""
        if self.batching == "stacked" and self._stacked is None:
            raise ValueError(f"`batching='stacked'` is not available for this module: {self.batching_reason}; "
                             f"allowed `batching`: {BATCHINGS}")
        if self.output == "q_values" and not isinstance(self.action_space, gym.spaces.Discrete):
            raise ValueError(f"`output='q_values'` needs a Discrete action space (the greedy argmax). The env's is "
                             f"{self.action_space}")

    # -- the module side -------------------------------------------------------------------------------
    def _freeze(self) -> None:
        """The evaluation copy: the live module as it is now, on the CPU, in eval mode, without gradients."""
        frozen = _detached_copy(self._module).cpu().eval()
        frozen.requires_grad_(False)
        self._eval_module = frozen
        self._stacked, why = None, "requested"
        if self.batching != "vmap":
            self._stacked, why = _stacked_actor(frozen, self.param_names, self.output, self.observation_space.shape)
        self.batching_used = "vmap" if self._stacked is None else "stacked"
        self.batching_reason = why  # why the path: "requested", what the stacked path needs, or what it replicates

    def __getstate__(self) -> dict[str, Any]:
        # A worker's copy: the frozen module copy, the transform and the env factory; not the live module.
        return {**self.__dict__, "_module": None, "_frozen": True}

    @property
    def names(self) -> list[str]:
        """Names of the parameters the vector concatenates (``module.named_parameters()`` names, in its order)."""
        return list(self.param_names)

    @property
    def shapes(self) -> list[tuple[int, ...]]:
        """Shapes of those tensors (for filter normalization)."""
        return list(self._shapes)

    @property
    def horizon_steps(self) -> int:
        """The most control steps one point can cost (``max_steps`` times the simulated episodes)."""
        return self.max_steps * self.effective_episodes

    def parameters(self) -> np.ndarray:
        """The selected parameters' current values as one flat float64 vector (a copy; C order, in vector order)."""
        source = self._eval_module if self._module is None else self._module
        by_name = dict(source.named_parameters())
        return np.concatenate([by_name[n].detach().cpu().double().numpy().ravel() for n in self.param_names])

    def snapshot(self) -> np.ndarray:
        """Set ``center`` to the module's current parameters and freeze a new copy of it (frozen parameters,
        buffers). Returns the center."""
        if getattr(self, "_frozen", False):
            raise RuntimeError("this is a pickled copy of the objective without the module; snapshot the original")
        self._freeze()
        self.center = self.parameters()
        return self.center.copy()

    def snapshot_state(self) -> dict[str, Any]:
        """:meth:`snapshot` as plain data: ``{"center", "state"}``, the center and numpy copies of the frozen
        module's ``state_dict()`` (what a pickled copy needs, :meth:`apply_snapshot_state`)."""
        center = self.snapshot()
        state = {k: v.detach().cpu().numpy().copy() for k, v in self._eval_module.state_dict().items()}
        return {"center": center, "state": state}

    def apply_snapshot_state(self, state: dict[str, Any]) -> None:
        """Evaluate around a snapshot of :meth:`snapshot_state` from now on (a pickled copy only)."""
        if not getattr(self, "_frozen", False):
            raise RuntimeError("apply_snapshot_state is for a pickled copy; the original reads its module (snapshot)")
        import torch

        center = np.asarray(state["center"], dtype=np.float64)
        if center.shape != (self.dim,):
            raise ValueError(f"the snapshot's `center` should have shape ({self.dim},). Received {center.shape}")
        self._eval_module.load_state_dict({k: torch.from_numpy(np.array(v)) for k, v in state["state"].items()})
        self.center = center.copy()

    # -- the batched forward pass ----------------------------------------------------------------------
    def _unflatten(self, X: np.ndarray) -> dict[str, Any]:
        """K flat vectors ``(K, dim)`` as ``{name: (K, *shape)}`` tensors in each parameter's dtype."""
        import torch

        k, out, offset = X.shape[0], {}, 0
        for name, shape, dtype in zip(self.param_names, self._shapes, self._dtypes, strict=True):
            n = int(np.prod(shape)) if shape else 1
            out[name] = torch.from_numpy(np.ascontiguousarray(X[:, offset:offset + n])).to(dtype).reshape(k, *shape)
            offset += n
        return out

    def _obs_tensor(self, obs: np.ndarray, k: int) -> Any:
        """Rows of flat float64 observations as a ``(K, M, *observation_shape)`` tensor in the module's dtype."""
        import torch

        obs = obs.reshape(-1, *self.observation_space.shape)
        if self.obs_transform is not None:
            obs = np.asarray(self.obs_transform(obs), dtype=np.float64)
        return torch.from_numpy(np.ascontiguousarray(obs)).to(self._dtypes[0]).reshape(
            k, -1, *self.observation_space.shape)

    def _raw(self, weights: dict[str, Any], obs: Any, sample: bool) -> Any:
        """The per-point action tensors ``(K, M, ...)`` (for ``"q_values"``: the values) of one vmapped call."""
        from torch.func import functional_call, vmap

        if self._stacked is not None:
            return self._stacked.forward([weights[n] for n in self.param_names], obs)[1]
        module, output = self._eval_module, self.output

        def one(w: dict[str, Any], o: Any) -> Any:
            out = functional_call(module, w, (o,))
            if output == "distribution":
                return _sample(out) if sample else _mode(out)
            return out

        return vmap(one, randomness="same" if sample else "error")(weights, obs)

    def _to_actions(self, raw: Any) -> np.ndarray:
        """``(K, M, ...)`` outputs as the rows of actions an engine steps with."""
        import torch

        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            if self.output == "action":  # the module's own actions
                return raw.reshape(-1).numpy().astype(np.int64)
            if self.output == "q_values":
                raw = torch.argmax(raw, dim=-1)
            return raw.reshape(-1).numpy().astype(np.int64) + int(space.start)  # an index of the n actions
        acts = raw.reshape(-1, int(np.prod(space.shape))).double().numpy()
        return np.clip(acts, space.low.ravel(), space.high.ravel()) if self.clip_actions else acts

    def _check_forward(self, obs: np.ndarray) -> None:
        """The module's own forward pass on two observations, and one vmapped pass: outputs of the right kind."""
        import torch

        space = self.action_space
        discrete = isinstance(space, gym.spaces.Discrete)
        m = obs.shape[0]
        with torch_threads(1), torch.no_grad():
            out = self._eval_module(self._obs_tensor(obs, 1)[0])
            if self.output == "distribution":
                if not isinstance(out, torch.distributions.Distribution):
                    raise ValueError(f"`module` should return a torch.distributions.Distribution for "
                                     f"output='distribution'. It returned {type(out).__name__}; allowed `output`: "
                                     f"{OUTPUTS}")
                out = _mode(out) if self.deterministic else _sample(out)
            elif not isinstance(out, torch.Tensor):
                raise ValueError(f"`module` should return a tensor for output={self.output!r}. It returned "
                                 f"{type(out).__name__}; allowed `output`: {OUTPUTS}")
            want: tuple[int, ...]
            if isinstance(space, gym.spaces.Discrete):  # output="q_values" has a Discrete space (checked at init)
                want = (m, int(space.n)) if self.output == "q_values" else (m,)
            else:
                want = (m, *space.shape)
            if tuple(out.shape) != want and not (not discrete and tuple(out.shape) == (m, int(np.prod(want[1:])))):
                what = {"q_values": "Q-values", "action": "actions"}.get(self.output, "action samples")
                raise ValueError(f"`module` should return {what} of shape {want} for {m} observations of the env "
                                 f"(action space {space}, output={self.output!r}). It returned shape "
                                 f"{tuple(out.shape)}")
            if discrete and self.output != "q_values" and out.dtype.is_floating_point:
                raise ValueError(f"`module` should return integer actions for the Discrete action space {space} "
                                 f"(output={self.output!r}); return Q-values with output='q_values' or a "
                                 "Categorical with output='distribution'")
            try:
                with torch.random.fork_rng(devices=[]):
                    self._raw(self._unflatten(self.parameters()[None]), self._obs_tensor(obs, 1),
                              not self.deterministic)
            except RuntimeError as e:
                raise ValueError(f"`module` cannot be batched over parameter vectors with torch.func.vmap ({e}); "
                                 "its forward should be plain tensor code: no in-place updates of its buffers, no "
                                 "data-dependent Python control flow or .item(), no random ops unless "
                                 "deterministic=False") from e

    def predict(self, X: Any, obs: Any) -> np.ndarray:
        """Deterministic actions of K parameter vectors on observations ``obs`` (M, *observation_shape): shape
        ``(K, M, *action_shape)`` (``(K, M)`` for a Discrete space), the computation the rollouts use."""
        import torch

        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, *self.observation_space.shape)
        k, m = X.shape[0], obs.shape[0]
        with torch_threads(1), torch.no_grad():
            raw = self._raw(self._unflatten(X), self._obs_tensor(np.tile(obs.reshape(m, -1), (k, 1)), k),
                            sample=False)
            acts = self._to_actions(raw)
        return acts.reshape(k, m, *(self.action_space.shape or ()))  # () for a Discrete space

    # -- the objective ---------------------------------------------------------------------------------
    def rollout_engine(self) -> RolloutEngine:
        """The engine the episodes run on (built on first use; see ``engine`` and ``engine_reason``)."""
        return self.engine_choice.get()

    def _rollouts(self, X: np.ndarray) -> RolloutResult:
        """The K·N episodes of a batch, point-major (counted in ``simulated_steps`` and ``last_eval_seconds``)."""
        import torch

        t0 = time.perf_counter()
        k = X.shape[0]
        sample = not self.deterministic
        with torch_threads(1), torch.no_grad(), torch.random.fork_rng(devices=[]):
            torch.default_generator.manual_seed(self.noise_seed)  # the CPU generator only, which fork_rng restores
            weights = self._unflatten(X)

            def act(obs: np.ndarray, t: int) -> np.ndarray:
                return self._to_actions(self._raw(weights, self._obs_tensor(obs, k), sample))

            return self.run_episodes(act, k, t0)

    def metadata(self) -> dict[str, Any]:
        """The evaluation settings, env, module structure and digests of what is frozen (see the module doc)."""
        selected = set(self.param_names)
        state = self._eval_module.state_dict(keep_vars=True)
        frozen = [state[k].detach() for k in sorted(state) if k not in selected]
        return {
            **super().metadata(),
            "kind": "torch-policy",
            "module": f"{type(self._eval_module).__module__}:{type(self._eval_module).__qualname__}",
            "structure_sha256": _structure_digest(self._eval_module),
            "output": self.output,
            "clip_actions": self.clip_actions,
            "batching": self.batching_used,
            "obs_transform": _describe(self.obs_transform),
            "frozen_sha256": digest(*[t.cpu().double().numpy() for t in frozen if t.is_floating_point()],
                                    *[t.cpu().numpy().astype(np.float64) for t in frozen
                                      if not t.is_floating_point()]),
        }

    def close(self) -> None:
        """Close the evaluation env copies and the physics threads."""
        self.engine_choice.close()
