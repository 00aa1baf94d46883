"""A snapshot re-slice is the logged slice, finer: ``landscape-gym-slice`` of a snapshot folder slices the plane
its slice was logged on.

A tiny PPO run with the :class:`~landscape_gym.callbacks.LandscapeCallback` and a tiny CMA-ES run with the
:class:`~landscape_gym.callbacks.CMAESLandscapeHook` log their slices; then the command, on a snapshot folder of
each: at the logged resolution its values are the logged ones, at ``k·(n-1)+1`` points per axis the logged grid
is every k-th point, the title names the run, the step and the plane, ``--new-plane`` draws the plane again at
the snapshot (what the command did before), and ``--seed`` without it is refused.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.callbacks.slice_spec import load_plane_record
from landscape_gym.cli.slice import main as slice_main
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.grid.planes import random_plane
from landscape_gym.runs.data import load_run

pytestmark = pytest.mark.slow  # two tiny training runs and a dozen slices: about a minute

LOGGED = 5  # the runs' grid: 5 x 5


def _slice(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        slice_main([*argv, "--no-progress"])
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    """A PPO run on Pendulum-v1 with the callback (its default, the background worker), slices of 5 x 5."""
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.callbacks import LandscapeCallback

    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("ppo")
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]), tensorboard_log=str(d))
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=LOGGED, extent=0.5, max_steps=20, seed=3)
    model.learn(128, callback=cb)
    assert cb.snapshots and cb.snapshots[-1].name == "step-000000128"
    return cb.snapshots[-1]


@pytest.fixture(scope="module")
def cmaes_run(tmp_path_factory) -> Path:
    """CMA-ES on the inverted pendulum (10 actions) with the hook, a slice at generations 1, 3 and 6."""
    from landscape_gym.callbacks import CMAESLandscapeHook
    from landscape_gym.cmaes import run_cmaes
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    d = tmp_path_factory.mktemp("cmaes")
    f = TrajectoryObjective("landscape_gym/InvertedPendulum-v0", horizon_steps=10, seed=0)
    hook = CMAESLandscapeHook(d, every_generations=3, resolution=LOGGED, extent=0.3, seed=5)
    run_cmaes(f, sigma0=0.3, popsize=6, max_generations=6, hooks=[hook], progress=False, seed=0)
    hook.close()
    f.close()
    assert hook.logged == [1, 3, 6]
    return d


def test_a_ppo_snapshot_keeps_its_plane_as_logged(ppo_run):
    rec = load_plane_record(ppo_run)
    logged = load_landscape(ppo_run / "landscape")
    assert rec is not None and rec.source == "plane.npz"
    for name in ("center", "u", "v"):
        assert getattr(rec.plane, name).dtype == np.float64
        np.testing.assert_array_equal(getattr(rec.plane, name), getattr(logged.plane, name))
    np.testing.assert_array_equal(rec.plane.center, np.load(ppo_run / "actor_parameters.npy"))
    assert (rec.extent, rec.resolution, rec.step, rec.run) == ((0.5, 0.5), (LOGGED, LOGGED), 128, "PPO Pendulum-v1")
    assert (rec.plane.seed, rec.plane.normalization) == (3, "filter")
    # the run's plane was normalized once, at the initial parameters: drawn again at this snapshot it differs
    again = random_plane(rec.plane.center, seed=3, normalization="filter", shapes=_shapes(ppo_run))
    assert not np.allclose(again.u, rec.plane.u)


def _shapes(folder: Path) -> list[tuple[int, ...]]:
    from landscape_gym.cli.slice import open_checkpoint

    with open_checkpoint(folder) as ck:
        return ck.objective.shapes


def test_a_ppo_snapshot_resliced_at_the_logged_resolution_is_the_logged_slice(ppo_run, tmp_path, capsys):
    code, out, err = _slice([str(ppo_run), "--resolution", str(LOGGED), "--out", str(tmp_path / "same")], capsys)
    assert code == 0, err
    again, logged = load_landscape(tmp_path / "same" / "landscape"), load_landscape(ppo_run / "landscape")
    np.testing.assert_array_equal(again.alpha, logged.alpha)
    np.testing.assert_array_equal(again.plane.u, logged.plane.u)
    np.testing.assert_array_equal(again.values, logged.values)  # bit for bit
    assert again.metadata["plane_source"] == "logged" and again.metadata["center"] == "policy"


def test_a_finer_ppo_reslice_holds_the_logged_points(ppo_run, tmp_path, capsys):
    k = 2
    code, _, err = _slice([str(ppo_run / "model.zip"), "--resolution", str(k * (LOGGED - 1) + 1),
                           "--out", str(tmp_path / "fine")], capsys)
    assert code == 0, err
    fine, logged = load_landscape(tmp_path / "fine" / "landscape"), load_landscape(ppo_run / "landscape")
    np.testing.assert_allclose(fine.alpha[::k], logged.alpha, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(fine.values[::k, ::k], logged.values)  # k = 2, extent 0.5: the same points
    assert not np.allclose(fine.values[1::k, 1::k], logged.values[:-1, :-1])  # the points in between are new


def test_the_title_names_run_step_and_plane(ppo_run, tmp_path, capsys, monkeypatch):
    import landscape_gym.cli.slice as offline

    titles = []
    monkeypatch.setattr(offline, "save_landscape",
                        lambda ls, stem, blur, title, **kw: titles.append(title) or ls.save(stem))
    assert _slice([str(ppo_run), "--resolution", "3", "--out", str(tmp_path / "a")], capsys)[0] == 0
    assert _slice([str(ppo_run), "--resolution", "3", "--new-plane", "--out", str(tmp_path / "b")], capsys)[0] == 0
    assert titles == ["PPO Pendulum-v1, step 128, logged random plane, ±0.5",
                      "PPO Pendulum-v1, step 128, new random plane (seed 3, filter), ±0.5"]


def test_new_plane_draws_the_plane_again_at_the_snapshot(ppo_run, tmp_path, capsys):
    code, _, err = _slice([str(ppo_run), "--resolution", "3", "--new-plane", "--out", str(tmp_path / "new")], capsys)
    assert code == 0, err
    new = load_landscape(tmp_path / "new" / "landscape")
    again = random_plane(new.plane.center, seed=3, normalization="filter", shapes=_shapes(ppo_run))
    np.testing.assert_array_equal(new.plane.u, again.u)
    assert new.metadata["plane_source"] == "new" and new.metadata["center"] == "checkpoint"


@pytest.mark.parametrize("option", [["--seed", "1"], ["--normalization", "unit"]])
def test_options_that_draw_directions_need_new_plane(ppo_run, capsys, option):
    code, _, err = _slice([str(ppo_run), "--resolution", "3", *option], capsys)
    assert code == 1 and option[0] in err and "--new-plane" in err and "plane.npz" in err, err


def test_a_snapshot_of_an_earlier_version_gives_its_plane_from_its_landscape(ppo_run, tmp_path, capsys):
    import shutil

    old = tmp_path / "step-000000128"
    shutil.copytree(ppo_run, old)
    (old / "plane.npz").unlink()
    (old / "plane.json").unlink()
    rec = load_plane_record(old)
    assert rec is not None and rec.source == "landscape.npz" and rec.resolution == (LOGGED, LOGGED)
    code, _, err = _slice([str(old), "--resolution", str(LOGGED), "--out", str(tmp_path / "out")], capsys)
    assert code == 0, err
    np.testing.assert_allclose(load_landscape(tmp_path / "out" / "landscape").values,
                               load_landscape(ppo_run / "landscape").values, rtol=1e-12, atol=1e-9)


def test_cmaes_snapshot_folders_are_like_sb3s(cmaes_run):
    folders = sorted(p.name for p in (cmaes_run / "landscapes").iterdir() if p.name.startswith("generation-"))
    assert folders == ["generation-000001", "generation-000003", "generation-000006"]
    folder = cmaes_run / "landscapes" / "generation-000003"
    assert {"snapshot.json", "center.npy", "plane.npz", "plane.json", "landscape.npz", "landscape.json"} <= {
        p.name for p in folder.iterdir()}
    doc = json.loads((folder / "snapshot.json").read_text())
    assert (doc["algorithm"], doc["generation"], doc["objective"]["class"]) == ("cmaes", 3, "TrajectoryObjective")
    rec = load_plane_record(folder)
    np.testing.assert_array_equal(rec.plane.center, np.load(folder / "center.npy"))
    np.testing.assert_array_equal(rec.plane.u, load_landscape(folder / "landscape").plane.u)
    run = load_run(cmaes_run)
    assert run.kind == "cmaes" and [s.generation for s in run.snapshots] == [1, 3, 6]
    assert run.snapshots[1].path == folder and run.snapshots[1].info["generation"] == 3


def test_a_cmaes_snapshot_resliced_is_the_logged_slice_and_finer(cmaes_run, tmp_path, capsys):
    folder = cmaes_run / "landscapes" / "generation-000006"
    logged = load_landscape(folder / "landscape")
    code, _, err = _slice([str(folder), "--resolution", str(LOGGED), "--out", str(tmp_path / "same")], capsys)
    assert code == 0, err
    same = load_landscape(tmp_path / "same" / "landscape")
    np.testing.assert_array_equal(same.values, logged.values)
    assert same.metadata["center"] == "cmaes_mean" and same.metadata["plane_source"] == "logged"
    k = 3
    code, _, err = _slice([str(folder), "--resolution", str(k * (LOGGED - 1) + 1), "--out", str(tmp_path / "fine")],
                          capsys)
    assert code == 0, err
    fine = load_landscape(tmp_path / "fine" / "landscape")
    np.testing.assert_allclose(fine.values[::k, ::k], logged.values, rtol=1e-9, atol=1e-9)


def test_a_cmaes_snapshot_of_an_objective_that_cannot_be_rebuilt_is_refused(tmp_path, capsys):
    from landscape_gym.callbacks import CMAESLandscapeHook
    from landscape_gym.cmaes import run_cmaes
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    hook = CMAESLandscapeHook(tmp_path, every_generations=2, resolution=3)
    run_cmaes(IllConditionedQuadratic(dim=4, k=1, eps=0.0), sigma0=0.5, x0=np.ones(4), popsize=6,
              max_generations=2, hooks=[hook], progress=False)
    hook.close()
    folder = tmp_path / "landscapes" / "generation-000002"
    code, _, err = _slice([str(folder), "--resolution", "3"], capsys)
    assert code == 1 and "IllConditionedQuadratic" in err and "snapshot.json" in err, err


APP = ["env=pendulum", "horizon_s=2", "landscape.resolution=5", "landscape.slices=2", "landscape.final_resolution=3",
       "landscape.final_episodes=2", "progress=false"]
"""A tiny ``landscape-gym`` run: its final slice takes two episodes a point, its slices during training one."""


def _app(args: list[str], cwd: Path) -> None:
    import os
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", *args], cwd=cwd, capture_output=True,
                         text=True, timeout=600, env={**os.environ, "HYDRA_FULL_ERROR": "0"})
    assert out.returncode == 0, f"exit {out.returncode}\n{out.stdout}\n{out.stderr[-4000:]}"


@pytest.mark.parametrize(("algo", "pattern"), [
    (["total_timesteps=128", "algo.n_steps=64", "algo.batch_size=32", "algo.n_epochs=1",
      "+algo.policy_kwargs.net_arch=[8]"], "step-*"),
    (["algo=cmaes", "total_timesteps=1000"], "generation-*"),
], ids=["ppo", "cmaes"])
def test_a_snapshot_of_a_landscape_gym_run_resliced_is_its_logged_slice(tmp_path, capsys, algo, pattern):
    """Inside a run folder (its ``.hydra/`` above the snapshot) the slice is still the logged one: the logged
    plane and the snapshot's own episodes, not the final slice's ``final_episodes``."""
    run_dir = tmp_path / "run"
    _app([*APP, *algo, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    folders = sorted(p for p in (run_dir / "landscapes").glob(pattern) if (p / "landscape.npz").is_file())
    assert folders, sorted(p.name for p in (run_dir / "landscapes").iterdir())
    folder = folders[-1]
    code, _, err = _slice([str(folder), "--resolution", str(LOGGED), "--out", str(tmp_path / "again")], capsys)
    assert code == 0, err
    again, logged = load_landscape(tmp_path / "again" / "landscape"), load_landscape(folder / "landscape")
    np.testing.assert_array_equal(again.plane.u, logged.plane.u)
    np.testing.assert_array_equal(again.values, logged.values)
