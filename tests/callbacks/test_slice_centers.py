"""Every slice names its center in ``metadata["center"]``, and the name survives the save: the SB3 callback's slices
(the current policy), the CMA-ES hook's (the CMA-ES mean), and slices taken by ``take_slice`` with a name of their
own."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO

from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.callbacks import CMAESLandscapeHook, LandscapeCallback
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.grid.planes import random_plane
from landscape_gym.grid.slicing import check_center_name, take_slice
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.plotting import center_label


def test_the_sb3_callbacks_slices_are_around_the_current_policy(tmp_path):
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, mode="async",
                           save_dir=tmp_path / "slices")
    PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
        policy_kwargs=dict(net_arch=[8]), tensorboard_log=str(tmp_path)).learn(128, callback=cb)
    saved = [load_landscape(p / "landscape") for p in cb.snapshots]
    assert len(saved) == 2
    assert [ls.metadata["center"] for ls in saved] == ["policy", "policy"]
    assert center_label(saved[0]) == "current policy"


def test_the_cmaes_hooks_slices_are_around_the_cmaes_mean(tmp_path):
    from landscape_gym.cmaes import run_cmaes

    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    hook = CMAESLandscapeHook(tmp_path, every_generations=5, resolution=5)
    run_cmaes(f, sigma0=0.5, x0=np.ones(4), popsize=8, max_generations=5, hooks=[hook], progress=False)
    hook.close()
    saved = [load_landscape(p.with_suffix("")) for p in hook.landscapes]
    assert [ls.metadata["center"] for ls in saved] == ["cmaes_mean", "cmaes_mean"]
    assert center_label(saved[0]) == "CMA-ES mean"


def test_take_slice_names_the_center_and_the_name_is_saved(tmp_path):
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    result = take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=3, save_to=tmp_path / "ls",
                        metadata={"center": "ignored", "step": 3}, center_name="best")
    assert result.landscape.metadata["center"] == "best" and result.landscape.metadata["step"] == 3
    assert load_landscape(tmp_path / "ls").metadata["center"] == "best"
    unnamed = take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=3).landscape
    assert "center" not in unnamed.metadata and center_label(unnamed) == "slice center"


def test_a_slice_around_an_optimum_names_it():
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    named = take_slice(f, make_plane("random", f.center), extent=1.0, resolution=3, center_name="optimum").landscape
    assert named.metadata["center"] == "optimum" and center_label(named) == "optimum found"


@pytest.mark.parametrize("bad", ["", "  ", None, 3])
def test_a_bad_center_name_is_refused_naming_the_argument(bad):
    with pytest.raises(ValueError, match="`center_name` should be a non-empty text"):
        check_center_name(bad)
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    if bad is not None:
        with pytest.raises(ValueError, match="`center_name`"):
            take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=3, center_name=bad)
