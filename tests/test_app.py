"""The ``landscape-gym`` command end to end, in a subprocess, with tiny budgets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TINY = ["env=pendulum", "horizon_s=2", "total_timesteps=128", "algo.n_steps=64", "algo.batch_size=32",
        "algo.n_epochs=1", "+algo.policy_kwargs.net_arch=[8]", "landscape.resolution=3", "landscape.slices=2",
        "landscape.final_resolution=5", "progress=false"]


def run(args: list[str], cwd: Path, module: str = "landscape_gym.cli.run",
        check: bool = True) -> subprocess.CompletedProcess:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    out = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True, env=env,
                         timeout=600)
    if check and out.returncode != 0:
        raise AssertionError(f"exit {out.returncode}\nstdout:\n{out.stdout}\nstderr:\n{out.stderr[-4000:]}")
    return out


def tensorboard_tags(folder: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags: set[str] = set()
    for events in folder.rglob("events.out.tfevents.*"):
        acc = EventAccumulator(str(events), size_guidance={"images": 0, "scalars": 0, "tensors": 0})
        acc.Reload()
        found = acc.Tags()
        tags |= set(found["scalars"]) | set(found["images"]) | set(found["tensors"])
    return tags


def check_run_dir(run_dir: Path, algo: str, min_slices: int = 2) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["algo"] == algo and summary["landscape_slices"] >= min_slices
    for name in ("curve.npz", "final_landscape.npz", "final_landscape.json", "final_landscape.png",
                 ".hydra/config.yaml", ".hydra/resolved_config.yaml"):
        assert (run_dir / name).exists(), name
    assert (run_dir / ("trajectory.npz" if algo == "cmaes" else "model.zip")).exists()
    assert list((run_dir / "landscapes").glob("*/landscape.npz")) or list((run_dir / "landscapes").glob("*.npz"))
    tags = tensorboard_tags(run_dir / "tb")
    assert {"Landscape/slice", "Landscape/slice_final", "landscape/center_value", "landscape/kappa_2d",
            "charts/best_return"} <= tags, tags
    assert not any(t.startswith("landscape/final/") for t in tags), tags  # the final numbers: one table, no charts
    results = tensorboard_tags(run_dir / "tb" / f"{algo}_1" / "hparams")  # the HParams tab's metrics
    assert {"result/best_return", "result/final_center_value"} <= results, results
    assert {"landscape/roughness", "landscape/local_optima_blurred"} <= tags, tags  # the grid's health, always
    assert (run_dir / "landscapes" / "path.npz").exists()  # landscape.path is on by default
    if algo == "cmaes":  # a mean per generation: the path moves, so both planes and the line are drawn
        assert {"Landscape/slice_path", "Landscape/slice_path_random", "Landscape/slice_path_line"} <= tags, tags


@pytest.mark.slow
def test_single_run_writes_results_and_tensorboard_landscapes(tmp_path):
    run_dir = tmp_path / "run"
    out = run([*TINY, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    check_run_dir(run_dir, "ppo")
    assert f"tensorboard --logdir {run_dir}" in out.stdout
    log = (run_dir / "app.log").read_text()  # the last lines go to the log too, time-stamped
    assert "landscape-gym: done in" in log and f"tensorboard --logdir {run_dir}" in log
    # The offline slice of the saved model, finer than the run's.
    sliced = run([str(run_dir / "model.zip"), "--resolution", "5", "--out", str(tmp_path / "offline"),
                  "--no-progress"], cwd=tmp_path, module="landscape_gym.cli.slice")
    assert (tmp_path / "offline" / "landscape.png").exists(), sliced.stdout
    from landscape_gym.grid.landscape import load_landscape

    assert load_landscape(tmp_path / "offline" / "landscape").values.shape == (5, 5)


@pytest.mark.slow
def test_multirun_with_two_joblib_jobs(tmp_path):
    sweep = tmp_path / "sweep"
    common = [a for a in TINY if not a.startswith(("algo.", "+algo.", "total_timesteps"))]
    out = run(["-m", "hydra/launcher=local2", "algo=ppo,cmaes", *common, "total_timesteps=1000", "+budgets.ppo=128",
               f"hydra.sweep.dir={sweep}"], cwd=tmp_path)
    dirs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert len(dirs) == 2, (dirs, out.stdout)
    for d in dirs:
        # PPO's one rollout of SB3's n_steps=2048 covers both slices' steps (64, 128): its parameters are the
        # same at both, and the callback does not slice an unchanged policy twice.
        algo = json.loads((d / "summary.json").read_text())["algo"]
        check_run_dir(d, algo, min_slices=1 if algo == "ppo" else 2)
    assert "n_jobs=2" in out.stdout + out.stderr
    # The sweep's table: summary.csv, one row per job, and printed at the end.
    import csv

    rows = list(csv.DictReader((sweep / "summary.csv").open()))
    assert sorted(r["algo"] for r in rows) == ["cmaes", "ppo"] and all(r["status"] == "done" for r in rows)
    assert [r["job"] for r in rows] == [d.name for d in dirs]
    for r in rows:
        summary = json.loads((sweep / r["job"] / "summary.json").read_text())
        assert int(r["simulated_steps"]) == summary["simulated_steps"]
        assert float(r["best_return"]) == pytest.approx(summary["best_return"], rel=1e-4)
    assert "landscape-gym: sweep of 2 jobs" in out.stdout and str(sweep / "summary.csv") in out.stdout
    assert f"tensorboard --logdir {sweep}" in out.stdout
    # Run folders named algo_env_horizon_seed first (TensorBoard's run list shows a name's start), the job last.
    for r in rows:
        assert r["job"].startswith(f"{r['algo']}_") and r["job"].endswith(("_s0_0", "_s0_1")), r["job"]
    # The offline slice of CMA-ES's best trajectory.
    (trajectory,) = sweep.glob("*/trajectory.npz")
    run([str(trajectory), "--resolution", "5", "--out", str(tmp_path / "offline"), "--no-progress"], cwd=tmp_path,
        module="landscape_gym.cli.slice")
    assert (tmp_path / "offline" / "landscape.npz").exists()


def test_a_wrong_key_fails_before_training_with_a_message_naming_it(tmp_path):
    out = run(["algo.lerning_rate=1", f"hydra.run.dir={tmp_path / 'never'}"], cwd=tmp_path, check=False)
    assert out.returncode != 0 and "lerning_rate" in out.stderr
    assert not (tmp_path / "never").exists()


def test_a_wrong_value_fails_with_a_message_naming_the_key(tmp_path):
    out = run(["algo=cmaes", "algo.variant=ful", f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, check=False)
    assert out.returncode != 0 and "algo.variant" in out.stderr and "ful" in out.stderr
    assert not (tmp_path / "run" / "summary.json").exists()


@pytest.mark.slow
def test_configs_ship_in_the_wheel(tmp_path, wheel_site):
    site = wheel_site
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", "experiment=mujoco_smoke", "--cfg", "job"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, check=True)
    assert "id: Hopper-v5" in out.stdout and "ppo: 4096" in out.stdout
    probe = "import landscape_gym.conf as c; print(c.__file__)"
    where = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                           check=True).stdout.strip()
    assert Path(where).is_relative_to(site) and (Path(where).parent / "algo" / "sac.yaml").exists()


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["a2c", "td3", "ddpg"])
def test_the_other_sb3_algorithms_train_with_landscapes(tmp_path, algo):
    run_dir = tmp_path / "run"
    budget = {"a2c": ["algo.n_steps=16"], "td3": ["algo.learning_starts=32", "algo.batch_size=32"],
              "ddpg": ["algo.learning_starts=32", "algo.batch_size=32"]}[algo]
    tiny = [a for a in TINY if not a.startswith(("algo.", "+algo."))]
    run([f"algo={algo}", *budget, *tiny, "+algo.policy_kwargs.net_arch=[8]", f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    check_run_dir(run_dir, algo)


@pytest.mark.slow
def test_a_generic_env_is_named_by_its_id_with_its_own_horizon_and_progress_does_not_flood(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "env=gym", "env.id=Pendulum-v1", "horizon_s=null", "total_timesteps=2048", "algo.n_steps=256",
            "algo.batch_size=64", "algo.n_epochs=1", "+algo.policy_kwargs.net_arch=[8]", "landscape.resolution=3",
            "landscape.slices=2", "landscape.final_resolution=null", "progress=true", f"hydra.sweep.dir={sweep}"]
    out = run(args, cwd=tmp_path)
    (job,) = [d for d in sweep.iterdir() if d.is_dir()]
    assert job.name == "ppo_Pendulum-v1_h200steps_s0_0"  # the id and the registered time limit, not "gym", "hNone"
    summary = json.loads((job / "summary.json").read_text())
    assert summary["horizon_steps"] == 200 and summary["env"] == "Pendulum-v1"
    assert "horizon 200 steps" in out.stdout
    # Redirected output: no bar redrawn at every step, one line per tenth of the budget instead.
    progress = [line for line in out.stdout.splitlines() if line.startswith("PPO on Pendulum-v1: ")]
    assert [line.split()[3] for line in progress] == [f"{p}%" for p in range(10, 101, 10)], progress
    assert len(out.stdout) + len(out.stderr) < 20_000, (len(out.stdout), len(out.stderr))
    assert "\r" not in out.stderr


def test_mujoco_settotalmass_notice_is_filtered_once_and_other_mujoco_warnings_still_show(tmp_path):
    code = (
        "import warnings, mujoco, numpy as np\n"
        "from landscape_gym.cli.console import quiet_third_party_noise\n"
        "quiet_third_party_noise(); quiet_third_party_noise()\n"
        "import gymnasium as gym\n"
        "envs = [gym.make('HalfCheetah-v5') for _ in range(3)]\n"
        "u = envs[0].unwrapped\n"
        "u.data.qpos[0] = np.nan\n"
        "mujoco.mj_checkPos(u.model, u.data)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "settotalmass" not in out.stdout + out.stderr
    assert "MujocoWarning: Nan, Inf or huge value in QPOS" in out.stderr
    bare = subprocess.run([sys.executable, "-c", "import gymnasium as gym; gym.make('HalfCheetah-v5')"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert "settotalmass" in bare.stdout + bare.stderr  # what the filter removes is there without it
