"""LandscapeLogger: landscapes from a plain training loop, checked against numbers derived independently.

- the slices of a linear policy on a 1-D point mass equal the closed-form return at every grid point of the
  logged plane (the same closed form as tests/test_torch_policy.py);
- a plain torch loop (sampled actions, Adam updates) trained with and without the logger ends with the same
  parameters and the same global random streams, bit for bit, in both modes;
- the run folder holds what the SB3 callback's does (snapshots, TensorBoard images and scalars, the GIF), a shared
  ``SummaryWriter`` gets the landscapes in its own event file, the end slice follows ``total_timesteps``, and a
  resumed logger goes on with the plane and without a second start slice;
- bad input names the argument, and the SB3 callback refuses the arguments SB3 answers.
"""

from __future__ import annotations

import random

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from landscape_gym.callbacks import LandscapeCallback, LandscapeLogger, LandscapeWarning
from landscape_gym.callbacks.slice_spec import load_plane_record
from landscape_gym.grid.landscape import load_landscape


def read_tags(run_dir) -> dict[str, list[str]]:
    """The tags of every event file in ``run_dir`` (TensorBoard's own reader)."""
    from tensorboard.backend.event_processing.event_accumulator import IMAGES, SCALARS, EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={SCALARS: 0, IMAGES: 0})
    acc.Reload()
    return acc.Tags()


class PointMass(gym.Env):
    """x' = x + u from x0 = 1, reward -x'^2; no termination (the time limit truncates)."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.action_space = gym.spaces.Box(-100.0, 100.0, (1,), np.float64)
        self.x = 1.0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = 1.0
        return np.array([self.x]), {}

    def step(self, action):
        self.x = self.x + float(action[0])
        return np.array([self.x]), -self.x**2, False, False, {}


def point_mass() -> gym.Env:
    return gym.wrappers.TimeLimit(PointMass(), max_episode_steps=4)


def closed_form_return(w: np.ndarray, b: np.ndarray, steps: int) -> np.ndarray:
    """-sum_{t=1..T} x_t^2 for u = w x + b from x0 = 1: x_t = a^t + b (a^t - 1) / (a - 1), a = 1 + w."""
    a = 1.0 + w
    t = np.arange(1, steps + 1)[:, None]
    geometric = np.where(np.abs(a - 1.0) > 1e-12, (a**t - 1.0) / np.where(a == 1.0, 1.0, a - 1.0), t)
    return -((a**t + b * geometric) ** 2).sum(axis=0)


def test_every_slice_of_a_linear_policy_is_the_closed_form(tmp_path):
    policy = nn.Linear(1, 1).double()
    with torch.no_grad():
        policy.weight.fill_(-0.5)
        policy.bias.fill_(0.1)
    with LandscapeLogger(point_mass, log_dir=tmp_path, every_timesteps=10, resolution=(5, 3), extent=0.5,
                         normalization="unit", mode="sync", max_steps=4) as landscapes:
        for global_step in range(0, 31, 5):
            landscapes.step(global_step, policy)
            with torch.no_grad():  # the loop's "update"
                policy.weight.add_(0.05)
    names = [p.name for p in landscapes.snapshots]
    assert names == ["step-000000000", "step-000000010", "step-000000020", "step-000000030"]
    for folder in landscapes.snapshots:
        ls = load_landscape(folder / "landscape.npz")
        record = load_plane_record(folder)
        assert record is not None and record.plane.dim == 2
        np.testing.assert_array_equal(record.plane.center, ls.plane.center)
        points = ls.plane.points(ls.alpha, ls.beta).reshape(-1, 2)  # (weight, bias) at every grid point
        expected = closed_form_return(points[:, 0], points[:, 1], 4).reshape(ls.values.shape)
        np.testing.assert_allclose(ls.values, expected, rtol=1e-12, atol=1e-12)
    # the center of each slice is the policy at its step: weight -0.5 + 0.05 * (number of updates before it)
    centers = [load_landscape(f / "landscape.npz").plane.center[0] for f in landscapes.snapshots]
    np.testing.assert_allclose(centers, [-0.5, -0.4, -0.3, -0.2], atol=1e-12)
    assert landscapes.skipped == 0 and landscapes.due == 4


class _Actor(nn.Module):
    """A Gaussian policy (mean network and a free log std) for Pendulum: what a CleanRL PPO agent's actor is."""

    def __init__(self) -> None:
        super().__init__()
        self.mean = nn.Sequential(nn.Linear(3, 16), nn.Tanh(), nn.Linear(16, 1))
        self.log_std = nn.Parameter(torch.zeros(1))

    def forward(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean(obs), self.log_std.exp())


def _train(tmp_path, mode: str | None) -> tuple[list[np.ndarray], tuple]:
    """40 iterations of a REINFORCE-style loop on Pendulum with sampled actions and Adam; a logger when ``mode``."""
    torch.manual_seed(0)
    np.random.seed(0)  # noqa: NPY002  (the legacy global stream a loop may draw from: it must be left alone)
    random.seed(0)
    env = gym.make("Pendulum-v1")
    actor = _Actor()
    optimizer = torch.optim.Adam(actor.parameters(), lr=1e-2)
    landscapes = None
    if mode is not None:
        landscapes = LandscapeLogger("Pendulum-v1", log_dir=tmp_path / mode, every_timesteps=64, resolution=3,
                                     output="distribution", params="mean", max_steps=16, mode=mode,
                                     total_timesteps=320, path=True)
    obs, _ = env.reset(seed=0)
    global_step = 0
    for _ in range(20):
        log_probs, rewards = [], []
        for _ in range(16):
            dist = actor(torch.as_tensor(obs, dtype=torch.float32))
            action = dist.sample()
            log_probs.append(dist.log_prob(action).sum())
            obs, reward, terminated, truncated, _ = env.step(action.numpy())
            rewards.append(float(reward))
            global_step += 1
            if terminated or truncated:
                obs, _ = env.reset()
        loss = -(torch.stack(log_probs) * torch.tensor(rewards).sum()).mean() * 1e-3
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if landscapes is not None:
            landscapes.step(global_step, actor)  # the one line in the loop
    if landscapes is not None:
        landscapes.close()
        assert [p.name for p in landscapes.snapshots] == [f"step-{s:09d}" for s in (16, 64, 128, 192, 256, 320)]
        assert landscapes.skipped == 0
    params = [p.detach().numpy().copy() for p in actor.parameters()]
    streams = (torch.get_rng_state().numpy().tobytes(), np.random.get_state()[1].tobytes(),  # noqa: NPY002
               random.getstate())
    return params, streams


@pytest.mark.slow
def test_training_with_and_without_the_logger_is_bit_identical(tmp_path):
    plain_params, plain_streams = _train(tmp_path, None)
    for mode in ("sync", "async"):
        params, streams = _train(tmp_path, mode)
        for a, b in zip(plain_params, params, strict=True):
            np.testing.assert_array_equal(a, b)
        assert streams == plain_streams, mode
    tags = read_tags(tmp_path / "async")
    assert "Landscape/slice" in tags["images"] and "Landscape/slice_path" in tags["images"]
    assert (tmp_path / "async" / "landscapes" / "landscapes.gif").is_file()


def test_a_shared_summary_writer_gets_the_landscapes_in_its_run_folder(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(tmp_path / "runs" / "cleanrl"))
    writer.add_scalar("charts/episodic_return", 1.0, 0)
    policy = nn.Linear(1, 1).double()
    with LandscapeLogger(point_mass, writer=writer, normalization="unit", every_timesteps=8, resolution=3,
                         max_steps=4, mode="sync", algorithm="my PPO") as landscapes:
        for global_step in (0, 8):
            with torch.no_grad():
                policy.bias.add_(0.1)
            landscapes.step(global_step, policy)
    writer.close()
    run = tmp_path / "runs" / "cleanrl"
    assert landscapes.run_dir == run and landscapes.save_dir == run / "landscapes"
    tags = read_tags(run)
    assert "charts/episodic_return" in tags["scalars"] and "Landscape/slice" in tags["images"]
    document = (landscapes.snapshots[0] / "snapshot.json").read_text()
    assert '"algorithm": "my PPO"' in document
    assert not (landscapes.snapshots[0] / "model.zip").exists()  # a plain module has no SB3 model to save


def test_a_slice_due_at_the_total_is_taken_at_close_after_the_last_update(tmp_path):
    policy = nn.Linear(1, 1).double()
    with pytest.warns(LandscapeWarning, match="gives no slice between steps 0 and 8 of this run") as caught:
        landscapes = LandscapeLogger(point_mass, log_dir=tmp_path, every_timesteps=100, total_timesteps=8,
                                     normalization="unit", resolution=3, max_steps=4, mode="sync")
        landscapes.step(0, policy)
    assert caught[0].filename == __file__  # the warning names the loop's line, not the logger's
    landscapes.step(8, policy)  # due at 8 = the total: left to close(), which sees the last update
    with torch.no_grad():
        policy.bias.add_(1.0)
    landscapes.close()
    assert [p.name for p in landscapes.snapshots] == ["step-000000000", "step-000000008"]
    final = load_landscape(landscapes.snapshots[-1] / "landscape.npz")
    assert final.plane.center[1] == pytest.approx(float(policy.bias.detach()))


def test_a_resumed_logger_keeps_the_plane_and_takes_no_second_start_slice(tmp_path):
    policy = nn.Linear(1, 1).double()
    first = LandscapeLogger(point_mass, log_dir=tmp_path, every_timesteps=8, resolution=3, max_steps=4, mode="sync",
                            normalization="unit")
    first.step(0, policy)
    state = first.state_dict()
    first.close()
    with torch.no_grad():
        policy.bias.add_(0.5)
    second = LandscapeLogger(point_mass, log_dir=tmp_path, every_timesteps=8, resolution=3, max_steps=4,
                             mode="sync", at_end=False, normalization="unit")
    second.load_state_dict(state)
    second.step(4, policy)
    second.step(8, policy)
    second.close()
    assert [p.name for p in second.snapshots] == ["step-000000000", "step-000000008"]
    for name in ("center", "u", "v"):  # the plane drawn at the first step, not at the resumed one
        np.testing.assert_array_equal(getattr(second.plane, name), getattr(first.plane, name))


@pytest.mark.parametrize("call, match", [
    (lambda lg: lg.step(0), "needs the policy on its first call"),
    (lambda lg: lg.step(-1, nn.Linear(1, 1)), "`global_step` should be an int >= 0"),
    (lambda lg: lg.step("3", nn.Linear(1, 1)), "`global_step` should be an int"),
])
def test_bad_calls_name_the_argument(tmp_path, call, match):
    landscapes = LandscapeLogger(point_mass, log_dir=tmp_path, resolution=3, max_steps=4, mode="sync",
                                 normalization="unit")
    with pytest.raises(ValueError, match=match):
        call(landscapes)
    landscapes.close()


def test_another_module_and_a_decreasing_step_are_refused(tmp_path):
    landscapes = LandscapeLogger(point_mass, log_dir=tmp_path, resolution=3, max_steps=4, mode="sync",
                                 normalization="unit")
    policy = nn.Linear(1, 1).double()
    landscapes.step(5, policy)
    with pytest.raises(ValueError, match="`policy` should be the module of the first step"):
        landscapes.step(6, nn.Linear(1, 1).double())
    with pytest.raises(ValueError, match="`global_step` should not decrease: 4 after 5"):
        landscapes.step(4, policy)
    landscapes.close()


@pytest.mark.parametrize("kwargs, match", [
    ({}, "needs a TensorBoard folder: give `log_dir` or `writer`"),
    ({"writer": "runs"}, "`writer` should be None or a torch.utils.tensorboard.SummaryWriter"),
    ({"log_dir": "runs", "writer": object()}, "give `log_dir` or `writer`, not both"),
    ({"log_dir": "runs", "output": "logits"}, r"`output` should be one of \('action', 'distribution', 'q_values'\)"),
    ({"log_dir": "runs", "total_timesteps": 0}, "`total_timesteps` should be None or an int >= 1"),
    ({"log_dir": "runs", "algorithm": ""}, "`algorithm` should be a non-empty str"),
])
def test_bad_settings_name_the_argument(tmp_path, monkeypatch, kwargs, match):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=match):
        landscapes = LandscapeLogger(point_mass, resolution=3, max_steps=4, mode="sync", normalization="unit",
                                     **kwargs)
        landscapes.step(0, nn.Linear(1, 1).double())


def test_the_sb3_callback_refuses_what_sb3_answers_and_unknown_settings():
    with pytest.raises(ValueError, match=r"does not take \['output'\]: SB3 gives them"):
        LandscapeCallback("Pendulum-v1", output="action")
    with pytest.raises(TypeError, match=r"unexpected keyword argument\(s\) \['every_step'\]; allowed: "):
        LandscapeCallback("Pendulum-v1", every_step=10)
    import inspect

    shown = inspect.signature(LandscapeCallback).parameters
    assert "every_timesteps" in shown and "resolution" in shown and "output" not in shown


def test_a_loop_that_raises_keeps_its_slices_and_takes_no_end_slice(tmp_path):
    policy = nn.Linear(1, 1).double()
    with pytest.raises(RuntimeError, match="the loop broke"):
        with LandscapeLogger(point_mass, log_dir=tmp_path, every_timesteps=8, resolution=3, max_steps=4,
                             mode="sync", normalization="unit") as landscapes:
            for global_step in (0, 4, 8, 12):
                with torch.no_grad():
                    policy.bias.add_(0.1)
                landscapes.step(global_step, policy)
            raise RuntimeError("the loop broke")
    assert [p.name for p in landscapes.snapshots] == ["step-000000000", "step-000000008"]
    assert (tmp_path / "landscapes" / "landscapes.gif").is_file() and not landscapes.owners  # finished, released


def test_a_closed_logger_refuses_more_steps(tmp_path):
    policy = nn.Linear(1, 1).double()
    landscapes = LandscapeLogger(point_mass, log_dir=tmp_path, resolution=3, max_steps=4, mode="sync",
                                 normalization="unit")
    landscapes.step(0, policy)
    landscapes.close(64)
    with pytest.raises(RuntimeError, match="LandscapeLogger is closed: its run ended at step 64"):
        landscapes.step(128, policy)


def _tiny(algo, log_dir):
    from stable_baselines3 import A2C, PPO

    cls = {"PPO": PPO, "A2C": A2C}[algo]
    kwargs = {"n_steps": 32, "batch_size": 32, "n_epochs": 1} if algo == "PPO" else {"n_steps": 8}
    return cls("MlpPolicy", "Pendulum-v1", seed=0, policy_kwargs={"net_arch": [8]}, device="cpu",
               tensorboard_log=None if log_dir is None else str(log_dir), **kwargs)


def test_the_sb3_adapter_names_each_snapshot_after_the_model_that_trains(tmp_path):
    import json

    torch.set_num_threads(1)
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=10, mode="sync",
                           log_dir=tmp_path, at_start=False)
    def algorithm(step: int) -> str:
        return json.loads((cb.save_dir / f"step-{step:09d}" / "snapshot.json").read_text())["algorithm"]

    _tiny("PPO", None).learn(64, callback=cb)
    assert algorithm(64) == "PPO"
    _tiny("A2C", None).learn(128, callback=cb)  # the same callback on another model: its snapshots say A2C
    assert algorithm(128) == "A2C" and algorithm(64) == "A2C"  # (step 64 was sliced again, on the A2C model)


def test_the_sb3_adapter_slices_the_model_it_trains_after_a_failed_start(tmp_path):
    from stable_baselines3.common.logger import configure

    torch.set_num_threads(1)
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=10, mode="sync")
    first = _tiny("PPO", tmp_path / "a")
    first.learn(32, callback=cb)
    second = _tiny("PPO", None)  # no TensorBoard logger and no log_dir: refused at learn()
    with pytest.raises(ValueError, match="needs a TensorBoard folder"):
        second.learn(32, callback=cb)
    second.set_logger(configure(str(tmp_path / "b"), ["tensorboard"]))
    second.learn(32, callback=cb)
    assert cb.objective._model is second  # not the first model's objective left from before the error


def test_settings_set_on_the_callback_reach_its_logger():
    cb = LandscapeCallback("Pendulum-v1", resolution=3, max_steps=10)
    cb.at_end = False
    cb.save_model = False
    assert cb.landscape.at_end is False and cb.landscape.save_model is False
    cb.anything_else = 1  # not a setting: the callback's own
    assert "anything_else" not in cb.landscape.__dict__ and cb.anything_else == 1
    with pytest.raises(AttributeError, match="'LandscapeCallback' object has no attribute 'model'"):
        cb.model  # noqa: B018  (SB3's, set at learn())


def test_a_bad_log_dir_is_named_before_log_dir_and_writer_together(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(tmp_path / "tb"))
    try:
        with pytest.raises(ValueError, match="`log_dir` should be"):
            LandscapeLogger("Pendulum-v1", log_dir="", writer=writer)
        with pytest.raises(ValueError, match="give `log_dir` or `writer`, not both"):
            LandscapeLogger("Pendulum-v1", log_dir=tmp_path / "a", writer=writer)
    finally:
        writer.close()
