"""TorchPolicyObjective: any torch module as a policy landscape, checked against numbers derived independently.

- a linear policy on a 1-D point mass, whose return has a closed form in the policy's gain and offset;
- the batched forward pass against the module's own forward with the vector loaded into it;
- whole returns against a hand-written rollout loop of the module (a non-MLP Q-network, a conv and a LayerNorm);
- the generic path against :class:`SB3PolicyObjective` on the same SB3 actor;
- the parameter subset, the observation transform, stochastic evaluation's noise, snapshots and bad input.
"""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from landscape_gym.objectives.torch_policy import OUTPUTS, FrozenObsNormalization, TorchPolicyObjective


# -- a tiny env with a closed-form return -----------------------------------------------------------------
class PointMass(gym.Env):
    """x' = x + u from x0, reward -x'^2; no termination (the time limit truncates)."""

    def __init__(self, x0: float = 1.0) -> None:
        self.x0 = x0
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.action_space = gym.spaces.Box(-100.0, 100.0, (1,), np.float64)
        self.x = x0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.x0
        return np.array([self.x]), {}

    def step(self, action):
        self.x = self.x + float(action[0])
        return np.array([self.x]), -self.x**2, False, False, {}


def point_mass(steps: int = 6) -> gym.Env:
    return gym.wrappers.TimeLimit(PointMass(), max_episode_steps=steps)


def closed_form_return(w: np.ndarray, b: np.ndarray, x0: float, steps: int) -> np.ndarray:
    """-sum_{t=1..T} x_t^2 with x_t = a^t x0 + b (a^t - 1) / (a - 1), a = 1 + w (the policy u = w x + b)."""
    a = 1.0 + w
    t = np.arange(1, steps + 1)[:, None]
    geometric = np.where(np.abs(a - 1.0) > 1e-12, (a**t - 1.0) / np.where(a == 1.0, 1.0, a - 1.0), t)
    x = a**t * x0 + b * geometric
    return -(x**2).sum(axis=0)


def test_linear_policy_on_the_point_mass_matches_the_closed_form():
    module = nn.Linear(1, 1).double()  # float64 end to end: the closed form to float64 rounding
    f = TorchPolicyObjective(module, point_mass, output="action", n_episodes=3, max_steps=6)
    assert f.names == ["weight", "bias"] and f.dim == 2
    assert f.exact and f.effective_episodes == 1  # a fixed start under a deterministic policy
    w, b = np.meshgrid(np.linspace(-1.8, 0.3, 5), np.linspace(-0.4, 0.4, 3))
    X = np.stack([w.ravel(), b.ravel()], axis=1)
    np.testing.assert_allclose(f(X), closed_form_return(X[:, 0], X[:, 1], 1.0, 6), rtol=1e-12)
    # T = 1: the return is the quadratic -(x0 (1 + w) + b)^2; its maximum (0) on the line w + b = -1
    g = TorchPolicyObjective(module, point_mass, output="action", max_steps=1)
    np.testing.assert_allclose(g(X), -(1.0 + X[:, 0] + X[:, 1]) ** 2, rtol=1e-12, atol=1e-15)


# -- the module's own forward pass --------------------------------------------------------------------------
class NormedActor(nn.Module):
    """Linear, LayerNorm, Tanh, Linear: an MLP the hand-stacked path of SB3 actors cannot replicate."""

    def __init__(self, obs_dim: int = 3, act_dim: int = 1) -> None:
        super().__init__()
        self.body = nn.Sequential(nn.Linear(obs_dim, 16), nn.LayerNorm(16), nn.Tanh())
        self.head = nn.Linear(16, act_dim)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return 2.0 * torch.tanh(self.head(self.body(obs)))


def _loaded(module: nn.Module, vector: np.ndarray, names: list[str]) -> nn.Module:
    """A copy of ``module`` with the named parameters set from ``vector`` (in order) by torch itself."""
    import copy

    out = copy.deepcopy(module)
    params = dict(out.named_parameters())
    torch.nn.utils.vector_to_parameters(torch.as_tensor(vector, dtype=torch.float32), [params[n] for n in names])
    return out


def test_the_batched_forward_equals_the_modules_own_forward():
    torch.manual_seed(0)
    module = NormedActor()
    f = TorchPolicyObjective(module, "Pendulum-v1", output="action", max_steps=5)
    rng = np.random.default_rng(1)
    X = f.center + 0.5 * rng.standard_normal((4, f.dim))
    obs = rng.uniform(-1, 1, (7, 3))
    batched = f.predict(X, obs)
    assert batched.shape == (4, 7, 1)
    for i in range(4):
        with torch.no_grad():
            own = _loaded(module, X[i], f.names)(torch.as_tensor(obs, dtype=torch.float32)).double().numpy()
        np.testing.assert_allclose(batched[i], np.clip(own, -2.0, 2.0), rtol=1e-6, atol=1e-6)  # float32 rounding


# -- a non-MLP Q-network against a hand-written rollout -------------------------------------------------------
class ConvQ(nn.Module):
    """Q-values of CartPole from a 1-D convolution over the observation seen as a 4-sample signal."""

    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv1d(1, 4, kernel_size=2)
        self.norm = nn.LayerNorm(12)
        self.q = nn.Linear(12, 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.conv(obs.reshape(-1, 1, 4))).flatten(1)
        return self.q(self.norm(h))


def _hand_rollout(module: nn.Module, env_id: str, seed: int, max_steps: int) -> float:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(max_steps):
        with torch.no_grad():
            q = module(torch.as_tensor(obs, dtype=torch.float32)[None])
        obs, r, term, trunc, _ = env.step(int(torch.argmax(q, dim=-1)[0]))
        total += float(r)
        if term or trunc:
            break
    env.close()
    return total


def test_a_conv_q_network_gives_the_returns_of_a_hand_written_rollout():
    torch.manual_seed(3)
    module = ConvQ()
    f = TorchPolicyObjective(module, "CartPole-v1", output="q_values", n_episodes=2, max_steps=60)
    assert not f.exact and f.effective_episodes == 2  # CartPole's start depends on the reset seed
    rng = np.random.default_rng(2)
    X = np.vstack([f.center, f.center + 0.8 * rng.standard_normal((2, f.dim))])
    values = f(X)
    expected = [np.mean([_hand_rollout(_loaded(module, x, f.names), "CartPole-v1", i, 60) for i in range(2)])
                for x in X]
    np.testing.assert_array_equal(values, expected)
    assert len(set(values.tolist())) > 1  # the points differ: the test sees the parameters


# -- the SB3 path on the same actor ---------------------------------------------------------------------------
class SB3Gaussian(nn.Module):
    """An SB3 ActorCriticPolicy's action distribution as a plain module (its torch Normal)."""

    def __init__(self, policy: nn.Module) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, obs: torch.Tensor) -> torch.distributions.Distribution:
        return self.policy.get_distribution(obs).distribution


def test_the_generic_path_equals_the_sb3_path_on_the_same_actor():
    from stable_baselines3 import PPO

    from landscape_gym.objectives.policy import SB3PolicyObjective

    torch.manual_seed(0)
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    sb3 = SB3PolicyObjective(model, "Pendulum-v1", n_episodes=2, max_steps=40)
    gen = TorchPolicyObjective(SB3Gaussian(model.policy), "Pendulum-v1", output="distribution", n_episodes=2,
                               max_steps=40, params=["policy.mlp_extractor.policy_net", "policy.action_net"])
    assert gen.names == [f"policy.{n}" for n in sb3.names] and gen.shapes == sb3.shapes
    np.testing.assert_array_equal(gen.center, sb3.center)
    rng = np.random.default_rng(0)
    X = sb3.center + 0.3 * rng.standard_normal((5, sb3.dim))
    obs = rng.uniform(-1, 1, (6, 3))
    np.testing.assert_allclose(gen.predict(X, obs), sb3.predict(X, obs), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(gen(X), sb3(X), rtol=1e-5)  # float32 forward passes, 40 steps
    actions, _ = model.predict(obs.astype(np.float32), deterministic=True)
    np.testing.assert_allclose(gen.predict(gen.center[None], obs)[0], actions, rtol=1e-6, atol=1e-6)


# -- a CleanRL-style agent: the actor's parameters only, stochastic evaluation ------------------------------------
class Agent(nn.Module):
    """A CleanRL-style continuous PPO agent: critic, actor mean and a state-independent log std."""

    def __init__(self) -> None:
        super().__init__()
        self.critic = nn.Sequential(nn.Linear(3, 8), nn.Tanh(), nn.Linear(8, 1))
        self.actor_mean = nn.Sequential(nn.Linear(3, 8), nn.Tanh(), nn.Linear(8, 1))
        self.actor_logstd = nn.Parameter(torch.full((1, 1), -0.5))

    def forward(self, obs: torch.Tensor) -> torch.distributions.Distribution:
        mean = self.actor_mean(obs)
        return torch.distributions.Normal(mean, self.actor_logstd.expand_as(mean).exp())


def test_a_named_subset_spans_the_landscape_and_the_rest_stays_frozen():
    torch.manual_seed(0)
    agent = Agent()
    f = TorchPolicyObjective(agent, "Pendulum-v1", output="distribution", params=["actor_mean"], max_steps=20)
    assert f.names == ["actor_mean.0.weight", "actor_mean.0.bias", "actor_mean.2.weight", "actor_mean.2.bias"]
    assert f.dim == 8 * 3 + 8 + 8 + 1
    both = TorchPolicyObjective(agent, "Pendulum-v1", output="distribution", params=["actor_logstd", "actor_mean."],
                                max_steps=20)
    # the module's order (its own parameters before its children's), whatever the order of `params`
    assert both.names == [n for n, _ in agent.named_parameters() if not n.startswith("critic")]
    assert both.names[0] == "actor_logstd" and both.dim == f.dim + 1
    before = f(f.center[None])
    meta = f.metadata()
    with torch.no_grad():
        agent.critic[0].weight.add_(1.0)  # training goes on: the frozen copy does not see it
        agent.actor_mean[0].bias.add_(0.5)
    np.testing.assert_array_equal(f(f.center[None]), before)
    assert f.metadata() == meta
    f.snapshot()
    np.testing.assert_array_equal(f.center, np.concatenate(
        [p.detach().double().numpy().ravel() for p in agent.actor_mean.parameters()]))
    assert f.metadata()["frozen_sha256"] != meta["frozen_sha256"]  # the critic is part of the frozen state


def test_stochastic_evaluation_samples_the_distribution_with_common_noise():
    torch.manual_seed(0)
    agent = Agent()
    kw = {"output": "distribution", "params": ["actor_mean"], "max_steps": 15, "n_episodes": 3}
    f = TorchPolicyObjective(agent, "Pendulum-v1", deterministic=False, noise_seed=7, **kw)
    det = TorchPolicyObjective(agent, "Pendulum-v1", **kw)
    X = f.center + 0.2 * np.random.default_rng(0).standard_normal((3, f.dim))
    state = torch.get_rng_state()
    values = f(X)
    assert torch.equal(torch.get_rng_state(), state)  # the caller's global RNG is left alone
    np.testing.assert_array_equal(values, np.concatenate([f(X[i:i + 1]) for i in range(3)]))  # any batch size
    np.testing.assert_array_equal(values, f(X))
    assert not np.allclose(values, det(X))
    other = TorchPolicyObjective(agent, "Pendulum-v1", deterministic=False, noise_seed=8, **kw)
    assert not np.array_equal(values, other(X))
    # the noise is the reparameterized Normal: mean + std * eps, eps from torch's generator seeded with noise_seed
    torch.manual_seed(7)
    eps = torch.randn(3, 1)
    obs = np.stack([gym.make("Pendulum-v1").reset(seed=i)[0] for i in range(3)])
    with torch.no_grad():
        mean = _loaded(agent, X[0], f.names).actor_mean(torch.as_tensor(obs, dtype=torch.float32))
    first = np.clip((mean + np.exp(-0.5) * eps).double().numpy(), -2, 2)
    with torch.no_grad(), torch.random.fork_rng(devices=[]):
        torch.manual_seed(7)
        got = f._to_actions(f._raw(f._unflatten(X[:1]), f._obs_tensor(obs, 1), sample=True))
    np.testing.assert_allclose(got.reshape(3, 1), first, rtol=1e-6, atol=1e-6)


def test_the_observation_transform_feeds_the_module():
    torch.manual_seed(0)
    module = nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Linear(4, 1))
    norm = FrozenObsNormalization(mean=[0.5, -0.5, 1.0], var=[4.0, 0.25, 9.0], clip=2.0)
    f = TorchPolicyObjective(module, "Pendulum-v1", output="action", obs_transform=norm, max_steps=10)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 3))
    manual = np.clip((obs - norm.mean) / np.sqrt(norm.var + 1e-8), -2.0, 2.0)
    with torch.no_grad():
        own = module(torch.as_tensor(manual, dtype=torch.float32)).double().numpy()
    np.testing.assert_allclose(f.predict(f.center[None], obs)[0], np.clip(own, -2, 2), rtol=1e-6, atol=1e-6)
    assert f.metadata()["obs_transform"] == norm.metadata()
    copy = pickle.loads(pickle.dumps(f))
    np.testing.assert_array_equal(copy(f.center[None]), f(f.center[None]))
    with pytest.raises(RuntimeError, match="pickled copy"):
        copy.snapshot()


def test_a_pickled_copy_follows_a_snapshot_state():
    torch.manual_seed(0)
    agent = Agent()
    f = TorchPolicyObjective(agent, "Pendulum-v1", output="distribution", params=["actor_mean"], max_steps=10)
    copy = pickle.loads(pickle.dumps(f))
    with torch.no_grad():
        agent.actor_logstd.fill_(0.3)  # a frozen parameter changes
        agent.actor_mean[2].bias.fill_(0.7)
    state = f.snapshot_state()
    copy.apply_snapshot_state(state)
    np.testing.assert_array_equal(copy.center, f.center)
    assert copy.metadata() == f.metadata()
    np.testing.assert_array_equal(copy(f.center[None]), f(f.center[None]))


def test_from_running_stats_copies_the_statistics():
    class RMS:
        mean = np.array([1.0, 2.0])
        var = np.array([4.0, 1.0])

    norm = FrozenObsNormalization.from_running_stats(RMS(), epsilon=0.0)
    RMS.mean[0] = 100.0  # a later update does not reach the frozen copy
    np.testing.assert_allclose(norm(np.array([[3.0, 3.0]])), [[1.0, 1.0]])


# -- bad input ---------------------------------------------------------------------------------------------------
class WrongShape(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.lin = nn.Linear(3, 2)  # Pendulum has one action

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.lin(obs)


class ItemControlFlow(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.lin = nn.Linear(3, 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        out = self.lin(obs)
        return out if out.sum().item() > -1e9 else -out  # data-dependent Python control flow


@pytest.mark.parametrize(("build", "match"), [
    (lambda: dict(module=nn.Linear(3, 1), output="logits"), r"`output` should be one of \('action', "),
    (lambda: dict(module=nn.Linear(3, 1), output=None), r"`output` should be one of"),
    (lambda: dict(module=nn.Linear(3, 1), output="action", params=["actor."]),
     r"`params` entry 'actor\.' matches no parameter of the module; allowed: .*\['weight', 'bias'\]"),
    (lambda: dict(module=nn.Linear(3, 1), output="action", params=[]), r"`params` should be None"),
    (lambda: dict(module=nn.Linear(3, 1), output="action", params=[3]), r"`params` should be None"),
    (lambda: dict(module=WrongShape(), output="action"),
     r"`module` should return actions of shape \(2, 1\) .* It returned shape \(2, 2\)"),
    (lambda: dict(module=nn.Linear(3, 1), output="distribution"),
     r"`module` should return a torch.distributions.Distribution .* It returned Tensor; allowed `output`"),
    (lambda: dict(module=nn.Linear(3, 1), output="q_values"), r"`output='q_values'` needs a Discrete action space"),
    (lambda: dict(module=nn.Linear(3, 1), output="action", deterministic=False),
     r"`deterministic=False` needs output='distribution'"),
    (lambda: dict(module=lambda x: x, output="action"), r"`module` should be a torch.nn.Module"),
    (lambda: dict(module=nn.Tanh(), output="action"), r"`module` should have parameters"),
    (lambda: dict(module=ItemControlFlow(), output="action"), r"`module` cannot be batched .* torch.func.vmap"),
    (lambda: dict(module=nn.Linear(3, 1), output="action", obs_transform="norm"), r"`obs_transform` should be"),
])
def test_bad_input_names_the_argument_and_what_is_allowed(build, match):
    kwargs = build()
    with pytest.raises(ValueError, match=match):
        TorchPolicyObjective(kwargs.pop("module"), "Pendulum-v1", max_steps=5, **kwargs)


def test_a_q_network_of_the_wrong_width_and_float_discrete_actions_are_refused():
    with pytest.raises(ValueError, match=r"`module` should return Q-values of shape \(2, 2\)"):
        TorchPolicyObjective(nn.Linear(4, 3), "CartPole-v1", output="q_values", max_steps=5)
    with pytest.raises(ValueError, match=r"`module` should return actions of shape \(2,\)"):
        TorchPolicyObjective(nn.Linear(4, 2), "CartPole-v1", output="action", max_steps=5)
    assert OUTPUTS == ("action", "distribution", "q_values")


# -- the two batched paths ---------------------------------------------------------------------------------------
def test_a_plain_mlp_runs_stacked_and_equals_the_vmap_path():
    torch.manual_seed(0)
    mlp = nn.Sequential(nn.Linear(3, 16), nn.Tanh(), nn.Sequential(nn.Linear(16, 16), nn.ReLU()), nn.Linear(16, 1))
    auto = TorchPolicyObjective(mlp, "Pendulum-v1", output="action", n_episodes=2, max_steps=30)
    vm = TorchPolicyObjective(mlp, "Pendulum-v1", output="action", n_episodes=2, max_steps=30, batching="vmap")
    assert (auto.batching_used, vm.batching_used) == ("stacked", "vmap")
    assert auto.metadata()["batching"] == "stacked"
    rng = np.random.default_rng(4)
    X = auto.center + 0.4 * rng.standard_normal((6, auto.dim))
    obs = rng.uniform(-1, 1, (5, 3))
    np.testing.assert_allclose(auto.predict(X, obs), vm.predict(X, obs), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(auto(X), vm(X), rtol=1e-5)
    for i in range(2):
        with torch.no_grad():
            own = _loaded(mlp, X[i], auto.names)(torch.as_tensor(obs, dtype=torch.float32)).double().numpy()
        np.testing.assert_allclose(auto.predict(X[i:i + 1], obs)[0], np.clip(own, -2, 2), rtol=1e-6, atol=1e-6)
    copy = pickle.loads(pickle.dumps(auto))
    np.testing.assert_array_equal(copy(X), auto(X))


def test_the_stacked_path_is_refused_where_it_cannot_replicate_the_module():
    torch.manual_seed(0)
    f = TorchPolicyObjective(NormedActor(), "Pendulum-v1", output="action", max_steps=5)
    assert f.batching_used == "vmap" and "NormedActor is not a chain of Linear layers" in f.batching_reason
    part = nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Linear(4, 1))
    g = TorchPolicyObjective(part, "Pendulum-v1", output="action", params=["2"], max_steps=5)
    assert g.batching_used == "vmap"  # a subset of the chain: the frozen layers are not in the vector
    with pytest.raises(ValueError, match=r"`batching='stacked'` is not available for this module: NormedActor is not"):
        TorchPolicyObjective(NormedActor(), "Pendulum-v1", output="action", max_steps=5, batching="stacked")
    normed = nn.Sequential(nn.Linear(3, 4), nn.LayerNorm(4), nn.Linear(4, 1))
    with pytest.raises(ValueError, match=r"`batching='stacked'` is not available .* LayerNorm"):
        TorchPolicyObjective(normed, "Pendulum-v1", output="action", max_steps=5, batching="stacked")
    with pytest.raises(ValueError, match=r"`batching` should be one of \('auto', 'vmap', 'stacked'\)"):
        TorchPolicyObjective(part, "Pendulum-v1", output="action", max_steps=5, batching="fast")


# -- the grid -----------------------------------------------------------------------------------------------------
def test_a_grid_of_the_point_mass_is_the_closed_form_and_resumes_from_its_chunks(tmp_path):
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.grid.planes import Plane

    f = TorchPolicyObjective(nn.Linear(1, 1).double(), point_mass, output="action", max_steps=4)
    center = np.array([-0.5, 0.1])
    plane = Plane(center, np.array([1.0, 0.0]), np.array([0.0, 1.0]), kind="custom", normalization="custom")
    ls = evaluate(f, plane, extent=0.6, resolution=(5, 3), batch_size=4, chunk_dir=tmp_path / "grid")
    w, b = np.meshgrid(center[0] + ls.alpha, center[1] + ls.beta, indexing="ij")
    np.testing.assert_allclose(ls.values, closed_form_return(w.ravel(), b.ravel(), 1.0, 4).reshape(5, 3),
                               rtol=1e-12)
    np.testing.assert_array_equal(ls.diagnostics["length"], np.full((5, 3), 4.0))
    assert ls.objective["kind"] == "torch-policy" and ls.objective["batching"] == "stacked"
    again = evaluate(f, plane, extent=0.6, resolution=(5, 3), batch_size=4, chunk_dir=tmp_path / "grid")
    np.testing.assert_array_equal(again.values, ls.values)


class _KeepsItsLastOutput(nn.Module):
    """A policy that keeps the tensor of its last forward pass with its graph (as skrl's keep a distribution)."""

    def __init__(self) -> None:
        super().__init__()
        self.net = nn.Linear(1, 1).double()
        self.last = None

    def forward(self, obs):
        self.last = self.net(obs)
        return self.last


def test_a_module_that_keeps_a_graph_tensor_is_still_snapshotted():
    module = _KeepsItsLastOutput()
    module(torch.ones(1, 1, dtype=torch.float64, requires_grad=True))  # self.last has a grad_fn: no deepcopy
    with pytest.raises(RuntimeError, match="graph leaves"):
        import copy

        copy.deepcopy(module)
    f = TorchPolicyObjective(module, point_mass, output="action", max_steps=6)
    w, b = float(module.net.weight.detach()), float(module.net.bias.detach())
    np.testing.assert_allclose(f(f.center[None]), closed_form_return(np.array([w]), np.array([b]), 1.0, 6),
                               rtol=1e-12)
    with torch.no_grad():
        module.net.bias.add_(0.5)
    module(torch.ones(1, 1, dtype=torch.float64, requires_grad=True))
    assert f.snapshot()[1] == pytest.approx(b + 0.5)  # the live module, copied again
