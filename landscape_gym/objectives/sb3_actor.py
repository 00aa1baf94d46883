"""The actor of a Stable-Baselines3 policy as plain data, and K stacked copies of it in one batched forward pass.

Holds:

- :data:`SUPPORTED_ALGORITHMS`: the algorithms whose actor this module reads.
- :class:`BatchedActor`: the pieces of an SB3 actor that its batched forward pass needs (its parameters in vector
  order, the layer chain, the action head), read from the model by :func:`inspect_actor`. Given K flat parameter
  vectors it stacks their weights into ``(K, out, in)`` tensors (:meth:`BatchedActor.unflatten`) and computes
  the actions of all K actors with one ``torch.baddbmm`` per layer (:meth:`BatchedActor.actions`); the parameters
  are never loaded into the model. :meth:`BatchedActor.frozen` is a picklable copy independent of the model.
- :func:`actor_parameters`: the actor's current parameters as one flat float64 vector, with the names and
  shapes of the tensors it concatenates (``shapes`` is what filter normalization needs:
  ``random_plane(center, normalization="filter", shapes=objective.shapes)``).
- :func:`policy_of`, :func:`same_space`: the policy of an algorithm, and whether an eval env serves its spaces.
- :func:`digest`: a short SHA-256 of arrays' bytes (how metadata describes frozen tensors).

Which parameters make up the actor (the algorithms this supports):

- ``ActorCriticPolicy`` (PPO, A2C): ``mlp_extractor.policy_net`` and ``action_net``. The state-independent
  ``log_std`` of a Gaussian policy is not part of the vector; stochastic evaluation uses its value at the
  last snapshot of the objective.
- ``policy.actor`` of SAC (and TQC): ``latent_pi`` and ``mu``; the ``log_std`` head is held at its snapshot
  value and used only by stochastic evaluation.
- ``policy.actor`` of TD3 and DDPG: ``mu`` (deterministic only).

Actions follow ``model.predict``: the mean action (deterministic) or a sample, ``tanh`` where the action
distribution squashes (SAC, gSDE with ``squash_output``), then unscaled to the action bounds when the policy
squashes its output, else clipped to them; the argmax of the logits for ``Discrete`` action spaces. Results
equal ``model.predict`` up to float32 rounding (bitwise for most layer sizes; the BLAS kernel of a batched
product can differ from the single one in the last bit).

The generic torch path (what the hand-stacked forward pass cannot replicate):

- :func:`stacked_refusal`: why a policy's actor is not a chain the stacked pass replicates (image or ``Dict``
  observations, a features extractor other than ``FlattenExtractor``, a layer that is not ``Linear`` or a
  parameter-free activation, DQN's Q-network), or None where it is.
- :func:`torch_actor`: such a policy as a :class:`TorchActor`, an ``SB3PolicyModule`` (a ``torch.nn.Module`` holding
  the policy's own submodules, named as in ``policy.named_parameters()``) with what
  :class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective` needs to evaluate it: which parameters span
  the landscape (the features extractor, the actor's latent net and action head; DQN's ``q_net``, never its
  ``q_net_target``) and what the forward pass returns. The module's forward is ``model.predict``'s: the eval env's
  observations (channels-last images transposed to the policy's channels-first layout as ``VecTransposeImage`` and
  ``maybe_transpose`` do; a ``Dict`` observation flattened by ``FlattenObservation`` split back into its entries),
  ``preprocess_obs`` (uint8 images scaled to [0, 1] where ``normalize_images``), the features extractor, the latent
  net and the head; then the Gaussian or categorical distribution of an ``ActorCriticPolicy`` (its mode is the
  deterministic action), gSDE's and the off-policy actors' deterministic action (``tanh`` where the distribution
  squashes, unscaled to the action bounds where the policy squashes its output), or DQN's Q-values (the action is
  their argmax).
- :func:`observation_layout`, :func:`check_not_recurrent`: how the eval env's observations map to the policy's, and
  the refusal of recurrent policies (their action depends on a hidden state carried across steps).

SB3 and torch are imported inside the functions that need them, so importing this module stays light (the
``SB3PolicyModule`` class is made on first use, see :func:`policy_module_class`).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["SUPPORTED_ALGORITHMS", "BatchedActor", "TorchActor", "actor_parameters", "check_not_recurrent", "digest",
           "inspect_actor", "observation_layout", "policy_module_class", "policy_of", "same_space", "stacked_refusal",
           "torch_actor"]

SUPPORTED_ALGORITHMS: tuple[str, ...] = ("PPO", "A2C", "SAC", "TD3", "DDPG", "TQC")
"""Algorithms whose actor this module reads (any ``ActorCriticPolicy`` or a policy with an MLP ``actor``); DQN's
Q-network and policies beyond MLPs go through the generic torch path (:func:`torch_actor`)."""

# Parameter-free elementwise modules that can be applied to a (K, M, n) tensor as they are.
_ELEMENTWISE = (
    "Tanh", "ReLU", "ReLU6", "LeakyReLU", "ELU", "SELU", "CELU", "GELU", "SiLU", "Mish", "Sigmoid", "Softplus",
    "Softsign", "Hardtanh", "Hardswish", "Hardsigmoid", "Tanhshrink", "Identity",
)
_LOG_STD_MIN, _LOG_STD_MAX = -20.0, 2.0  # SAC's clamp of its log_std head (stable_baselines3.sac.policies)


def _flatten(params: Sequence[Any]) -> np.ndarray:
    return np.concatenate([p.detach().cpu().double().numpy().ravel() for p in params])


@dataclass
class BatchedActor:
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

    def frozen(self) -> BatchedActor:
        """A copy holding detached clones of the tensors (picklable, independent of the model)."""
        return dataclasses.replace(
            self,
            params=[p.detach().cpu().clone() for p in self.params],
            layers=[tuple(layer) for layer in self.layers],
            log_std=None if self.log_std is None else self.log_std.detach().cpu().clone(),
            log_std_head=None if self.log_std_head is None else copy.deepcopy(self.log_std_head).cpu(),
        )

    def parameters(self) -> np.ndarray:
        """The current parameters as one flat float64 vector (a copy)."""
        return _flatten(self.params)

    def noise_tensors(self) -> list[np.ndarray]:
        """Copies of the noise-scale parameters stochastic evaluation reads (``log_std``, or SAC's head)."""
        if self.log_std is not None:
            return [self.log_std.detach().cpu().double().numpy().copy()]
        head = self.log_std_head
        return [] if head is None else [t.detach().cpu().double().numpy().copy() for t in head.parameters()]

    def unflatten(self, X: np.ndarray) -> list[Any]:
        """K flat vectors ``(K, dim)`` as float32 tensors ``(K, *shape)``, one per parameter tensor."""
        import torch

        k = X.shape[0]
        out, offset = [], 0
        for shape in self.shapes:
            n = int(np.prod(shape)) if shape else 1
            out.append(torch.from_numpy(np.ascontiguousarray(X[:, offset:offset + n], dtype=np.float32))
                       .reshape(k, *shape))
            offset += n
        return out

    def forward(self, weights: list[Any], obs: Any) -> tuple[Any, Any]:
        """Latent and output of K stacked actors; ``obs`` is a float32 tensor (K, M, obs_dim)."""
        import torch

        h, latent = obs, obs
        for i, layer in enumerate(self.layers):
            if i == self.latent_end:
                latent = h
            if layer[0] == "linear":
                w = weights[layer[1]].transpose(1, 2)
                h = torch.bmm(h, w) if layer[2] is None else torch.baddbmm(weights[layer[2]].unsqueeze(1), h, w)
            else:
                h = layer[1](h)
        if self.latent_end >= len(self.layers):
            latent = h
        return latent, h

    def actions(self, weights: list[Any], obs: np.ndarray, k: int, noise: np.ndarray | None,
                space: gym.Space) -> np.ndarray:
        """Actions of K actors for their M = rows/K preprocessed float32 observations each (rows actor-major).

        ``noise`` (one row per observation) makes the actions samples: Gaussian noise scaled by the actor's
        standard deviation, or Gumbel noise added to the logits of a ``Discrete`` space.
        """
        import torch

        x = torch.from_numpy(obs).reshape(k, -1, obs.shape[-1])
        latent, out = self.forward(weights, x)
        out = out.reshape(-1, out.shape[-1])
        if self.post == "argmax":
            probs = torch.softmax(out, dim=1)
            if noise is not None:  # Gumbel-max sampling with the shared noise
                return torch.argmax(out + torch.from_numpy(noise.astype(np.float32)), dim=1).numpy()
            return torch.argmax(probs, dim=1).numpy()
        if noise is not None:
            eps = torch.from_numpy(noise.astype(np.float32))
            if self.noise == "gaussian":
                out = out + torch.exp(self.log_std.detach().cpu().float()) * eps
            elif self.noise == "squashed":
                head = self.log_std_head
                log_std = torch.nn.functional.linear(latent.reshape(-1, latent.shape[-1]),
                                                     head.weight.detach().cpu().float(),
                                                     head.bias.detach().cpu().float())
                out = out + torch.exp(torch.clamp(log_std, _LOG_STD_MIN, _LOG_STD_MAX)) * eps
        if self.squash:
            out = torch.tanh(out)
        actions = out.numpy()
        if not isinstance(space, gym.spaces.Box):  # only "argmax" (above) reads a Discrete space
            raise ValueError(f"`space` should be a gymnasium Box for post={self.post!r}. Received {space!r}")
        if self.post == "unscale":
            return space.low + (0.5 * (actions + 1.0) * (space.high - space.low))
        return np.clip(actions, space.low, space.high)


def digest(*arrays: Any) -> str:
    """SHA-256 (first 16 hex digits) of the float64 bytes of ``arrays``: what a fingerprint keeps of tensors."""
    h = hashlib.sha256()
    for arr in arrays:
        h.update(np.ascontiguousarray(np.asarray(arr, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


def policy_of(model: Any) -> Any:
    """The policy of an SB3 algorithm (or the policy itself)."""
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


def _actor_modules(policy: Any, algorithm: str) -> tuple[list[Any], list[Any], Any, Any]:
    """The latent chain, the head chain, the action distribution and SAC's log_std head of a policy's actor."""
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    supported = ", ".join(SUPPORTED_ALGORITHMS)
    features: Any
    modules: tuple[list[Any], list[Any], Any, Any]  # hidden layers, head, action distribution, log-std head
    check_not_recurrent(policy)
    if isinstance(policy, ActorCriticPolicy):
        features = policy.pi_features_extractor
        modules = (_chain(policy.mlp_extractor.policy_net), _chain(policy.action_net), policy.action_dist, None)
    else:
        actor = getattr(policy, "actor", None)
        if actor is None or not isinstance(actor, nn.Module):
            raise ValueError(
                f"{algorithm}'s policy ({type(policy).__name__}) has no actor: a landscape of policy parameters needs "
                f"an actor network mapping observations to actions (supported algorithms: {supported}; DQN's Q-network "
                "goes through SB3PolicyObjective's generic torch path)"
            )
        features = actor.features_extractor
        if hasattr(actor, "latent_pi"):  # SAC / TQC actor
            log_std_head = actor.log_std if isinstance(actor.log_std, nn.Linear) else None
            modules = (_chain(actor.latent_pi), _chain(actor.mu), actor.action_dist, log_std_head)
        elif hasattr(actor, "mu"):  # TD3 / DDPG actor: mu ends in Tanh
            modules = ([], _chain(actor.mu), None, None)
        else:
            raise ValueError(f"{type(actor).__name__} is not an actor this objective knows (supported: {supported})")
    if not isinstance(features, FlattenExtractor):
        raise ValueError(
            "the actor's features extractor should be a FlattenExtractor (an MLP policy). "
            f"It is {type(features).__name__}"
        )
    return modules


def _layers(modules: list[Any]) -> tuple[list[Any], list[tuple[Any, ...]]]:
    """The parameters (in vector order) and the layer list of a chain of Linear and elementwise modules."""
    import torch.nn as nn

    params: list[Any] = []
    layers: list[tuple[Any, ...]] = []
    for m in modules:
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
    return params, layers


def _action_head(policy: Any, dist: Any) -> tuple[str | None, bool, Any, str]:
    """``(noise, squash, log_std, post)``: how the actor's output becomes an action (see the module docstring)."""
    from stable_baselines3.common import distributions as D

    space = policy.action_space
    if isinstance(space, gym.spaces.Box):
        if dist is None:
            noise, squash, log_std = None, False, None
        elif isinstance(dist, D.SquashedDiagGaussianDistribution):
            noise, squash, log_std = "squashed", True, None
        elif isinstance(dist, D.DiagGaussianDistribution):
            noise, squash, log_std = "gaussian", False, policy.log_std
        elif isinstance(dist, D.StateDependentNoiseDistribution):
            noise, squash, log_std = None, dist.bijector is not None, None  # gSDE: deterministic evaluation only
        else:
            raise ValueError(f"the actor's action distribution {type(dist).__name__} is not supported for a Box space")
        return noise, squash, log_std, "unscale" if policy.squash_output else "clip"
    if isinstance(space, gym.spaces.Discrete):
        if not isinstance(dist, D.CategoricalDistribution):
            raise ValueError(f"the actor's action distribution {type(dist).__name__} is not supported")
        return "categorical", False, None, "argmax"
    raise ValueError(
        f"the policy objective supports Box and Discrete action spaces. The model's action space is {space}"
    )


def inspect_actor(model: Any) -> BatchedActor:
    """Find the actor's module chain and action head, refusing what the batched forward cannot replicate."""
    from stable_baselines3.common.preprocessing import is_image_space

    policy = policy_of(model)
    algorithm = _algorithm_name(model)
    if not isinstance(policy.observation_space, gym.spaces.Box) or is_image_space(policy.observation_space):
        raise ValueError(
            "the policy objective supports flat Box observations (no images, dicts or discrete observations). "
            f"The model's observation space is {policy.observation_space}"
        )
    latent, head, dist, log_std_head = _actor_modules(policy, algorithm)
    params, layers = _layers(latent + head)
    noise, squash, log_std, post = _action_head(policy, dist)
    named = {id(p): n for n, p in policy.named_parameters()}
    return BatchedActor(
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
    actor = inspect_actor(model)
    return actor.parameters(), list(actor.names), list(actor.shapes)


def same_space(a: gym.Space, b: gym.Space) -> bool:
    """Whether two action spaces are the same (type, shape and bounds; ``n`` and ``start`` for ``Discrete``)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, gym.spaces.Box) and isinstance(b, gym.spaces.Box):
        return a.shape == b.shape and np.array_equal(a.low, b.low) and np.array_equal(a.high, b.high)
    if isinstance(a, gym.spaces.Discrete) and isinstance(b, gym.spaces.Discrete):
        return int(a.n) == int(b.n) and int(a.start) == int(b.start)
    return a == b


# -- the generic torch path ---------------------------------------------------------------------------------------
def check_not_recurrent(policy: Any) -> None:
    """Refuse a recurrent policy (sb3_contrib's ``RecurrentPPO``: an ``lstm_actor``, or a ``Recurrent...`` class)."""
    if any(hasattr(policy, a) for a in ("lstm_actor", "lstm")) or type(policy).__name__.startswith("Recurrent"):
        raise ValueError(
            f"recurrent policies are not supported ({type(policy).__name__}): a recurrent policy's action depends on "
            "a hidden state it carries from step to step (RecurrentPPO's LSTM state), which this objective does not "
            "carry, so a parameter vector alone does not give its actions; slice a feed-forward policy (MlpPolicy, "
            "CnnPolicy, MultiInputPolicy, any features extractor)"
        )


def stacked_refusal(policy: Any) -> str | None:
    """Why the hand-stacked forward pass cannot replicate ``policy``'s actor, in words; None where it can.

    A reason means the policy goes through the generic torch path (:func:`torch_actor`): image or ``Dict``
    observations, a features extractor other than ``FlattenExtractor``, a layer the stacked pass does not replicate,
    DQN's Q-network. None also for what neither path reads (no actor at all, an unknown actor), which
    :func:`inspect_actor` then refuses with its own message.
    """
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.preprocessing import is_image_space
    from stable_baselines3.common.torch_layers import FlattenExtractor

    space = policy.observation_space
    features: Any
    if isinstance(space, gym.spaces.Dict):
        return "its observations are a Dict"
    if isinstance(space, gym.spaces.Box) and is_image_space(space):
        return "its observations are images"
    if isinstance(policy, ActorCriticPolicy):
        features = policy.pi_features_extractor
        latent = getattr(policy.mlp_extractor, "policy_net", None)
        if not isinstance(latent, nn.Module):
            return f"its mlp_extractor ({type(policy.mlp_extractor).__name__}) has no policy_net"
        chain = [latent, policy.action_net]
    elif isinstance(getattr(policy, "actor", None), nn.Module):
        actor = policy.actor
        if not hasattr(actor, "mu"):
            return None  # not an actor either path knows: inspect_actor says so
        features = getattr(actor, "features_extractor", None)
        chain = [m for m in (getattr(actor, "latent_pi", None), actor.mu) if m is not None]
    elif isinstance(getattr(policy, "q_net", None), nn.Module):
        return "it is a Q-network (DQN): its policy is the argmax of its q_net"
    else:
        return None
    if not isinstance(features, FlattenExtractor):
        return f"its features extractor is a {type(features).__name__}, not a FlattenExtractor"
    try:
        _layers([m for c in chain for m in _chain(c)])
    except ValueError as err:
        return str(err)
    return None


def _transposed(env_space: Any, space: Any) -> bool | None:
    """False: the env's observations have the policy's shape; True: channels-last images of a policy that reads them
    channels-first (``VecTransposeImage``, ``maybe_transpose``); None: neither."""
    from stable_baselines3.common.preprocessing import is_image_space

    shape = getattr(env_space, "shape", None)
    if shape is not None and tuple(shape) == tuple(space.shape):
        return False
    if is_image_space(space) and shape is not None and len(shape) == 3 and (shape[2], *shape[:2]) == space.shape:
        return True
    return None


def observation_layout(env_space: gym.Space, policy_space: gym.Space
                       ) -> tuple[tuple[tuple[str, tuple[int, ...], bool], ...] | None, bool]:
    """``(keys, transpose)``: how the eval env's observations become the policy's.

    A ``Box``: ``keys`` is None and ``transpose`` whether channels-last images go to a channels-first policy. A
    ``Dict`` (of ``Box`` entries): ``keys`` lists ``(key, shape in the env, transpose)`` in the env's order, the order
    ``gymnasium.wrappers.FlattenObservation`` concatenates them in. ``ValueError`` naming ``eval_env`` where the env's
    observations are not the policy's.
    """
    mismatch = ValueError(f"`eval_env` has the observation space {env_space}, not the model's ({policy_space})")
    if isinstance(policy_space, gym.spaces.Dict):
        if not isinstance(env_space, gym.spaces.Dict) or set(env_space.spaces) != set(policy_space.spaces):
            raise mismatch
        keys: list[tuple[str, tuple[int, ...], bool]] = []
        for key, sub in env_space.spaces.items():
            if not (isinstance(sub, gym.spaces.Box) and isinstance(policy_space[key], gym.spaces.Box)):
                raise ValueError(f"the policy objective supports Dict observations of Box entries; entry {key!r} is "
                                 f"{policy_space[key]}")
            transpose = _transposed(sub, policy_space[key])
            if transpose is None:
                raise mismatch
            keys.append((str(key), tuple(int(n) for n in sub.shape), transpose))
        return tuple(keys), False
    transpose = _transposed(env_space, policy_space)
    if transpose is None or isinstance(env_space, gym.spaces.Dict):
        raise mismatch
    return None, transpose


def policy_module_class() -> type:  # noqa: C901  (the methods of the class it defines count in its complexity)
    """``SB3PolicyModule``, made on first use (torch is not imported before): an SB3 policy's action computation as a
    ``torch.nn.Module`` (see the module docstring). Pickles by reference (``landscape_gym.objectives.sb3_actor.
    SB3PolicyModule``, which this module's ``__getattr__`` makes in a fresh process)."""
    made: type | None = globals().get("SB3PolicyModule")
    if made is not None:
        return made
    import math

    import torch
    from stable_baselines3.common.preprocessing import preprocess_obs
    from torch import nn

    class SB3PolicyModule(nn.Module):
        """An SB3 policy's action computation: the eval env's observations in; a distribution, an action or
        Q-values out (``out``: ``"gaussian"``, ``"categorical"``, ``"action"`` or ``"q_values"``).

        ``modules`` are the policy's own submodules under their names in ``policy.named_parameters()``; ``chain``
        the dotted names applied in turn to the preprocessed observations (the features extractor first);
        ``forward_actor`` names one called through its ``forward_actor`` (a custom ``mlp_extractor``).
        """

        def __init__(self, modules: dict[str, Any], chain: Sequence[str], *, observation_space: gym.Space,
                     normalize_images: bool, keys: Any, transpose: bool, out: str, log_std: Any = None,
                     squash: bool = False, bounds: tuple[np.ndarray, np.ndarray] | None = None,
                     forward_actor: str | None = None) -> None:
            super().__init__()
            for name, module in modules.items():
                self.add_module(name, module)
            if log_std is not None:
                self.log_std = log_std  # the Gaussian's state-independent log std (a Parameter of the policy)
            self.chain = list(chain)
            self.observation_space = observation_space
            self.normalize_images = bool(normalize_images)
            self.keys = keys
            self.transpose = bool(transpose)
            self.out = out
            self.squash = bool(squash)
            self.forward_actor = forward_actor
            self.unscale = bounds is not None
            if bounds is not None:  # model.predict's unscale_action, in the action space's dtype
                self.register_buffer("low", torch.as_tensor(np.array(bounds[0])), persistent=False)
                self.register_buffer("high", torch.as_tensor(np.array(bounds[1])), persistent=False)

        def observations(self, obs: Any) -> Any:
            """The eval env's observations ``(M, *shape)`` (a Dict flattened) as the policy reads them."""
            if self.keys is None:
                return obs.permute(0, 3, 1, 2) if self.transpose else obs
            out, start = {}, 0
            for key, shape, transpose in self.keys:
                n = math.prod(shape)
                part = obs[:, start:start + n].reshape(-1, *shape)
                out[key] = part.permute(0, 3, 1, 2) if transpose else part
                start += n
            return out

        def forward(self, obs: Any) -> Any:
            h: Any = preprocess_obs(self.observations(obs), self.observation_space,
                                    normalize_images=self.normalize_images)
            for name in self.chain:
                module = self.get_submodule(name)
                h = getattr(module, "forward_actor")(h) if name == self.forward_actor else module(h)  # noqa: B009
            if self.out == "q_values":
                return h
            if self.out == "gaussian":  # DiagGaussianDistribution.proba_distribution
                log_std: Any = getattr(self, "log_std")  # noqa: B009  (a Tensor, which nn.Module's typing hides)
                return torch.distributions.Normal(h, torch.ones_like(h) * log_std.exp())
            if self.out == "categorical":  # CategoricalDistribution: its mode is the argmax of the probabilities
                return torch.distributions.Categorical(logits=h)
            if self.squash:
                h = torch.tanh(h)
            if self.unscale:
                low, high = self.get_buffer("low"), self.get_buffer("high")
                h = low + (0.5 * (h + 1.0) * (high - low))
            return h

    SB3PolicyModule.__module__ = __name__
    SB3PolicyModule.__qualname__ = "SB3PolicyModule"
    globals()["SB3PolicyModule"] = SB3PolicyModule
    return SB3PolicyModule


def __getattr__(name: str) -> Any:  # the class pickles by reference: a fresh process makes it here
    if name == "SB3PolicyModule":
        return policy_module_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass
class TorchActor:
    """An SB3 policy on the generic torch path: the module and how
    :class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective` evaluates it."""

    module: Any  # an SB3PolicyModule holding live references to the policy's submodules
    output: str  # TorchPolicyObjective's output=: "distribution", "action" or "q_values"
    params: list[str]  # the names and prefixes that span the landscape
    clip_actions: bool  # clip Box actions to the bounds (model.predict: unless the policy squashes its output)
    noise: str | None  # "gaussian" or "categorical" (stochastic evaluation samples it), None: deterministic only
    kind: str  # "actor-critic", "actor" or "q-network"
    flatten: bool  # the eval env's Dict observations go through gymnasium's FlattenObservation


def torch_actor(model: Any, env_space: gym.Space) -> TorchActor:
    """The policy of ``model`` as a :class:`TorchActor` for an eval env with observations ``env_space``.

    ``ActorCriticPolicy`` (PPO, A2C): the features extractor the actor reads, ``mlp_extractor.policy_net`` and
    ``action_net``; a Gaussian's ``log_std`` stays out of the vector (frozen at the last snapshot, as on the stacked
    path). An off-policy ``actor`` (SAC, TD3, DDPG, TQC): its features extractor, ``latent_pi`` and ``mu``;
    deterministic only. DQN: all of ``q_net`` (features extractor and MLP), never ``q_net_target``; its greedy action.
    """
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import MlpExtractor

    policy = policy_of(model)
    check_not_recurrent(policy)
    keys, transpose = observation_layout(env_space, policy.observation_space)
    space = policy.action_space
    modules: dict[str, Any]
    forward_actor: str | None = None
    if isinstance(policy, ActorCriticPolicy):
        kind = "actor-critic"
        noise, squash, log_std, post = _action_head(policy, policy.action_dist)
        extractor = policy.mlp_extractor
        if type(extractor) is MlpExtractor:  # its forward_actor is policy_net: the critic's layers stay out
            modules = {"features_extractor": policy.pi_features_extractor,
                       "mlp_extractor": nn.ModuleDict({"policy_net": extractor.policy_net}),
                       "action_net": policy.action_net}
            chain = ["features_extractor", "mlp_extractor.policy_net", "action_net"]
        else:  # a custom extractor: its own forward_actor
            modules = {"features_extractor": policy.pi_features_extractor, "mlp_extractor": extractor,
                       "action_net": policy.action_net}
            chain, forward_actor = ["features_extractor", "mlp_extractor", "action_net"], "mlp_extractor"
        params = ["features_extractor", "mlp_extractor.policy_net" if isinstance(
            getattr(extractor, "policy_net", None), nn.Module) else "mlp_extractor", "action_net"]
        out = {"gaussian": "gaussian", "categorical": "categorical"}.get(str(noise), "action")
    elif isinstance(getattr(policy, "actor", None), nn.Module) and hasattr(policy.actor, "mu"):
        kind, actor = "actor", policy.actor
        noise, squash, log_std, post = _action_head(policy, getattr(actor, "action_dist", None))
        noise, out = None, "action"  # the deterministic action only
        parts = {"features_extractor": actor.features_extractor, "mu": actor.mu}
        if hasattr(actor, "latent_pi"):
            parts = {"features_extractor": actor.features_extractor, "latent_pi": actor.latent_pi, "mu": actor.mu}
        modules = {"actor": nn.ModuleDict(parts)}
        chain = params = [f"actor.{name}" for name in parts]
    elif isinstance(getattr(policy, "q_net", None), nn.Module) and isinstance(space, gym.spaces.Discrete):
        kind, q_net = "q-network", policy.q_net
        noise, squash, log_std, post, out = None, False, None, "argmax", "q_values"
        modules = {"q_net": nn.ModuleDict({"features_extractor": q_net.features_extractor, "q_net": q_net.q_net})}
        chain = params = ["q_net.features_extractor", "q_net.q_net"]
    else:
        inspect_actor(model)  # raises its message for a policy without an actor
        raise ValueError(f"{type(policy).__name__} is not a policy the generic torch path reads")
    if not isinstance(space, gym.spaces.Box | gym.spaces.Discrete):
        raise ValueError(f"the policy objective supports Box and Discrete action spaces. The model's action space "
                         f"is {space}")
    bounds = (space.low, space.high) if isinstance(space, gym.spaces.Box) and post == "unscale" else None
    module = policy_module_class()(
        modules, chain, observation_space=policy.observation_space, normalize_images=policy.normalize_images,
        keys=keys, transpose=transpose, out=out, log_std=log_std if out == "gaussian" else None, squash=squash,
        bounds=bounds, forward_actor=forward_actor)
    params = [p for p in params if any(True for _ in module.get_submodule(p).parameters())]
    if not params:
        raise ValueError(f"{type(policy).__name__} has no parameters in its actor")
    return TorchActor(module=module, output={"gaussian": "distribution", "categorical": "distribution"}.get(out, out),
                      params=params, clip_actions=post != "unscale", noise=noise, kind=kind, flatten=keys is not None)
