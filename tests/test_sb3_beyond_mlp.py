"""SB3 policies beyond MLPs on SB3PolicyObjective's generic torch path, checked against ``model.predict``.

- a tiny image env whose reward is derived from a target the image shows: the objective's actions at the center
  equal ``model.predict(obs, deterministic=True)`` (channels-last images transposed as ``VecTransposeImage`` does,
  uint8 scaled to [0, 1] as ``preprocess_obs`` does), and its values equal hand-written rollouts of
  ``model.predict`` and the return the targets give, at the center and at points loaded into a copy of the policy;
- PPO and A2C ``CnnPolicy`` (NatureCNN), a custom features extractor, ``MultiInputPolicy``, TD3's CNN actor, DQN
  (the argmax of its ``q_net``, never its ``q_net_target``);
- snapshots, pickled copies and the chunk store; the SB3 callback on a tiny DQN and a tiny CNN PPO in both modes,
  DQN's training bit-identical with and without it;
- recurrent policies refused, saying why; the MLP path unchanged.
"""

from __future__ import annotations

import copy
import pickle
import sys

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import A2C, DQN, PPO, TD3
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from landscape_gym.objectives.policy import SB3PolicyObjective

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the callback's worker cannot import this test module


# -- a tiny image env with a derivable return ----------------------------------------------------------------------
class TargetImage(gym.Env):
    """Each step shows a target ``t`` in {0, 1, 2} (channel ``t`` brightened over a noisy background); the reward is
    ``-|a - t|`` (Discrete(3) actions, or a Box action in [-1, 1] read as ``a + 1``). The images do not depend on the
    actions and everything is drawn from the reset seed, so the targets of an episode are known in advance."""

    def __init__(self, size: int = 36, channels_last: bool = True, continuous: bool = False, steps: int = 6) -> None:
        self.shape = (size, size, 3) if channels_last else (3, size, size)
        self.channels_last, self.continuous, self.steps = channels_last, continuous, steps
        self.observation_space = gym.spaces.Box(0, 255, self.shape, np.uint8)
        self.action_space = (gym.spaces.Box(-1.0, 1.0, (1,), np.float32) if continuous else gym.spaces.Discrete(3))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.targets = self.np_random.integers(0, 3, self.steps + 1)
        self.images = [self._image(t) for t in self.targets]
        self.t = 0
        return self.images[0], {}

    def _image(self, target: int) -> np.ndarray:
        img = self.np_random.integers(0, 100, self.shape, dtype=np.uint8)
        if self.channels_last:
            img[..., target] += 120
        else:
            img[target] += 120
        return img

    def step(self, action):
        a = float(np.asarray(action).ravel()[0]) + 1.0 if self.continuous else int(action)
        reward = -abs(a - int(self.targets[self.t]))
        self.t += 1
        return self.images[self.t], reward, False, self.t >= self.steps, {}


def image_env() -> gym.Env:
    return TargetImage()


def small_image_env() -> gym.Env:
    return TargetImage(size=12)


class DictTarget(TargetImage):
    """TargetImage's image and the step fraction as a Dict observation (a MultiInputPolicy's)."""

    def __init__(self) -> None:
        super().__init__()
        self.observation_space = gym.spaces.Dict({
            "image": gym.spaces.Box(0, 255, self.shape, np.uint8),
            "progress": gym.spaces.Box(0.0, 1.0, (1,), np.float32)})

    def _obs(self, obs):
        return {"image": obs, "progress": np.array([self.t / self.steps], np.float32)}

    def reset(self, *, seed=None, options=None):
        return self._obs(super().reset(seed=seed)[0]), {}

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return self._obs(obs), r, term, trunc, info


class TinyCNN(BaseFeaturesExtractor):
    """A small custom extractor: a strided conv, adaptive pooling, a LayerNorm (no NatureCNN size limit)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 8) -> None:
        super().__init__(observation_space, features_dim)
        self.conv = nn.Sequential(nn.Conv2d(observation_space.shape[0], 4, 5, stride=3), nn.ReLU(),
                                  nn.AdaptiveAvgPool2d(2), nn.Flatten())
        self.linear = nn.Sequential(nn.Linear(16, features_dim), nn.LayerNorm(features_dim), nn.Tanh())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(self.conv(x))


class NormedExtractor(BaseFeaturesExtractor):
    """A non-Flatten extractor of flat observations (Linear, LayerNorm)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 6) -> None:
        super().__init__(observation_space, features_dim)
        self.net = nn.Sequential(nn.Linear(observation_space.shape[0], features_dim), nn.LayerNorm(features_dim),
                                 nn.ReLU())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


CNN_KW = {"features_extractor_kwargs": {"features_dim": 16}}
TINY_KW = {"features_extractor_class": TinyCNN}


def _observations(make, seeds=(0, 1), steps=3):
    """The images of the first steps of a few episodes (they do not depend on the actions)."""
    out = []
    for s in seeds:
        env = make()
        obs, _ = env.reset(seed=s)
        out.append(obs)
        for _ in range(steps):
            obs = env.step(env.action_space.sample())[0]
            out.append(obs)
    return out


def _hand_return(predict, make, seed, max_steps):
    """A rollout of ``predict(obs)`` (model.predict's deterministic action) on a fresh env from ``seed``."""
    env = make()
    obs, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(max_steps):
        action = predict(obs)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        if term or trunc:
            break
    return total


def _target_return(predict, make, seed, max_steps):
    """The same return from the targets: -sum |a_t - t_t| over the episode's images, without stepping on actions."""
    env = make()
    env.reset(seed=seed)
    unwrapped = env.unwrapped
    n = min(max_steps, unwrapped.steps)
    total = 0.0
    for i in range(n):
        a = predict(unwrapped.images[i])
        a = float(np.asarray(a).ravel()[0]) + 1.0 if unwrapped.continuous else int(a)
        total -= abs(a - int(unwrapped.targets[i]))
    return total


def _sharpen(model, obs):
    """Rescale a Discrete policy's last layer around the mean latent of ``obs``, so that the images decide the action
    (SB3's initialization gives nearly every image the same one)."""
    policy = model.policy
    batch = ({k: np.stack([o[k] for o in obs]) for k in obs[0]} if isinstance(obs[0], dict) else np.stack(obs))
    t, _ = policy.obs_to_tensor(batch)
    with torch.no_grad():
        if hasattr(policy, "q_net"):
            head = policy.q_net.q_net[-1]
            latent = policy.q_net.q_net[:-1](policy.q_net.extract_features(t, policy.q_net.features_extractor))
        else:
            head = policy.action_net
            latent = policy.mlp_extractor.forward_actor(policy.extract_features(t, policy.pi_features_extractor))
        spread = float(((latent - latent.mean(0)) @ head.weight.T).std())
        head.weight.mul_(1.0 / spread)
        head.bias.copy_(-head.weight @ latent.mean(0))
    return model


def _deterministic(model):
    return lambda obs: model.predict(obs, deterministic=True)[0]


def _loaded(policy, vector, names):
    """A copy of the SB3 policy with the named parameters set from ``vector`` by torch itself."""
    out = copy.deepcopy(policy)
    params = dict(out.named_parameters())
    torch.nn.utils.vector_to_parameters(torch.as_tensor(vector, dtype=torch.float32), [params[n] for n in names])
    return out


# -- actions and values equal model.predict --------------------------------------------------------------------------
MODELS = {
    "PPO-CnnPolicy": (lambda: PPO("CnnPolicy", image_env(), policy_kwargs=CNN_KW, device="cpu", seed=0), image_env),
    "PPO-CnnPolicy-channels-first": (lambda: PPO("CnnPolicy", TargetImage(channels_last=False), policy_kwargs=CNN_KW,
                                                 device="cpu", seed=1), lambda: TargetImage(channels_last=False)),
    "PPO-CnnPolicy-Box": (lambda: PPO("CnnPolicy", TargetImage(continuous=True), policy_kwargs=CNN_KW, device="cpu",
                                      seed=2), lambda: TargetImage(continuous=True)),
    "A2C-custom-extractor": (lambda: A2C("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, device="cpu", seed=0),
                             small_image_env),
    "PPO-MultiInputPolicy": (lambda: PPO("MultiInputPolicy", DictTarget(), device="cpu", seed=0,
                                         policy_kwargs={"features_extractor_kwargs": {"cnn_output_dim": 8},
                                                        "net_arch": [8]}), DictTarget),
    "DQN-CnnPolicy": (lambda: DQN("CnnPolicy", image_env(), policy_kwargs=CNN_KW, buffer_size=100, device="cpu",
                                  seed=0), image_env),
    "TD3-CnnPolicy": (lambda: TD3("CnnPolicy", TargetImage(continuous=True), policy_kwargs=CNN_KW, buffer_size=100,
                                  device="cpu", seed=0), lambda: TargetImage(continuous=True)),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_actions_at_the_center_are_model_predicts(name):
    build, make = MODELS[name]
    torch.manual_seed(0)
    model = build()
    obs = _observations(make)
    if isinstance(model.action_space, gym.spaces.Discrete):
        _sharpen(model, obs)
    f = SB3PolicyObjective(model, make, n_episodes=2, max_steps=6)
    assert f.batching_used == "vmap" and f.batching_reason
    expected = np.stack([model.predict(o, deterministic=True)[0] for o in obs])
    if isinstance(obs[0], dict):  # the objective reads the eval env's observations flattened, as its rollouts do
        obs = [gym.spaces.flatten(make().observation_space, o) for o in obs]
    got = f.predict(f.center[None], np.stack(obs))[0]
    if isinstance(f.action_space, gym.spaces.Discrete):
        np.testing.assert_array_equal(got, expected.reshape(got.shape))
        assert len(set(got.tolist())) > 1  # the images reach the actions
    else:  # float32 forward passes: vmap's batched kernels (and SB3's own batch sizes) differ in the last bits
        np.testing.assert_allclose(got, expected.reshape(got.shape), rtol=1e-5, atol=1e-7)
        assert not np.array_equal(got[0], got[1])


@pytest.mark.parametrize("name", ["PPO-CnnPolicy", "DQN-CnnPolicy", "PPO-CnnPolicy-Box", "PPO-MultiInputPolicy"])
def test_values_are_hand_written_rollouts_of_model_predict(name):
    build, make = MODELS[name]
    torch.manual_seed(0)
    model = build()
    if isinstance(model.action_space, gym.spaces.Discrete):
        _sharpen(model, _observations(make))
    f = SB3PolicyObjective(model, make, n_episodes=2, max_steps=6)
    assert not f.exact and f.effective_episodes == 2  # the images depend on the reset seed
    rng = np.random.default_rng(0)
    X = np.vstack([f.center, f.center + 0.05 * rng.standard_normal((2, f.dim))])
    values = f(X)
    # Discrete actions: the same actions, the same return to the bit; Box actions: float32 forward passes whose last
    # bits differ between vmap's batched kernels and model.predict's (which differ between batch sizes themselves)
    same = (np.testing.assert_array_equal if isinstance(f.action_space, gym.spaces.Discrete)
            else lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-7))
    same(values[0], np.mean([_hand_return(_deterministic(model), make, s, 6) for s in (0, 1)]))
    if name != "PPO-MultiInputPolicy":  # the return the targets give, with no env step on the policy's actions
        same(values[0], np.mean([_target_return(_deterministic(model), make, s, 6) for s in (0, 1)]))
    policy = model.policy
    for x, value in zip(X[1:], values[1:], strict=True):
        moved = _loaded(policy, x, f.names)
        expected = np.mean([_hand_return(lambda o, m=moved: m.predict(o, deterministic=True)[0], make, s, 6)
                            for s in (0, 1)])
        np.testing.assert_allclose(value, expected, rtol=1e-6, atol=1e-6)  # Box actions: float32 forward passes
    assert len(set(values.tolist())) > 1  # the points differ: the test sees the parameters


def test_the_vector_is_the_actor_or_the_q_net_only():
    torch.manual_seed(0)
    ppo = PPO("CnnPolicy", image_env(), policy_kwargs=CNN_KW, device="cpu", seed=0)
    f = SB3PolicyObjective(ppo, image_env, max_steps=3)
    assert f.names[0].startswith("features_extractor.cnn.") and f.names[-1] == "action_net.bias"
    assert not any(n.startswith(("value_net", "log_std")) for n in f.names)
    assert not any(k.startswith(("value_net", "mlp_extractor.value_net")) for k in f.snapshot_state()["state"])
    by_name = dict(ppo.policy.named_parameters())
    np.testing.assert_array_equal(f.center, np.concatenate([by_name[n].detach().double().numpy().ravel()
                                                            for n in f.names]))
    assert f.shapes == [tuple(by_name[n].shape) for n in f.names]
    dqn = DQN("CnnPolicy", image_env(), policy_kwargs=CNN_KW, buffer_size=100, device="cpu", seed=0)
    g = SB3PolicyObjective(dqn, image_env, max_steps=3)
    assert g.names == [n for n, _ in dqn.policy.q_net.named_parameters(prefix="q_net")]
    assert g.dim == sum(p.numel() for p in dqn.policy.q_net.parameters())
    with torch.no_grad():
        for p in dqn.policy.q_net_target.parameters():
            p.add_(1.0)  # the target network is not part of the landscape
    np.testing.assert_array_equal(g.parameters(), g.center)
    assert g.metadata()["actor"]["kind"] == "q-network" and g.metadata()["kind"] == "sb3-policy"


def test_a_non_flatten_extractor_of_flat_observations():
    torch.manual_seed(0)
    model = PPO("MlpPolicy", "CartPole-v1", policy_kwargs={"features_extractor_class": NormedExtractor,
                                                            "net_arch": [8]}, device="cpu", seed=0)
    f = SB3PolicyObjective(model, "CartPole-v1", n_episodes=2, max_steps=40)
    assert f.batching_used == "vmap" and "NormedExtractor, not a FlattenExtractor" in f.batching_reason
    obs = np.stack([gym.make("CartPole-v1").reset(seed=s)[0] for s in range(6)])
    np.testing.assert_array_equal(f.predict(f.center[None], obs)[0], model.predict(obs, deterministic=True)[0])
    assert f(f.center[None])[0] == np.mean(
        [_hand_return(_deterministic(model), lambda: gym.make("CartPole-v1"), s, 40) for s in (0, 1)])


def test_vec_normalize_statistics_are_frozen_on_the_generic_path():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    torch.manual_seed(0)
    venv = VecNormalize(make_vec_env("CartPole-v1", n_envs=2, seed=0))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"features_extractor_class": NormedExtractor, "net_arch": [8]})
    model.learn(64)
    f = SB3PolicyObjective(model, "CartPole-v1", max_steps=20)
    assert f.batching_used == "vmap" and f.metadata()["obs_normalization"] is True
    obs = np.stack([gym.make("CartPole-v1").reset(seed=s)[0] for s in range(6)])
    expected = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_array_equal(f.predict(f.center[None], obs)[0], expected)
    worker = pickle.loads(pickle.dumps(f))
    model.learn(64)  # the statistics move on; the objective keeps the frozen ones until its next snapshot
    mean = f._obs_stats[0].copy()
    assert not np.array_equal(mean, venv.obs_rms.mean)
    state = f.snapshot_state()
    np.testing.assert_array_equal(state["obs_stats"][0], venv.obs_rms.mean)
    worker.apply_snapshot_state(state)
    assert worker.metadata() == f.metadata()
    np.testing.assert_array_equal(worker.predict(f.center[None], obs), f.predict(f.center[None], obs))
    np.testing.assert_array_equal(f.predict(f.center[None], obs)[0],
                                  model.predict(venv.normalize_obs(obs), deterministic=True)[0])


def test_stochastic_evaluation_on_the_generic_path_repeats():
    torch.manual_seed(0)
    model = PPO("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, device="cpu", seed=0)
    f = SB3PolicyObjective(model, small_image_env, n_episodes=2, max_steps=6, deterministic=False, noise_seed=3)
    X = f.center + 0.1 * np.random.default_rng(0).standard_normal((3, f.dim))
    values = f(X)
    np.testing.assert_array_equal(values, f(X))
    np.testing.assert_array_equal(values, np.concatenate([f(X[i:i + 1]) for i in range(3)]))  # any batch size
    assert f.metadata()["action_noise"] == {"kind": "categorical", "sampler": "torch"}
    dqn = DQN("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, buffer_size=100, device="cpu")
    with pytest.raises(ValueError, match=r"`deterministic=False` is not available for this policy \(DQN: the greedy"):
        SB3PolicyObjective(dqn, small_image_env, max_steps=3, deterministic=False)


# -- snapshots, pickled copies, the chunk store ----------------------------------------------------------------------
def test_a_pickled_copy_follows_snapshot_states_and_the_chunk_store_resumes(tmp_path):
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.grid.planes import random_plane

    torch.manual_seed(0)
    model = PPO("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, n_steps=32, batch_size=32, n_epochs=1,
                device="cpu", seed=0)
    f = SB3PolicyObjective(model, small_image_env, n_episodes=2, max_steps=6)
    worker = pickle.loads(pickle.dumps(f))
    with pytest.raises(RuntimeError, match="pickled copy"):
        worker.snapshot()
    with pytest.raises(RuntimeError, match="pickled copy"):
        f.apply_snapshot_state(f.snapshot_state())
    model.learn(32)  # training changes the actor; the objective keeps its frozen copy until the next snapshot
    before = f(f.center[None])
    assert not np.array_equal(f.parameters(), f.center)
    state = f.snapshot_state()
    assert set(state) == {"center", "obs_stats", "state"}
    np.testing.assert_array_equal(state["center"], f.parameters())
    worker.apply_snapshot_state(state)
    assert worker.metadata() == f.metadata()
    X = f.center + 0.1 * np.random.default_rng(1).standard_normal((2, f.dim))
    np.testing.assert_array_equal(worker(X), f(X))
    assert f(f.center[None]) == np.mean([_hand_return(_deterministic(model), small_image_env, s, 6) for s in (0, 1)])
    assert before.shape == (1,)
    plane = random_plane(f.center, seed=0, normalization="filter", shapes=f.shapes)
    ls = evaluate(f, plane, extent=0.2, resolution=3, chunk_dir=tmp_path / "grid")
    again = evaluate(worker, plane, extent=0.2, resolution=3, chunk_dir=tmp_path / "grid")  # the same fingerprint
    np.testing.assert_array_equal(again.values, ls.values)
    assert np.isfinite(ls.values).all() and ls.objective["actor"]["batching"] == "vmap"


# -- the SB3 callback --------------------------------------------------------------------------------------------
def _dqn():
    return DQN("MlpPolicy", "CartPole-v1", policy_kwargs={"net_arch": [8]}, learning_starts=64, buffer_size=500,
               batch_size=16, train_freq=4, target_update_interval=50, seed=0, device="cpu")


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_dqn_training_is_bit_identical_with_and_without_the_callback(mode, tmp_path):
    from landscape_gym.callbacks import LandscapeCallback
    from landscape_gym.grid.landscape import load_landscape

    steps = 200
    torch.manual_seed(123)
    np.random.seed(123)  # noqa: NPY002  (the legacy global stream: DQN's epsilon-greedy draws from it)
    plain = _dqn().learn(steps)
    rng_plain = (torch.get_rng_state(), np.random.get_state()[1].copy())  # noqa: NPY002
    torch.manual_seed(123)
    np.random.seed(123)  # noqa: NPY002
    cb = LandscapeCallback("CartPole-v1", every_timesteps=100, resolution=3, max_steps=30, n_episodes=2,
                           log_dir=tmp_path, save_model=False, mode=mode)
    logged = _dqn().learn(steps, callback=cb)
    rng_logged = (torch.get_rng_state(), np.random.get_state()[1].copy())  # noqa: NPY002
    a, b = plain.policy.state_dict(), logged.policy.state_dict()  # q_net and q_net_target
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    for (ka, sa), (kb, sb) in zip(plain.policy.optimizer.state_dict()["state"].items(),
                                  logged.policy.optimizer.state_dict()["state"].items(), strict=True):
        assert ka == kb
        for name in sa:
            assert torch.equal(torch.as_tensor(sa[name]), torch.as_tensor(sb[name]))
    assert torch.equal(rng_plain[0], rng_logged[0])
    np.testing.assert_array_equal(rng_plain[1], rng_logged[1])
    assert [p.name for p in cb.snapshots] == ["step-000000000", "step-000000100", "step-000000200"]
    slices = [load_landscape(p / "landscape") for p in cb.snapshots]
    assert all(np.isfinite(ls.values).all() for ls in slices)
    assert slices[0].objective["actor"]["kind"] == "q-network"
    assert not np.array_equal(slices[0].plane.center, slices[-1].plane.center)  # training moved the q_net


def test_the_callback_slices_a_cnn_ppo_the_same_in_both_modes(tmp_path):
    from landscape_gym.callbacks import LandscapeCallback
    from landscape_gym.grid.landscape import load_landscape

    values = {}
    for mode in ("sync", "async"):
        torch.manual_seed(0)
        model = PPO("CnnPolicy", image_env(), policy_kwargs=CNN_KW, n_steps=64, batch_size=32, n_epochs=1, seed=0,
                    device="cpu")
        cb = LandscapeCallback(image_env, every_timesteps=96, resolution=3, max_steps=6, n_episodes=2,
                               log_dir=tmp_path / mode, save_model=mode == "sync", mode=mode)
        model.learn(192, callback=cb)
        assert cb.mode == mode  # async: the objective went to the worker
        values[mode] = [load_landscape(p / "landscape").values for p in cb.snapshots]
    # the start slice, the one at 96 (after PPO's first update, at 64) and the end slice at 192
    assert len(values["sync"]) == 3
    for a, b in zip(values["sync"], values["async"], strict=True):
        assert np.isfinite(a).all()
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(values["sync"][0], values["sync"][-1])


# -- refusals; the MLP path ------------------------------------------------------------------------------------------
def test_a_recurrent_policy_is_refused_saying_why():
    # sb3_contrib's RecurrentActorCriticPolicy holds its LSTMs as lstm_actor / lstm_critic: a stand-in
    message = r"recurrent policies are not supported .*hidden state .*does not carry"
    mlp = PPO("MlpPolicy", "CartPole-v1", policy_kwargs={"net_arch": [4]}, device="cpu")
    mlp.policy.lstm_actor = nn.LSTM(4, 4)
    with pytest.raises(ValueError, match=message):
        SB3PolicyObjective(mlp, "CartPole-v1", max_steps=5)
    cnn = PPO("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, device="cpu")
    cnn.policy.lstm_actor = nn.LSTM(8, 8)
    with pytest.raises(ValueError, match=message):
        SB3PolicyObjective(cnn, small_image_env, max_steps=5)


def test_a_real_recurrent_ppo_is_refused():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    model = sb3_contrib.RecurrentPPO("MlpLstmPolicy", "CartPole-v1", n_steps=16, device="cpu")
    with pytest.raises(ValueError, match=r"recurrent policies are not supported"):
        SB3PolicyObjective(model, "CartPole-v1", max_steps=5)


def test_an_eval_env_of_other_images_is_refused():
    model = PPO("CnnPolicy", small_image_env(), policy_kwargs=TINY_KW, device="cpu")
    with pytest.raises(ValueError, match=r"`eval_env` has the observation space Box\(0, 255, \(16, 16, 3\)"):
        SB3PolicyObjective(model, lambda: TargetImage(size=16), max_steps=5)
    with pytest.raises(ValueError, match=r"`eval_env` has the action space"):
        SB3PolicyObjective(model, lambda: TargetImage(size=12, continuous=True), max_steps=5)


def test_an_mlp_policy_stays_on_the_stacked_path():
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs={"net_arch": [8]}, device="cpu", seed=0)
    f = SB3PolicyObjective(model, "Pendulum-v1", max_steps=5)
    assert (f.batching_used, f.batching_reason) == ("stacked", "an MLP actor")
    assert f._generic is None and "batching" not in f.metadata()["actor"]
    assert set(f.snapshot_state()) == {"center", "obs_stats", "noise"}
