"""LandscapeCallback: what it writes to TensorBoard and disk, that it never changes training, and bad input.

Most tests run ``mode="sync"`` (no worker process to start); the ones about the files, the TensorBoard layout,
continued training and bit-identity run the default ``mode="async"`` too. Faults and the queue policy:
``test_sb3_faults.py``.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize
from tensorboard.backend.event_processing.event_accumulator import (
    IMAGES,
    SCALARS,
    TENSORS,
    EventAccumulator,
)

import landscape_gym  # noqa: F401  (registers the pendulum)
from landscape_gym.callbacks import SCALAR_TAGS, LandscapeCallback, load_snapshot_document
from landscape_gym.callbacks.tensorboard_tags import image_tag
from landscape_gym.envs.factory import EnvFactory
from landscape_gym.grid.landscape import load_landscape

PENDULUM = "landscape_gym/InvertedPendulum-v0"



def _events(run_dir: Path) -> EventAccumulator:
    acc = EventAccumulator(str(run_dir), size_guidance={SCALARS: 0, IMAGES: 0, TENSORS: 0})
    acc.Reload()
    return acc


def _ppo(env="Pendulum-v1", **kw):
    return PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[8]), **kw)


def _sac(env="Pendulum-v1", **kw):
    return SAC("MlpPolicy", env, learning_starts=50, batch_size=32, buffer_size=1000, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[8]), **kw)


def test_tensorboard_layout_and_snapshots(tmp_path):
    model = _ppo(tensorboard_log=str(tmp_path))
    # No start slice here: PPO's policy at step 64 (before its first update) would be a duplicate of step 0's.
    # The cadence's slice due at 192, the last step, is the end slice: taken after the last update.
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=5, max_steps=20, max_overhead=None,
                           at_start=False)
    model.learn(192, callback=cb)
    run = tmp_path / "PPO_1"
    acc = _events(run)
    tags = acc.Tags()
    assert image_tag("slice") in tags["images"]
    for name in SCALAR_TAGS:
        assert f"landscape/{name}" in tags["scalars"], name
    assert [e.step for e in acc.Scalars("landscape/center_value")] == [64, 128, 192]
    assert "train/value_loss" in tags["scalars"]  # SB3's own scalars share the run folder
    images = acc.Images(image_tag("slice"))
    assert [im.step for im in images] == [64, 128, 192]
    assert images[0].width >= 800  # TensorBoard's image card shows it at full width
    assert not [t for t in tags["tensors"] if "mesh" in t]  # no mesh by default (docs/dashboard.md says why)
    from tensorboard.plugins.hparams.plugin_data_pb2 import HParamsPluginData

    content = _events(run / "hparams").PluginTagToContent("hparams")  # the HParams tab's own run folder
    start = HParamsPluginData.FromString(content["_hparams_/session_start_info"]).session_start_info
    assert start.hparams["algorithm"].string_value == "PPO"
    assert start.hparams["n_steps"].number_value == 64
    assert start.hparams["landscape/resolution"].string_value == "5x5"
    assert "_hparams_/experiment" not in content  # the tab's columns: the union over the runs (their metrics:
    # the final results, which the app writes)
    # files: one folder per snapshot, the landscape next to the model and the parameter vector
    assert [p.name for p in cb.snapshots] == ["step-000000064", "step-000000128", "step-000000192"]
    for folder in cb.snapshots:
        assert {"model.zip", "actor_parameters.npy", "landscape.npz", "landscape.json", "snapshot.json"} <= {
            p.name for p in folder.iterdir()}
    doc = load_snapshot_document(cb.snapshots[1])
    assert doc["algorithm"] == "PPO" and doc["timesteps"] == 128
    assert EnvFactory.from_dict(doc["eval_env"]) == EnvFactory("Pendulum-v1")  # the eval env, rebuilt from the file
    assert doc["landscape"] == {"resolution": [5, 5], "extent": 1.0, "normalization": "filter", "bias": "zero",
                                "seed": 0, "n_episodes": 1, "deterministic": True, "max_steps": 20,
                                "directions": "random", "health": []}
    assert cb.mode == "async" and cb.skipped == 0 and "landscape/skipped" not in tags["scalars"]
    last = load_landscape(cb.snapshots[-1] / "landscape")
    np.testing.assert_array_equal(np.load(cb.snapshots[-1] / "actor_parameters.npy"), last.plane.center)
    first = load_landscape(cb.snapshots[0] / "landscape")
    np.testing.assert_array_equal(first.plane.u, last.plane.u)  # directions drawn once per run
    assert last.values.shape == (5, 5) and np.isfinite(last.values).all()
    history = np.load(cb.save_dir / "landscapes.npz")
    assert history["timesteps"].tolist() == [64, 128, 192]
    reloaded = PPO.load(cb.snapshots[0] / "model.zip", device="cpu")
    vec = np.concatenate([p.detach().numpy().ravel() for p in
                          [*reloaded.policy.mlp_extractor.policy_net.parameters(),
                           *reloaded.policy.action_net.parameters()]])
    np.testing.assert_array_equal(vec, first.plane.center)


def test_log_dir_without_sb3_tensorboard(tmp_path):
    model = _ppo(PENDULUM)
    # a lambda: the worker process gets it by value (cloudpickle)
    cb = LandscapeCallback(lambda: gym.make(PENDULUM, initial_angle=0.3), every_timesteps=64, resolution=3,
                           log_dir=tmp_path / "tb", save_model=False, at_start=True)
    with pytest.warns(UserWarning, match="unchanged since the last slice"):
        model.learn(128, callback=cb)
    acc = _events(tmp_path / "tb")
    # PPO updates after its 64-step rollout: the policy at step 64 is the one of step 0, a duplicate
    assert [e.step for e in acc.Scalars("landscape/best_value")] == [0, 128]
    assert [(e.step, e.value) for e in acc.Scalars("landscape/skipped")] == [(64, 1.0)]
    assert cb.faults.by_reason == {"duplicate": 1} and cb.due == 3
    assert not (cb.snapshots[0] / "model.zip").exists()
    assert json.loads((cb.snapshots[0] / "snapshot.json").read_text())["eval_env"] == {
        "factory": f"{__name__}:test_log_dir_without_sb3_tensorboard.<locals>.<lambda>"}


def test_no_tensorboard_folder_is_refused_before_training():
    model = _ppo()
    with pytest.raises(ValueError, match="tensorboard_log"):
        model.learn(64, callback=LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3))
    assert model.num_timesteps == 0


def _train(make_model, callback, steps):
    model = make_model()
    model.learn(steps, callback=callback)
    return model


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("make_model", [_ppo, _sac], ids=["PPO", "SAC"])
def test_training_is_bit_identical_with_and_without_the_callback(make_model, mode, tmp_path):
    steps = 192 if make_model is _ppo else 150
    torch.manual_seed(123)
    np.random.seed(123)  # noqa: NPY002  (the legacy global stream is the one SB3 seeds and must survive)
    plain = _train(make_model, None, steps)
    rng_plain = (torch.get_rng_state(), np.random.get_state()[1].copy())  # noqa: NPY002
    torch.manual_seed(123)
    np.random.seed(123)  # noqa: NPY002
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=50, resolution=3, max_steps=30, n_episodes=2,
                           log_dir=tmp_path, mode=mode)
    logged = _train(make_model, cb, steps)
    rng_logged = (torch.get_rng_state(), np.random.get_state()[1].copy())  # noqa: NPY002
    assert len(cb.snapshots) >= 2
    a, b = plain.policy.state_dict(), logged.policy.state_dict()
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    opt_a = plain.policy.optimizer.state_dict() if make_model is _ppo else plain.actor.optimizer.state_dict()
    opt_b = logged.policy.optimizer.state_dict() if make_model is _ppo else logged.actor.optimizer.state_dict()
    for (ka, sa), (kb, sb) in zip(opt_a["state"].items(), opt_b["state"].items(), strict=True):
        assert ka == kb
        for name in sa:
            assert torch.equal(torch.as_tensor(sa[name]), torch.as_tensor(sb[name]))
    assert torch.equal(rng_plain[0], rng_logged[0])
    np.testing.assert_array_equal(rng_plain[1], rng_logged[1])


@pytest.mark.parametrize("algo", [A2C, TD3], ids=["A2C", "TD3"])
def test_other_algorithms_with_an_actor(algo, tmp_path):
    kw = dict(learning_starts=32) if algo is TD3 else dict(n_steps=16)
    model = algo("MlpPolicy", "Pendulum-v1", seed=0, device="cpu", policy_kwargs=dict(net_arch=[8]), **kw)
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=48, resolution=3, max_steps=10, log_dir=tmp_path,
                           mode="sync")
    model.learn(48, callback=cb)
    # the start slice and the end slice (the cadence's at 48 is the end's, after the updates up to step 48)
    assert [p.name for p in cb.snapshots] == ["step-000000000", "step-000000048"]
    first, end = (load_landscape(p / "landscape") for p in cb.snapshots)
    assert not np.array_equal(first.plane.center, end.plane.center)


def test_vectorized_training_env_with_vec_normalize(tmp_path):
    venv = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=50, resolution=3, max_steps=20, log_dir=tmp_path,
                           mode="sync")
    model.learn(128, callback=cb)
    # 2 envs step 2 timesteps at a time: the crossings of 50 and 100 each give one slice, between the start
    # slice and the end slice (the statistics change at every step: none is a duplicate)
    assert [p.name for p in cb.snapshots] == ["step-000000000", "step-000000050", "step-000000100",
                                              "step-000000128"]
    assert (cb.snapshots[-1] / "vecnormalize.pkl").exists()
    mean, var, _, clip = cb.objective._obs_stats
    assert clip == venv.clip_obs
    np.testing.assert_array_equal(mean, venv.obs_rms.mean)  # the end slice's: training's final statistics
    with open(cb.snapshots[1] / "vecnormalize.pkl", "rb") as f:
        at_50 = pickle.load(f)
    assert not np.array_equal(at_50.obs_rms.mean, venv.obs_rms.mean)  # frozen at step 50, training went on
    assert load_landscape(cb.snapshots[-1] / "landscape").objective["obs_normalization"] is True


def test_time_budget_leaves_unstarted_points_nan(tmp_path):
    model = _ppo()
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=5, log_dir=tmp_path,
                           max_eval_seconds=1e-6, save_model=False, mode="sync")
    model.learn(64, callback=cb)
    ls = load_landscape(cb.snapshots[0] / "landscape")
    # past the deadline from the start: only the row holding the center is evaluated
    assert np.isfinite(ls.values[2]).all() and np.isnan(np.delete(ls.values, 2, axis=0)).all()
    assert cb.history["evaluated_fraction"] == [0.2, 0.2]  # the start slice and the end slice


def test_hopper(tmp_path):
    model = PPO("MlpPolicy", "Hopper-v5", n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[16]), tensorboard_log=str(tmp_path))
    cb = LandscapeCallback("Hopper-v5", every_timesteps=64, resolution=3, max_steps=50, save_model=False,
                           mode="sync")
    model.learn(64, callback=cb)
    ls = load_landscape(cb.snapshots[0] / "landscape")
    assert ls.objective["env_id"] == "Hopper-v5" and ls.objective["dim"] == 16 * 11 + 16 + 3 * 16 + 3
    assert np.isfinite(ls.values).all()


class _Unseeded(gym.Env):
    observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    action_space = gym.spaces.Box(-2.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        self._x = np.random.default_rng().standard_normal(3).astype(np.float32)
        return self._x, {}

    def step(self, action):
        return self._x, float(self._x[0]), False, False, {}


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(every_timesteps=0), "every_timesteps"),
    (dict(every_timesteps=-5), "every_timesteps"),
    (dict(resolution=2), "resolution"),
    (dict(resolution=(11, 1)), "resolution"),
    (dict(extent=0.0), "extent"),
    (dict(n_episodes=0), "n_episodes"),
    (dict(normalization="filterwise"), "normalization"),
    (dict(max_overhead=0), "max_overhead"),
    (dict(max_eval_seconds=-1.0), "max_eval_seconds"),
    (dict(mode="background"), "mode"),
    (dict(max_backlog=-1), "max_backlog"),
    (dict(on_full="drop"), "on_full"),
    (dict(on_error="ignore"), "on_error"),
    (dict(finish_timeout=-1.0), "finish_timeout"),
    (dict(color_limits="last"), "color_limits"),
])
def test_bad_arguments_fail_at_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LandscapeCallback("Pendulum-v1", **kwargs)


def test_nondeterministic_eval_env_fails_at_construction():
    with pytest.raises(ValueError, match=r"landscape_gym\.wrappers\.DeterministicReset") as err:
        LandscapeCallback(_Unseeded, max_steps=10)
    assert str(err.value).startswith("`eval_env` is not deterministic")  # require_determinism's message


def test_model_without_actor_fails_before_training(tmp_path):
    model = DQN("MlpPolicy", "CartPole-v1", policy_kwargs=dict(net_arch=[8]), device="cpu", learning_starts=10)
    delattr(model.policy, "q_net")  # neither an actor nor a Q-network (a DQN itself is sliced: test_sb3_beyond_mlp)
    with pytest.raises(ValueError, match="has no actor"):
        model.learn(100, callback=LandscapeCallback("CartPole-v1", log_dir=tmp_path, mode="sync"))
    assert model.num_timesteps == 0


def test_action_space_mismatch_fails_before_training(tmp_path):
    model = _ppo()
    with pytest.raises(ValueError, match="action space"):
        model.learn(64, callback=LandscapeCallback("MountainCarContinuous-v0", log_dir=tmp_path, mode="sync"))
    assert model.num_timesteps == 0


def test_continued_training_keeps_plane_and_cadence(tmp_path):
    model = _ppo()
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=10, log_dir=tmp_path,
                           save_model=False, color_limits="first")
    model.learn(64, callback=cb)
    with pytest.warns(UserWarning, match="unchanged since the last slice"):
        model.learn(128, callback=cb, reset_num_timesteps=False)  # a second worker process, the same run
    # The first learn(): its start slice, and its end slice at 64 after PPO's first update. The second: no start
    # slice (the run started already); at 128 PPO has not updated since step 64 (a duplicate), and its end at 192.
    assert [p.name for p in cb.snapshots] == ["step-000000000", "step-000000064", "step-000000192"]
    assert cb.faults.by_reason == {"duplicate": 1}
    first, last = (load_landscape(p / "landscape") for p in (cb.snapshots[0], cb.snapshots[-1]))
    np.testing.assert_array_equal(first.plane.u, last.plane.u)
    # the history file goes on across workers, and the colour scale is still the first slice's range
    assert np.load(cb.save_dir / "landscapes.npz")["timesteps"].tolist() == [0, 64, 192]
    assert cb.color_scale.limits == (float(np.nanmin(first.values)), float(np.nanmax(first.values)))


def _ppo_vec_normalize():
    venv = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0))
    return PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[8]))


@pytest.mark.parametrize("make_model", [_ppo_vec_normalize, _sac], ids=["PPO-VecNormalize", "SAC"])
def test_the_worker_slices_what_the_training_thread_would(make_model, tmp_path):
    # Stochastic evaluation reads the noise scales (PPO's log_std, SAC's log_std head) and VecNormalize's
    # statistics of the snapshot: the worker's copy gets them with each job, so both modes give the same values.
    values = {}
    for mode in ("sync", "async"):
        torch.manual_seed(0)
        cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, n_episodes=2,
                               deterministic=False, log_dir=tmp_path / mode, save_model=False, mode=mode)
        make_model().learn(128, callback=cb)
        values[mode] = [load_landscape(p / "landscape").values for p in cb.snapshots]
    assert len(values["sync"]) == 3  # the start slice, the one at 64 and the end slice at 128
    for a, b in zip(values["sync"], values["async"], strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(values["sync"][0], values["sync"][1])  # training changed the policy in between
