"""The final and offline slices of a run name their centers, and the final figure is a 200-dpi PNG.

A tiny ``landscape-gym`` run of each kind (PPO, CMA-ES) in a subprocess, then ``landscape-gym-slice`` of what it
saved: the slices during training are around the current policy or the CMA-ES mean, the final slice around the
trained policy or the optimum found, an offline slice around its checkpoint.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from landscape_gym.grid.landscape import load_landscape

COMMON = ["env=pendulum", "horizon_s=2", "landscape.resolution=3", "landscape.slices=2", "landscape.final_resolution=5",
          "progress=false"]
PPO = ["total_timesteps=128", "algo.n_steps=64", "algo.batch_size=32", "algo.n_epochs=1",
       "+algo.policy_kwargs.net_arch=[8]"]


def _run(args: list[str], cwd: Path, module: str = "landscape_gym.cli.run") -> None:
    out = subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "HYDRA_FULL_ERROR": "0"})
    assert out.returncode == 0, f"exit {out.returncode}\n{out.stdout}\n{out.stderr[-4000:]}"


def _center(stem: Path) -> str:
    return json.loads(stem.with_name(stem.name + ".json").read_text())["metadata"]["center"]


def _dpi(png: Path) -> float:
    with Image.open(png) as img:
        return round(min(img.info["dpi"]))  # stored in pixels per metre: 200 dpi reads back as 199.9996


@pytest.mark.slow
def test_a_ppo_runs_slices_name_the_policy_and_its_checkpoint(tmp_path):
    run_dir = tmp_path / "ppo"
    _run([*COMMON, *PPO, f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    during = sorted((run_dir / "landscapes").glob("step-*/landscape.json"))
    assert during and {_center(p.with_suffix("")) for p in during} == {"policy"}
    assert _center(run_dir / "final_landscape") == "trained policy"
    assert _dpi(run_dir / "final_landscape.png") >= 200

    _run([str(run_dir / "model.zip"), "--resolution", "3", "--out", str(tmp_path / "offline"), "--no-progress"],
         cwd=tmp_path, module="landscape_gym.cli.slice")
    offline = load_landscape(tmp_path / "offline" / "landscape")
    assert offline.metadata["center"] == "checkpoint" and offline.values.shape == (3, 3)
    assert _dpi(tmp_path / "offline" / "landscape.png") >= 200


@pytest.mark.slow
def test_a_cmaes_runs_slices_name_the_mean_the_optimum_and_its_checkpoint(tmp_path):
    run_dir = tmp_path / "cmaes"
    _run(["algo=cmaes", *COMMON, "total_timesteps=1000", f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    during = sorted((run_dir / "landscapes").glob("generation-*/landscape.json"))
    assert during and {_center(p.with_suffix("")) for p in during} == {"cmaes_mean"}
    assert _center(run_dir / "final_landscape") == "best solution found"  # not the final mean
    assert _dpi(run_dir / "final_landscape.png") >= 200

    _run([str(run_dir / "trajectory.npz"), "--resolution", "3", "--out", str(tmp_path / "offline"), "--no-progress"],
         cwd=tmp_path, module="landscape_gym.cli.slice")
    offline = load_landscape(tmp_path / "offline" / "landscape")
    assert offline.metadata["center"] == "checkpoint" and np.isfinite(offline.values).all()


def test_save_landscape_writes_the_figure_at_200_dpi_with_the_center_named(tmp_path):
    from landscape_gym.analysis.plane_kinds import make_plane
    from landscape_gym.cli.train_common import save_landscape
    from landscape_gym.grid.slicing import take_slice
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    ls = take_slice(f, make_plane("random", f.center), extent=1.0, resolution=5, center_name="optimum").landscape
    npz = save_landscape(ls, tmp_path / "final_landscape", None, "a final slice")
    assert npz == tmp_path / "final_landscape.npz" and _center(tmp_path / "final_landscape") == "optimum"
    png = tmp_path / "final_landscape.png"
    assert _dpi(png) >= 200
    with Image.open(png) as img:
        assert img.size == (2000, 880)  # the 10 x 4.4 in figure at 200 dpi


@pytest.mark.slow
def test_an_offline_slice_of_a_spline_run_with_knots_per_second(tmp_path):
    """The offline slice rebuilds the run's spline from ``algo.knots_per_second`` (not only ``algo.n_knots``)."""
    run_dir = tmp_path / "spline"
    _run(["algo=cmaes_spline", *COMMON, "total_timesteps=1000", f"hydra.run.dir={run_dir}"], cwd=tmp_path)
    knots = json.loads((run_dir / "summary.json").read_text())["n_knots"]
    assert knots == 2 * 4 + 1  # horizon_s=2 at 4 knots per second
    _run([str(run_dir / "trajectory.npz"), "--resolution", "3", "--out", str(tmp_path / "offline"), "--no-progress"],
         cwd=tmp_path, module="landscape_gym.cli.slice")
    offline = load_landscape(tmp_path / "offline" / "landscape")
    assert offline.plane.dim == knots * 1 and np.isfinite(offline.values).all()  # the pendulum: one action
