"""``load_run`` and ``find_runs``: a run folder read back as plain data, for each layout the project writes."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import landscape_gym
from landscape_gym.callbacks.tensorboard import TAG_DESCRIPTIONS, LandscapeTensorBoardWriter
from landscape_gym.grid.landscape import Landscape, evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.runs import data as run_data
from landscape_gym.runs.data import find_runs, load_run

F = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
PLANE = random_plane(np.zeros(4), seed=0, normalization="unit")


def center(i: int) -> np.ndarray:
    return np.full(4, 0.5 * (i + 1))


def f_at(i: int) -> float:
    return float(F(center(i)[None])[0])  # the objective at the slice center, computed directly


def slice_at(i: int, **metadata) -> Landscape:
    return evaluate(F, PLANE.at(center(i)), extent=1.0, resolution=3, metadata=metadata)


def make_dropin_run(tb_run: Path, steps=(64, 128)) -> None:
    """What LandscapeCallback leaves in a TensorBoard run folder: events, step-<N>/ snapshots, landscapes.npz."""
    w = LandscapeTensorBoardWriter(tb_run, log_image=False, log_mesh=False)
    history: dict[str, list[float]] = {"timesteps": []}
    for i, step in enumerate(steps):
        folder = tb_run / "landscapes" / f"step-{step:09d}"
        ls = slice_at(i, timesteps=step)
        ls.save(folder / "landscape")
        (folder / "snapshot.json").write_text(json.dumps({"format": 1, "algorithm": "PPO", "timesteps": step}))
        scalars = w.log(ls, step)
        history["timesteps"].append(step)
        for k, v in scalars.items():
            history.setdefault(k, []).append(v)
    w.close()
    np.savez(tb_run / "landscapes" / "landscapes.npz", **{k: np.asarray(v) for k, v in history.items()})


def make_cmaes_cli_run(run_dir: Path, generations=(1, 2), tb_steps=(750, 1500)) -> dict:
    """What `landscape-gym algo=cmaes` writes: landscapes/generation-<n>, tb/, final, curve, summary, .hydra/."""
    w = LandscapeTensorBoardWriter(run_dir / "tb" / "cmaes_1", log_image=False, log_mesh=False)
    for i, (g, step) in enumerate(zip(generations, tb_steps, strict=True)):
        ls = slice_at(i, generation=g)
        ls.save(run_dir / "landscapes" / f"generation-{g:06d}")
        w.log(ls, step)
    w.close()
    slice_at(5).save(run_dir / "final_landscape")
    np.savez(run_dir / "curve.npz", simulated_steps=np.array(tb_steps), best_return=np.array([-3.0, -1.0]))
    summary = {"algo": "cmaes", "env_id": "landscape_gym/InvertedPendulum-v0", "best_return": -1.0}
    (run_dir / "summary.json").write_text(json.dumps(summary))
    config = {"algo": {"name": "cmaes", "sigma0": 0.5}, "seed": 0, "landscape": {"resolution": 3}}
    (run_dir / ".hydra").mkdir()
    (run_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    return {"summary": summary, "config": config}


def test_a_cli_cmaes_run(tmp_path):
    written = make_cmaes_cli_run(tmp_path / "run")
    run = load_run(tmp_path / "run")
    assert run.kind == "cmaes" and run.name == "run"
    assert run.steps.tolist() == [750, 1500]  # the hook's TensorBoard steps, matched in slice order
    assert [s.generation for s in run.snapshots] == [1, 2]
    np.testing.assert_allclose([s.landscape.center_value for s in run.snapshots], [f_at(0), f_at(1)])
    assert run.final is not None and run.final.center_value == pytest.approx(f_at(5))
    np.testing.assert_array_equal(run.curves["best_return"], [-3.0, -1.0])
    assert run.summary == written["summary"] and run.config == written["config"]
    assert "sigma0: 0.5" in run.config_text
    center = run.scalars["landscape/center_value"]
    assert center.steps.tolist() == [750, 1500]
    np.testing.assert_allclose(center.values, [f_at(0), f_at(1)], rtol=1e-6)
    assert center.description == TAG_DESCRIPTIONS["center_value"]
    assert run.event_dirs == (tmp_path / "run" / "tb" / "cmaes_1",)


def test_a_dropin_callback_run_and_its_landscapes_folder(tmp_path):
    tb_run = tmp_path / "tb" / "PPO_1"
    make_dropin_run(tb_run)
    for path in (tb_run, tb_run / "landscapes"):  # the TensorBoard run folder, or the callback's save_dir
        run = load_run(path)
        assert run.kind == "sb3"
        assert run.steps.tolist() == [64, 128]
        assert [s.info["timesteps"] for s in run.snapshots] == [64, 128]
        assert [s.path.name for s in run.snapshots] == ["step-000000064", "step-000000128"]
        assert run.config == {"format": 1, "algorithm": "PPO", "timesteps": 128}  # the last snapshot.json
        np.testing.assert_allclose(run.scalars["landscape/center_value"].values, [f_at(0), f_at(1)], rtol=1e-6)
        np.testing.assert_allclose(run.history["center_value"], [f_at(0), f_at(1)])
        assert run.final is None and run.curves == {} and run.summary == {}
        assert run.event_dirs == (tb_run,)


def test_a_folder_of_runs(tmp_path):
    make_dropin_run(tmp_path / "tb" / "PPO_1")
    make_dropin_run(tmp_path / "tb" / "PPO_2", steps=(32,))
    make_cmaes_cli_run(tmp_path / "sweep" / "0_cmaes")
    assert find_runs(tmp_path) == [tmp_path / "sweep" / "0_cmaes", tmp_path / "tb" / "PPO_1", tmp_path / "tb" / "PPO_2"]
    with pytest.raises(ValueError, match=r"holds 2 runs \(PPO_1, PPO_2\)"):
        load_run(tmp_path / "tb")
    assert find_runs(tmp_path / "tb" / "PPO_2") == [tmp_path / "tb" / "PPO_2"]


def test_a_resumed_run_merges_its_event_files(tmp_path):
    """A resumed run continues in new event files: steps are merged by tag, a step written again keeps the last."""
    d = tmp_path / "tb" / "ppo_1"
    first = LandscapeTensorBoardWriter(d, log_image=False, log_mesh=False)
    for step, value in ((1, 10.0), (2, 20.0)):
        first.scalar("skipped", value, step)
    first.close()
    time.sleep(1.1)  # a second event file (its name holds the time in seconds) written later
    second = LandscapeTensorBoardWriter(d, log_image=False, log_mesh=False)
    for step, value in ((2, 21.0), (3, 30.0)):
        second.scalar("skipped", value, step)
    second.close()
    assert len(list(d.glob("events.out.tfevents.*"))) == 2
    series = run_data._read_scalars([d])["landscape/skipped"]
    assert series.steps.tolist() == [1, 2, 3]
    assert series.values.tolist() == [10.0, 21.0, 30.0]


def test_broken_and_missing_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a folder"):
        load_run(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no run"):
        load_run(tmp_path / "empty")
    make_dropin_run(tmp_path / "run")
    bad = tmp_path / "run" / "landscapes" / "step-000000064" / "landscape.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="landscape"):
        load_run(tmp_path / "run")
    (tmp_path / "run" / "landscapes" / "step-000000064" / "landscape.npz").unlink()  # no longer a snapshot
    (tmp_path / "run" / "landscapes" / "step-000000128" / "snapshot.json").write_text("{truncated")
    with pytest.raises(ValueError, match="snapshot.json"):
        load_run(tmp_path / "run")


def test_load_run_is_exported_lazily():
    assert landscape_gym.load_run is run_data.load_run
    assert landscape_gym.find_runs is run_data.find_runs
    assert {"load_run", "find_runs"} <= set(dir(landscape_gym))
    with pytest.raises(AttributeError):
        _ = landscape_gym.no_such_name


@pytest.mark.slow
def test_a_real_callback_run(tmp_path):
    """A tiny PPO run with the drop-in LandscapeCallback, read back from its TensorBoard run folder."""
    from stable_baselines3 import PPO

    from landscape_gym.callbacks import LandscapeCallback

    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]}, tensorboard_log=str(tmp_path))
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=64, resolution=3, max_steps=20, max_overhead=None)
    model.learn(128, callback=cb)
    (tb_run,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    run = load_run(tb_run)
    assert run.kind == "sb3"
    # the start slice (0), 64 a duplicate of it (PPO not updated yet), the end slice (128)
    assert run.steps.tolist() == [int(p.name.split("-")[1]) for p in cb.snapshots] == [0, 128]
    assert all(s.model is not None and s.model.is_file() for s in run.snapshots)
    # Two records of the same slices, written independently: the TensorBoard events and landscapes.npz.
    np.testing.assert_allclose(run.scalars["landscape/center_value"].values, run.history["center_value"], rtol=1e-6)
    np.testing.assert_allclose([ls.center_value for ls in run.slices], run.history["center_value"])
