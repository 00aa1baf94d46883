"""The MuJoCo study's aggregation (landscape_gym.studies.mujoco, scripts/aggregate_mujoco_study.py) on run folders
written by hand with known numbers, and the spline's knots per second of CMAESConfig / train_cmaes."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from omegaconf import OmegaConf
from PIL import Image

from landscape_gym.cli.config import CMAESConfig
from landscape_gym.studies.mujoco import (
    fig18_conclusion,
    load_sweep,
    method_label,
    normalized_bands,
    study_table,
)

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "aggregate_mujoco_study.py"
CMAES_SEP = {"algo": "cmaes", "variant": "sep", "parameterization": "actions", "n_knots": None,
             "knots_per_second": None, "sigma0": 0.5}


def write_run(sweep: Path, name: str, steps: list[int], best: list[float], *, env: str = "hopper",
              algo: str = "ppo", horizon_s: float = 1.0, seed: int = 0, summary: dict | None = None,
              config: dict | None = None, landscape: bool = False) -> Path:
    """A run folder as a sweep job leaves it: summary.json, curve.npz, and optionally .hydra/config.yaml and a
    final landscape."""
    folder = sweep / name
    folder.mkdir(parents=True)
    env_id = {"hopper": "Hopper-v5", "walker2d": "Walker2d-v5", "humanoid": "Humanoid-v5"}[env]
    doc = {"run": "train", "algo": algo, "env": env, "env_id": env_id, "horizon_s": horizon_s,
           "horizon_steps": int(round(horizon_s * 20)), "seed": seed, "best_return": best[-1],
           "simulated_steps": steps[-1], "seconds": 2.0, **(summary if summary is not None else
                                                              (CMAES_SEP if algo == "cmaes" else {}))}
    doc["algo"] = algo
    (folder / "summary.json").write_text(json.dumps(doc))
    np.savez(folder / "curve.npz", simulated_steps=np.asarray(steps), best_return=np.asarray(best, dtype=float))
    if config is not None:
        (folder / ".hydra").mkdir()
        (folder / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(config)))
    if landscape:
        from landscape_gym.grid.landscape import Landscape
        from landscape_gym.grid.planes import random_plane

        ab = np.linspace(-1.0, 1.0, 5)
        values = -(ab[:, None] ** 2 + 3 * ab[None, :] ** 2) + best[-1]
        Landscape(values, ab, ab, random_plane(np.zeros(6), seed=seed), sense="max", label="return").save(
            folder / "final_landscape")
    return folder


def four_runs(sweep: Path, env: str = "hopper", horizon_s: float = 1.0, scale: float = 1.0, shift: float = 0.0) -> None:
    """Two sep-CMA-ES and two PPO runs whose curves are known (returns = scale x value + shift)."""
    curves = {("cmaes", 0): ([10, 20, 40], [1, 2, 4]), ("cmaes", 1): ([10, 40], [3, 5]),
              ("ppo", 0): ([5, 40], [0, 1]), ("ppo", 1): ([5, 20, 40], [2, 3, 3])}
    for (algo, seed), (steps, best) in curves.items():
        write_run(sweep, f"{env}_{algo}_h{horizon_s}_s{seed}", steps, [scale * b + shift for b in best], env=env,
                  algo=algo, horizon_s=horizon_s, seed=seed)


# Hand-computed: the range is [0, 5]; on the grid 0, 10, 20, 30, 40 the best-so-far values are
# CMA-ES (nan, 1, 2, 2, 4) and (nan, 3, 3, 3, 5), PPO (nan, 0, 0, 0, 1) and (nan, 2, 3, 3, 3).
CMAES_MEAN, CMAES_STD = [np.nan, 0.4, 0.5, 0.5, 0.9], [np.nan, 0.2, 0.1, 0.1, 0.1]
PPO_MEAN, PPO_STD = [np.nan, 0.2, 0.3, 0.3, 0.4], [np.nan, 0.2, 0.3, 0.3, 0.2]


def test_normalized_bands_equal_the_hand_computed_values(tmp_path):
    four_runs(tmp_path)
    bands = normalized_bands(load_sweep(tmp_path), grid_points=5)
    assert list(bands) == ["horizon 1 s"] and list(bands["horizon 1 s"]) == ["sep-CMA-ES, actions", "PPO"]
    cmaes, ppo = bands["horizon 1 s"]["sep-CMA-ES, actions"], bands["horizon 1 s"]["PPO"]
    np.testing.assert_allclose(cmaes.x, [0, 10, 20, 30, 40])
    np.testing.assert_allclose(cmaes.center, CMAES_MEAN)
    np.testing.assert_allclose(cmaes.high - cmaes.center, CMAES_STD)
    np.testing.assert_allclose(ppo.center, PPO_MEAN)
    np.testing.assert_allclose(ppo.center - ppo.low, PPO_STD)
    assert cmaes.n == ppo.n == 2


def test_each_env_and_horizon_is_normalized_over_its_own_runs(tmp_path):
    """Another env with returns 100 x + 1000, and a 5 s horizon with 5 x: the same normalized curves."""
    four_runs(tmp_path)
    four_runs(tmp_path, env="walker2d", scale=100.0, shift=1000.0)
    four_runs(tmp_path, horizon_s=5.0, scale=5.0)
    bands = normalized_bands(load_sweep(tmp_path), grid_points=5)
    assert list(bands) == ["horizon 1 s", "horizon 5 s"]
    both = bands["horizon 1 s"]["sep-CMA-ES, actions"]
    assert both.n == 4  # two seeds of two envs
    np.testing.assert_allclose(both.center, CMAES_MEAN)
    np.testing.assert_allclose(both.high - both.center, CMAES_STD)
    np.testing.assert_allclose(bands["horizon 5 s"]["PPO"].center, PPO_MEAN)


def test_study_table_has_raw_and_normalized_final_returns(tmp_path):
    four_runs(tmp_path)
    rows = {r["method"]: r for r in study_table(load_sweep(tmp_path))}
    assert rows["sep-CMA-ES, actions"]["best_return_mean"] == pytest.approx(4.5)
    assert rows["sep-CMA-ES, actions"]["normalized_mean"] == pytest.approx(0.9)
    assert rows["PPO"]["normalized_std"] == pytest.approx(0.2)
    assert rows["PPO"]["runs"] == 2 and rows["PPO"]["seconds_total"] == pytest.approx(4.0)


@pytest.mark.parametrize("fields, label", [
    ({"algo": "cmaes", "variant": "sep", "parameterization": "actions"}, "sep-CMA-ES, actions"),
    ({"algo": "cmaes", "variant": "full", "parameterization": "spline", "knots_per_second": 4.0},
     "CMA-ES, spline (4 knots/s)"),
    ({"algo": "cmaes", "variant": "sep", "parameterization": "spline", "n_knots": 9}, "sep-CMA-ES, spline (9 knots)"),
    ({"algo": "cmaes"}, "CMA-ES, actions"),
    ({"algo": "ppo"}, "PPO"),
    ({"algo": "sac"}, "SAC"),
])
def test_method_labels(fields, label):
    assert method_label(SimpleNamespace(**fields)) == label


def test_an_older_summary_takes_the_method_from_the_runs_config(tmp_path):
    config = {"algo": {"name": "cmaes", "variant": "sep", "parameterization": "spline", "n_knots": None,
                       "knots_per_second": 4.0}, "landscape": {"blur": 1.0}, "env": {"control_hz": 20.0}}
    write_run(tmp_path, "old", [10, 40], [1.0, 2.0], algo="cmaes", summary={}, config=config)
    (record,) = load_sweep(tmp_path)
    assert record.method == "sep-CMA-ES, spline (4 knots/s)" and record.blur == 1.0 and record.control_hz == 20.0
    assert record.final_landscape is None


def test_a_folder_without_runs_is_refused_naming_it(tmp_path):
    with pytest.raises(ValueError, match="`folder`"):
        load_sweep(tmp_path)


def conclusion_sweep(sweep: Path, cmaes: dict[float, float], ppo: dict[float, float]) -> list:
    """One run per method and horizon whose curve rises from 0 to the given final return."""
    for algo, finals in (("cmaes", cmaes), ("ppo", ppo)):
        for h, final in finals.items():
            write_run(sweep, f"{algo}_{h}", [1, 10], [0.0, final], algo=algo, horizon_s=h)
    return load_sweep(sweep)


def test_the_conclusion_says_the_advantage_grows_when_it_does(tmp_path):
    text = fig18_conclusion(conclusion_sweep(tmp_path, {1: 10, 5: 8, 10: 2}, {1: 5, 5: 10, 10: 10}))
    assert "1 s: sep-CMA-ES, actions 1.00, PPO 0.50" in text and "10 s: sep-CMA-ES, actions 0.20, PPO 1.00" in text
    assert "-0.50 at 1 s, +0.20 at 5 s, +0.80 at 10 s" in text and text.endswith("it grows with the horizon.")


def test_the_conclusion_says_when_the_advantage_does_not_grow(tmp_path):
    text = fig18_conclusion(conclusion_sweep(tmp_path, {1: 5, 5: 10, 10: 10}, {1: 10, 5: 5, 10: 10}))
    assert "+0.50 at 1 s, -0.50 at 5 s, +0.00 at 10 s" in text
    assert text.endswith("it does not grow steadily with the horizon.")


def test_the_conclusion_needs_two_horizons_with_both_kinds_of_method(tmp_path):
    text = fig18_conclusion(conclusion_sweep(tmp_path, {1: 5}, {1: 10, 5: 3}))
    assert "no trend is computed" in text


def aggregate(argv: list[str]) -> None:
    spec = importlib.util.spec_from_file_location("aggregate_mujoco_study", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(argv)


@pytest.mark.parametrize("env, number", [("humanoid", 17), ("hopper", 18)])
def test_the_script_writes_the_figures_at_200_dpi_and_the_summary(tmp_path, env, number):
    sweep = tmp_path / "sweep"
    config = {"landscape": {"blur": 1.0}, "env": {"control_hz": 20.0}}
    for algo in ("cmaes", "ppo"):
        for h in (1.0, 5.0):
            write_run(sweep, f"{env}_{algo}_h{h}_s0", [10, 40], [1.0, 2.0 + h], env=env, algo=algo, horizon_s=h,
                      config=config, landscape=True)
    aggregate([str(sweep), "--out", str(tmp_path / "out")])
    out = tmp_path / "out"
    pngs = sorted(p.name for p in out.glob("*.png"))
    landscape_number = {"humanoid": 25, "hopper": 22}[env]
    assert pngs == sorted([f"fig{number}_best_return.png", f"fig{landscape_number}_landscapes_{env}.png"])
    for name in pngs:
        with Image.open(out / name) as im:
            assert min(im.info["dpi"]) >= 199.5 and 1000 <= im.width <= 6000, (name, im.info, im.size)
    summary = json.loads((out / "study_summary.json").read_text())
    assert summary["figure"] == number and len(summary["runs"]) == 4 and len(summary["table"]) == 4
    assert "per env and horizon" in summary["normalization"] and "horizon" in summary["conclusion"]


# -- knots per second ------------------------------------------------------------------------------------------
def spline(**kw) -> SimpleNamespace:
    return SimpleNamespace(**{"n_knots": None, "knots_per_second": None, "parameterization": "spline", **kw})


@pytest.mark.parametrize("horizon_s, steps, knots", [(1.0, 20, 5), (5.0, 100, 21), (10.0, 200, 41), (20.0, 400, 81),
                                                     (0.1, 2, 2), (0.05, 1, 2)])
def test_knots_per_second_give_one_knot_every_five_steps_at_20_hz(horizon_s, steps, knots):
    assert CMAESConfig.spline_knots(spline(knots_per_second=4.0), horizon_s, steps) == knots


def test_knots_per_second_are_clipped_to_the_horizons_steps():
    assert CMAESConfig.spline_knots(spline(knots_per_second=100.0), 1.0, 20) == 20
    assert CMAESConfig.spline_knots(spline(n_knots=7), 10.0, 200) == 7
    assert CMAESConfig.spline_knots(SimpleNamespace(n_knots=None, knots_per_second=None,
                                                    parameterization="actions"), 1.0, 20) is None


@pytest.mark.parametrize("algo, keys", [
    (spline(n_knots=5, knots_per_second=4.0), ("algo.n_knots", "algo.knots_per_second")),
    (spline(), ("algo.n_knots", "algo.knots_per_second")),
    (SimpleNamespace(n_knots=None, knots_per_second=4.0, parameterization="actions"), ("algo.knots_per_second",)),
    (spline(knots_per_second=0.0), ("algo.knots_per_second",)),
])
def test_contradicting_knot_settings_are_refused_naming_the_keys(algo, keys):
    with pytest.raises(ValueError) as err:
        CMAESConfig.check_knots(algo)
    assert all(f"`{k}`" in str(err.value) for k in keys), str(err.value)


def test_a_spline_run_records_its_knots_and_method_in_the_summary(tmp_path, compose_config):
    from landscape_gym.cli.run import train

    cfg = OmegaConf.to_object(compose_config("config", overrides=[
        "env=pendulum", "algo=cmaes_spline", "horizon_s=2", "total_timesteps=400", "landscape.resolution=3",
        "landscape.slices=1", "landscape.final_resolution=null", "progress=false", "save_model=false"]))
    out = train(cfg, tmp_path / "run")
    assert (out["n_knots"], out["dim"], out["knots_per_second"]) == (9, 9, 4.0)  # 2 s x 4 + 1, 1-D actions
    assert (out["variant"], out["parameterization"], out["sigma0"]) == ("sep", "spline", 0.5)
    assert method_label(SimpleNamespace(**out)) == "sep-CMA-ES, spline (4 knots/s)"


def test_a_spline_run_with_both_knot_settings_is_refused(tmp_path, compose_config):
    from landscape_gym.cli.run import train

    cfg = OmegaConf.to_object(compose_config("config", overrides=[
        "env=pendulum", "algo=cmaes_spline", "algo.n_knots=5", "horizon_s=2", "total_timesteps=400",
        "landscape.final_resolution=null", "progress=false"]))
    with pytest.raises(ValueError, match=r"`algo\.n_knots` and `algo\.knots_per_second`"):
        train(cfg, tmp_path / "run")
