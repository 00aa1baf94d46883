"""What a run leaves at its end and what a resumed run goes on from: the animation (SB3 callback, CMA-ES hook),
the callback's cadence on a loaded model, its ``state_dict``, and the colour scale of the final slice."""

from __future__ import annotations

import pickle
import warnings

import imageio.v3 as iio
import numpy as np
import pytest
from stable_baselines3 import PPO

from landscape_gym.callbacks import CMAESLandscapeHook, LandscapeCallback, LandscapeWarning
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.plotting.color_scale import value_range


def _ppo(tmp_path, **kw):
    return PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu",
               policy_kwargs=dict(net_arch=[8]), tensorboard_log=str(tmp_path), **kw)


def _frames(path) -> int:
    return iio.imread(path, index=None).shape[0]


@pytest.mark.parametrize("mode", ["async", "sync"])
def test_a_ppo_run_writes_its_animation_with_one_frame_per_slice(tmp_path, mode):
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, mode=mode,
                           save_dir=tmp_path / "slices")
    _ppo(tmp_path).learn(192, callback=cb)
    assert len(cb.snapshots) == 3
    assert _frames(tmp_path / "slices" / "landscapes.gif") == 3


def test_a_cmaes_hook_run_writes_its_animation_with_one_frame_per_slice(tmp_path):
    from landscape_gym.cmaes import run_cmaes
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    hook = CMAESLandscapeHook(tmp_path, every_generations=5, resolution=5)
    run_cmaes(f, sigma0=0.5, x0=np.ones(4), popsize=8, max_generations=10, hooks=[hook], progress=False)
    hook.close()
    assert hook.logged == [1, 5, 10]
    assert _frames(tmp_path / "landscapes" / "landscapes.gif") == 3


def test_an_animation_that_fails_is_a_warning(tmp_path, monkeypatch):
    import landscape_gym.runs.animation

    def broken(*args, **kwargs):
        raise RuntimeError("no encoder")

    monkeypatch.setattr(landscape_gym.runs.animation, "animate_run", broken)
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, mode="sync")
    with pytest.warns(LandscapeWarning, match="animation .* not written: RuntimeError: no encoder"):
        _ppo(tmp_path).learn(64, callback=cb)
    assert len(cb.snapshots) == 2  # the start slice and the end slice


def test_a_new_callback_on_a_loaded_model_goes_on_with_the_cadence_and_the_state(tmp_path):
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=128, resolution=3, max_steps=20,
                           save_dir=tmp_path / "slices")
    model = _ppo(tmp_path)
    model.learn(128, callback=cb)
    model.save(tmp_path / "model.zip")
    state = pickle.loads(pickle.dumps(cb.state_dict()))
    assert set(state) == {"plane", "last_digest", "snapshots", "history", "color_scale", "hparams_logged",
                          "in_flight"}
    assert state["in_flight"] == []  # learn() ended with the worker's queue done
    assert all(isinstance(p, str) for p in state["snapshots"]) and state["history"]["timesteps"] == [0.0, 128.0]

    loaded = PPO.load(tmp_path / "model.zip", env=model.get_env(), device="cpu")
    loaded.set_logger(model.logger)
    again = LandscapeCallback("Pendulum-v1", every_timesteps=128, resolution=3, max_steps=20,
                              save_dir=tmp_path / "slices")
    again.load_state_dict(state)
    loaded.learn(128, callback=again, reset_num_timesteps=False)
    # No start slice in the resumed learn() (the run started already): the next one is the end slice at 256, on
    # the same plane.
    assert [p.name for p in again.snapshots] == ["step-000000000", "step-000000128", "step-000000256"]
    assert again.history["timesteps"] == [0.0, 128.0, 256.0]
    np.testing.assert_array_equal(again.plane.u, cb.plane.u)
    assert _frames(tmp_path / "slices" / "landscapes.gif") == 3


def test_the_final_slice_of_an_async_run_is_on_the_runs_current_colour_scale(tmp_path):
    # at_start and a slice at step 32 (PPO has not updated yet): a duplicate, whose skip makes the callback's own
    # writer early, before any result came back from the worker.
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=32, resolution=3, max_steps=20, at_start=True,
                           color_limits="running", save_dir=tmp_path / "slices")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LandscapeWarning)
        _ppo(tmp_path).learn(192, callback=cb)
    assert cb.faults.by_reason.get("duplicate")
    slices = [load_landscape(p / "landscape") for p in cb.snapshots]
    assert len(slices) >= 3
    final = slices[len(slices) // 2]  # inside the run's range: the union of the slices' ranges stays
    cb.writer.log_final(final, 192, title="final")
    assert cb.writer.color_scale.limits == pytest.approx(value_range(slices))
