"""Every run shows a landscape: LandscapeCallback slices at the start and at the end of training whatever the run's
length, also when training stops early, never twice at one step, and says once when the cadence gives nothing in
between."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import BaseCallback

from landscape_gym.callbacks import LandscapeCallback, LandscapeWarning
from landscape_gym.grid.landscape import load_landscape


def _ppo(**kw):
    return PPO("MlpPolicy", "Pendulum-v1", n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[8]), **kw)


def _callback(tmp_path, **kw):
    kw = {"resolution": 3, "max_steps": 10, "log_dir": tmp_path, "save_model": False, "mode": "sync", **kw}
    return LandscapeCallback("Pendulum-v1", **kw)


def _actor_vector(model) -> np.ndarray:
    """The actor's parameters as SB3 holds them now (PPO: policy net and action head; SAC: latent_pi and mu)."""
    if isinstance(model, SAC):
        modules = [model.actor.latent_pi, model.actor.mu]
    else:
        modules = [model.policy.mlp_extractor.policy_net, model.policy.action_net]
    return np.concatenate([p.detach().numpy().ravel() for m in modules for p in m.parameters()]).astype(np.float64)


def _steps(cb) -> list[int]:
    return [int(p.name.split("-")[1]) for p in cb.snapshots]


class _StopAt(BaseCallback):
    """Stops training (returns False) at the first step that reaches ``step``."""

    def __init__(self, step: int) -> None:
        super().__init__()
        self.step = step

    def _on_step(self) -> bool:
        return self.num_timesteps < self.step


def test_a_run_shorter_than_the_cadence_gets_a_start_and_an_end_slice_and_one_line(tmp_path):
    model = _ppo()
    cb = _callback(tmp_path)  # every_timesteps=50_000, the default: far beyond this run
    with pytest.warns(LandscapeWarning, match=r"every_timesteps=50,000 gives no slice between steps 0 and 96 of "
                                              r"this learn\(\); only the start and end slices are taken") as caught:
        model.learn(96, callback=cb)
    assert len([w for w in caught if "gives no slice" in str(w.message)]) == 1
    assert _steps(cb) == [0, 96] and cb.skipped == 0
    start, end = (load_landscape(p / "landscape") for p in cb.snapshots)
    np.testing.assert_array_equal(end.plane.center, _actor_vector(model))  # the trained policy, after the update
    assert not np.array_equal(start.plane.center, end.plane.center)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LandscapeWarning)  # said once per run: not again on the next learn()
        model.learn(64, callback=cb, reset_num_timesteps=False)
    assert _steps(cb) == [0, 96, 160]  # no second start slice: the run started already


def test_the_end_slice_that_falls_on_a_cadence_step_is_taken_once_after_the_last_update(tmp_path):
    model = _ppo()
    cb = _callback(tmp_path, every_timesteps=32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)  # the slice at 32 is a duplicate of the start's
        model.learn(96, callback=cb)
    # 32 is due before PPO's first update (the start's policy); 64 after it; 96 is the last step: the end slice
    assert _steps(cb) == [0, 64, 96] and cb.faults.by_reason == {"duplicate": 1}
    assert cb.history["timesteps"] == [0.0, 64.0, 96.0]  # one entry per step
    end = load_landscape(cb.snapshots[-1] / "landscape")
    np.testing.assert_array_equal(end.plane.center, _actor_vector(model))


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_training_stopped_by_another_callback_still_gets_its_end_slice(tmp_path, mode):
    model = _ppo()
    cb = _callback(tmp_path, mode=mode)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)
        model.learn(10_000, callback=[cb, _StopAt(80)])
    assert model.num_timesteps == 80  # stopped in its third rollout, long before total_timesteps
    assert _steps(cb) == [0, 80] and cb.skipped == 0
    end = load_landscape(cb.snapshots[-1] / "landscape")
    np.testing.assert_array_equal(end.plane.center, _actor_vector(model))
    assert (tmp_path / "landscapes" / "landscapes.gif").exists()  # the end of learn() went on as usual


def test_an_off_policy_run_stopped_early_gets_its_end_slice(tmp_path):
    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=20, batch_size=16, buffer_size=200, seed=0,
                device="cpu", policy_kwargs=dict(net_arch=[8]))
    cb = _callback(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)
        model.learn(1_000, callback=[cb, _StopAt(40)])
    assert model.num_timesteps == 40 and _steps(cb) == [0, 40]
    np.testing.assert_array_equal(load_landscape(cb.snapshots[-1] / "landscape").plane.center, _actor_vector(model))


def test_a_stop_at_a_cadence_step_gives_no_second_slice_there(tmp_path):
    model = _ppo()
    cb = _callback(tmp_path, every_timesteps=48)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)
        model.learn(10_000, callback=[cb, _StopAt(48)])
    # the cadence took step 48; the run ended there with no update in between: that slice is the end's
    assert model.num_timesteps == 48 and _steps(cb) == [0, 48] and cb.due == 2 and cb.skipped == 0


def test_the_end_slice_is_not_skipped_for_the_overhead_budget(tmp_path):
    model = _ppo()
    cb = _callback(tmp_path, every_timesteps=32, max_overhead=1e-9)  # every cadence slice after the first skipped
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)
        model.learn(128, callback=cb)
    assert _steps(cb) == [0, 128] and cb.faults.by_reason == {"overhead": 3}  # 32, 64 and 96


def test_start_and_end_slices_can_be_turned_off(tmp_path):
    model = _ppo()
    cb = _callback(tmp_path, every_timesteps=64, at_start=False, at_end=False)
    model.learn(96, callback=cb)
    assert _steps(cb) == [64]  # the cadence alone (no slice is due at 96)
    with pytest.raises(ValueError, match="`at_end` should be True or False"):
        _callback(tmp_path, at_end="no")


def test_a_cadence_with_no_slice_and_no_start_or_end_says_none_is_taken(tmp_path):
    cb = _callback(tmp_path, at_start=False, at_end=False)
    with pytest.warns(LandscapeWarning, match="no slice is taken"):
        _ppo().learn(32, callback=cb)
    assert cb.snapshots == []
