"""The Slurm launcher (hydra-submitit-launcher): its config composes for a real cluster, and a sweep runs through
submitit's local executor, the same job submission as on Slurm with local processes instead of Slurm jobs."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")

# A sweep of two tiny jobs (as tests/test_app.py's): PPO and CMA-ES on the pendulum, 3 x 3 slices.
TINY_SWEEP = ["algo=ppo,cmaes", "env=pendulum", "horizon_s=2", "total_timesteps=1000", "+budgets.ppo=128",
              "landscape.resolution=3", "landscape.slices=2", "landscape.final_resolution=5", "progress=false"]


def test_the_slurm_launcher_composes_with_its_resources():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from landscape_gym.cli.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
            cfg = compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=cpu"],
                          return_hydra_config=True)
    finally:
        GlobalHydra.instance().clear()
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.cpus_per_task, launcher.mem_gb, launcher.timeout_min) == ("cpu", 1, 4, 240)
    # A job that Slurm stops at its time limit (or preempts) is requeued and resumes from its last checkpoint.
    assert launcher.max_num_timeout == 3
    folder = launcher.submitit_folder  # submitit's files go into the sweep folder
    assert folder.startswith("outputs/multirun/") and folder.endswith("/.submitit/%j")


@pytest.mark.slow
def test_a_sweep_through_submitit_local_finishes_both_jobs(tmp_path):
    sweep = tmp_path / "sweep"
    out = subprocess.run([sys.executable, "-m", "landscape_gym.cli.run", "-m", "hydra/launcher=submitit_local",
                          "hydra.launcher.timeout_min=5", *TINY_SWEEP, f"hydra.sweep.dir={sweep}"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Submitit 'local' sweep output dir" in out.stdout + out.stderr
    rows = list(csv.DictReader((sweep / "summary.csv").open()))
    assert sorted(r["algo"] for r in rows) == ["cmaes", "ppo"] and all(r["status"] == "done" for r in rows), rows
    for r in rows:
        summary = json.loads((sweep / r["job"] / "summary.json").read_text())
        assert summary["algo"] == r["algo"] and (sweep / r["job"] / "final_landscape.npz").exists()
    # submitit's own files: one folder per job, with its output and its pickled result.
    logs = sorted((sweep / ".submitit").glob("*/*_log.out"))
    assert len(logs) == 2 and len(list((sweep / ".submitit").glob("*/*_result.pkl"))) == 2, logs
    assert any("landscape-gym: done in" in p.read_text() for p in logs)
