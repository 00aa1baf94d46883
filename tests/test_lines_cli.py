"""``landscape-gym-lines``: checkpoint interpolation and gradient lines of saved checkpoints, with their cliffs.

The checkpoints are made here in seconds: a run folder of a tiny PPO on Pendulum-v1 (net_arch=[8], 64 steps; its
``.hydra/`` holds only what ``landscape-gym-slice`` reads: the overrides), a drop-in callback snapshot folder, and a
pendulum CMA-ES run folder with two action sequences. The lines' values are checked against the objective
evaluated directly at the checkpoints.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.analysis.lines import Line
from landscape_gym.cli.lines import gradient_of, main
from landscape_gym.cli.slice import Checkpoint, open_checkpoint
from landscape_gym.objectives.base import Objective
from tests.conftest import run_command

PPO_RUN = ["env=gym", "env.id=Pendulum-v1", "horizon_steps=16", "+algo.policy_kwargs.net_arch=[8]"]
CMAES_RUN = ["env=pendulum", "algo=cmaes", "horizon_s=1"]  # 10 steps of 0.1 s, one torque: d = 10


def fake_run(folder: Path, overrides: list[str]) -> Path:
    """A run folder as far as the offline commands read it: ``.hydra/config.yaml`` and ``overrides.yaml``."""
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "config.yaml").write_text("{}\n")
    (folder / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    return folder


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    """A PPO run folder: ``landscapes/step-000000064/model.zip`` and the final ``model.zip`` 64 steps later."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    run = fake_run(tmp_path_factory.mktemp("ppo") / "run", PPO_RUN)
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    model.learn(64)
    (run / "landscapes" / "step-000000064").mkdir(parents=True)
    model.save(run / "landscapes" / "step-000000064" / "model.zip")
    model.learn(64, reset_num_timesteps=False)
    model.save(run / "model.zip")
    return run


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory) -> Path:
    """A drop-in LandscapeCallback snapshot folder (model.zip + snapshot.json, no .hydra/) of a tiny PPO."""
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.callbacks.snapshot import save_snapshot, snapshot_document

    torch.set_num_threads(1)
    folder = tmp_path_factory.mktemp("snap") / "step-000000064"
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    model.learn(64)
    doc = snapshot_document("PPO", 64, "Pendulum-v1", resolution=(3, 3), extent=1.0, normalization="filter",
                            bias="zero", seed=0, n_episodes=1, deterministic=True, max_steps=16)
    save_snapshot(folder, np.zeros(3), doc, model=model)
    return folder


@pytest.fixture(scope="module")
def cmaes_run(tmp_path_factory) -> Path:
    """A pendulum CMA-ES run folder with two action sequences of 10 steps and one of 7 (another horizon)."""
    run = fake_run(tmp_path_factory.mktemp("cmaes") / "run", CMAES_RUN)
    np.savez(run / "trajectory.npz", x=np.linspace(-0.5, 0.5, 10), horizon_steps=10)
    np.savez(run / "later.npz", x=np.linspace(0.3, -0.2, 10), horizon_steps=10)
    np.savez(run / "short.npz", x=np.zeros(7), horizon_steps=7)
    return run


def run_main(argv: list[str], capsys) -> tuple[int, str, str]:
    return run_command(main, argv, capsys)


def direct(checkpoint: Path, points: list[np.ndarray]) -> np.ndarray:
    """The objective of ``checkpoint`` (opened afresh) at ``points``, one call."""
    with open_checkpoint(checkpoint) as ck:
        return ck.objective(np.stack(points))


def saved_line(out: Path) -> Line:
    line = Line.from_dict(json.loads((out / "line.json").read_text()))
    with np.load(out / "line.npz") as z:
        np.testing.assert_array_equal(z["t"], line.t)
        np.testing.assert_array_equal(z["values"], line.values)
    assert (out / "line.png").stat().st_size > 10_000
    return line


def test_interpolating_two_checkpoints_of_a_ppo_run_ends_on_their_values(ppo_run, tmp_path, capsys):
    a, b = ppo_run / "landscapes" / "step-000000064" / "model.zip", ppo_run / "model.zip"
    code, out, err = run_main(["interpolate", str(a), str(b), "--n", "5", "--extend", "0.5", "--no-progress",
                               "--out", str(tmp_path / "line")], capsys)
    assert code == 0, err
    line = saved_line(tmp_path / "line")
    assert line.kind == "interpolation" and line.t[0] == -0.5 and line.t[-1] == 1.5 and {0.0, 1.0} <= set(line.t)
    with open_checkpoint(b) as ck_b:
        theta_b = ck_b.objective.center
    np.testing.assert_array_equal(line.points([1.0])[0], theta_b)
    at_a, at_b = direct(a, [line.origin, theta_b])
    np.testing.assert_allclose([line.value_at(0.0), line.value_at(1.0)], [at_a, at_b], rtol=1e-9)
    assert "mean return from step-000000064/model.zip (t = 0) to run/model.zip (t = 1)" in out
    assert "cliffs (" in out and f"line: {tmp_path / 'line' / 'line.npz'}" in out
    assert line.metadata["cliff_criteria"] == {"drop_fraction": 0.5, "range_fraction": 0.25, "baseline": "auto"}


def test_the_gradient_line_of_a_snapshot_starts_at_the_checkpoints_value(snapshot, capsys):
    code, out, err = run_main(["gradient", str(snapshot), "--n", "6", "--extent", "0.5", "--no-progress",
                               "--drop-fraction", "0.6", "--baseline", "worst"], capsys)
    assert code == 0, err
    line = saved_line(snapshot / "gradient_line_model")
    assert line.kind == "gradient" and line.t[0] == 0.0 and line.t[-1] == 0.5 and line.metadata["gradient_norm"] > 0
    assert np.isclose(np.linalg.norm(line.direction), 1.0)
    (at_x,) = direct(snapshot, [line.origin])
    np.testing.assert_allclose(line.values[0], at_x, rtol=1e-9)
    assert "along the normalized gradient from step-000000064/model.zip" in out and "baseline worst" in out
    assert line.metadata["cliff_criteria"]["drop_fraction"] == 0.6


def test_the_gradient_line_reaches_as_far_as_the_runs_slices_by_default(snapshot, tmp_path, capsys):
    from landscape_gym.analysis.plane_kinds import make_plane

    code, _, err = run_main(["gradient", str(snapshot / "model.zip"), "--n", "3", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    with open_checkpoint(snapshot) as ck:
        plane = make_plane("random", ck.objective.center, objective=ck.objective, seed=0, normalization="filter")
        reach = np.linalg.norm(plane.u)
    assert np.isclose(saved_line(tmp_path).t[-1], 1.0 * reach)  # the snapshot's extent 1.0


def test_lines_of_a_pendulum_trajectory_run(cmaes_run, tmp_path, capsys):
    a, b = cmaes_run / "trajectory.npz", cmaes_run / "later.npz"
    code, _, err = run_main(["interpolate", str(a), str(b), "--n", "3", "--extend", "0", "--out",
                             str(tmp_path / "i")], capsys)
    assert code == 0, err
    line = saved_line(tmp_path / "i")
    with np.load(b) as z:
        theta_b = z["x"]
    np.testing.assert_allclose(line.values[[0, -1]], direct(a, [np.linspace(-0.5, 0.5, 10), theta_b]), rtol=1e-12)
    code, _, err = run_main(["gradient", str(a), "horizon_s=1", "--n", "4", "--out", str(tmp_path / "g")], capsys)
    assert code == 0, err
    grad = saved_line(tmp_path / "g")
    assert grad.t[-1] == 1.0  # unit directions, the run's extent 1.0
    np.testing.assert_allclose(grad.values[0], direct(a, [grad.origin])[0], rtol=1e-12)


def test_interpolating_checkpoints_of_different_sizes_is_refused_naming_both(cmaes_run, capsys):
    a, short = cmaes_run / "trajectory.npz", cmaes_run / "short.npz"
    code, _, err = run_main(["interpolate", str(a), str(short)], capsys)
    assert code == 1 and err.startswith("landscape-gym-lines: error: ") and err.count("\n") == 1, err
    assert "7 parameters" in err and "has 10" in err and "short.npz" in err and str(a) in err, err


class Ledge(Objective):
    """A reward that rises along x0 and falls by 10 where x0 passes 1: a cliff for the gradient line to find."""

    def __init__(self) -> None:
        super().__init__(dim=3, center=np.zeros(3), sense="max", name="ledge", label="reward")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return 1.0 + X[:, 0] + 10.0 * (X[:, 0] < 1.0)

    def close(self) -> None:
        pass


def test_a_cliff_on_a_synthetic_ledge_is_found_saved_and_printed(tmp_path):
    ck = Checkpoint(path=tmp_path / "ledge.npz", objective=Ledge(), kind="trajectory", algorithm="cmaes",
                    title="a synthetic ledge", extent=1.0, seed=0, normalization="unit")
    result = gradient_of(ck, out=tmp_path / "out", n=21, extent=2.0)
    (cliff,) = result.cliffs
    assert cliff.t_before < 1.0 <= cliff.t_after and cliff.drop > 9 and cliff.baseline == "zero"
    text = "\n".join(result.describe())
    assert "cliffs (a drop to <= 0.5 of the value, by more than 0.25 of the range, baseline auto: zero): 1" in text
    assert f"t = {cliff.t:.4g} (between {cliff.t_before:.4g} and {cliff.t_after:.4g}): " in text
    assert f"drop {cliff.drop:.6g}" in text
    saved = saved_line(tmp_path / "out")
    assert saved.metadata["cliffs"][0]["t_after"] == cliff.t_after
    assert [c.index for c in saved.cliffs()] == [cliff.index]


@pytest.mark.parametrize("argv, key", [(["--n", "1"], "--n"), (["--drop-fraction", "2"], "--drop-fraction"),
                                       (["--range-fraction", "1"], "--range-fraction"), (["--extent", "0"], "--extent"),
                                       (["--episodes", "0"], "--episodes"), (["--seed", "-1"], "--seed")])
def test_a_bad_option_is_one_line_naming_it(snapshot, capsys, argv, key):
    code, _, err = run_main(["gradient", str(snapshot), *argv], capsys)
    assert code == 1 and f"`{key}`" in err and err.count("\n") == 1, err


def test_argparse_names_a_bad_choice_a_missing_checkpoint_and_a_bad_command(snapshot, capsys):
    code, _, err = run_main(["gradient", str(snapshot), "--baseline", "median"], capsys)
    assert code == 1 and "argument --baseline" in err and err.count("\n") == 1, err  # one line, no usage
    code, _, err = run_main(["interpolate", str(snapshot)], capsys)
    assert code == 1 and "the following arguments are required: b (" in err and err.count("\n") == 1, err
    code, _, err = run_main(["interpolat", str(snapshot)], capsys)
    assert code == 1 and "argument command: invalid choice: 'interpolat'" in err and err.count("\n") == 1, err
    code, _, err = run_main(["gradient", str(snapshot / "nothing.zip")], capsys)
    assert code == 1 and "no checkpoint at" in err, err


def test_help_lists_the_commands_and_their_options(capsys):
    code, out, _ = run_main(["--help"], capsys)
    assert code == 0 and "interpolate" in out and "gradient" in out
    code, out, _ = run_main(["gradient", "--help"], capsys)
    assert code == 0 and all(k in out for k in ("--drop-fraction", "--range-fraction", "--baseline", "--extent",
                                                  "--no-progress"))
    code, out, _ = run_main(["interpolate", "--help"], capsys)
    assert code == 0 and "--extend" in out


def test_the_progress_bar_counts_the_points_and_changes_no_value(tmp_path, capsys):
    ck = Checkpoint(path=tmp_path / "ledge.npz", objective=Ledge(), kind="trajectory", algorithm="cmaes",
                    title="a synthetic ledge", extent=1.0, seed=0, normalization="unit")
    quiet = gradient_of(ck, out=tmp_path / "quiet", n=11, extent=2.0)
    shown = gradient_of(ck, out=tmp_path / "shown", n=11, extent=2.0, progress=True)
    np.testing.assert_array_equal(quiet.line.values, shown.line.values)
    assert "gradient line" in capsys.readouterr().err  # tqdm's bar, on stderr
