"""Slices on the plane of the Hessian's extreme eigenvectors: ``landscape-gym-slice --plane hessian`` and
``landscape.plane=hessian``, and the config fields ``landscape.plane``, ``health`` and ``path`` reaching the app.

The checkpoints are the fast ones of ``tests/test_lines_cli.py`` (a callback snapshot folder of a tiny PPO, a
pendulum CMA-ES run folder); the objectives' Hessians come from finite differences (neither is a TorchObjective).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.analysis.curvature import CurvatureWarning
from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.cli.slice import main
from landscape_gym.cli.train_common import hessian_text, slice_plane
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.grid.slicing import take_slice
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from tests.conftest import run_command
from tests.test_lines_cli import cmaes_run, snapshot  # noqa: F401  (fixtures)


def slice_main(argv: list[str], capsys) -> tuple[int, str, str]:
    return run_command(main, argv, capsys)


def test_a_slice_on_the_hessian_plane_of_a_quadratic_shows_its_kappa():
    f = IllConditionedQuadratic(dim=6, k=1, eps=0.01)  # λ = 2 along x0, 0.02 across
    plane, meta = slice_plane(f, "hessian", seed=0, normalization="unit")
    ls = take_slice(f, plane, extent=1.0, resolution=5, center_name="optimum", metadata=meta).landscape
    h = ls.metadata["hessian"]
    assert meta == {"hessian": h}
    assert ls.plane.kind == "eigenvector" and abs(ls.plane.u[0]) == pytest.approx(1.0)
    assert h["eigenvalue_u"] == pytest.approx(2.0) and h["eigenvalue_v"] == pytest.approx(0.02)
    assert h["kappa"] == pytest.approx(100.0) and h["kappa_kind"] == "condition_number" and h["resolvable"]
    assert h["warnings"] == [] and ls.alpha[-1] == 1.0
    assert hessian_text(h).startswith("Hessian plane: λ_u = 2, λ_v = 0.02, κ ≈ 100 (condition number), resolved")
    random, meta = slice_plane(f, "random", seed=0, normalization="unit")
    assert random.kind == "random" and meta == {}
    np.testing.assert_array_equal(random.u, make_plane("random", f.center, objective=f, seed=0).u)


def test_slice_plane_around_a_given_center():
    # a cost whose Hessian depends on where it is taken: f = sum(x^4) has H = diag(12 x^2)
    class Quartic(Objective):
        def __init__(self) -> None:
            super().__init__(dim=3, center=np.zeros(3), sense="min", name="quartic", label="cost")

        def _evaluate(self, X: np.ndarray) -> np.ndarray:
            return (X**4).sum(axis=1)

    point = np.array([1.0, 0.5, 0.25])  # H = diag(12, 3, 0.75): κ = 16 at the point, 0/0 at the origin
    plane, meta = slice_plane(Quartic(), "hessian", center=point, seed=0, normalization="unit")
    np.testing.assert_array_equal(plane.center, point)
    assert meta["hessian"]["kappa"] == pytest.approx(16.0, rel=1e-4)
    ls = take_slice(Quartic(), plane, extent=0.1, resolution=3, center_name="optimum", metadata=meta).landscape
    assert ls.center_value == pytest.approx(float((point**4).sum()))
    random, _ = slice_plane(Quartic(), "random", center=point, seed=0, normalization="unit")
    np.testing.assert_array_equal(random.center, point)


def test_the_extent_of_a_hessian_slice_is_a_distance_along_unit_eigenvectors():
    f = IllConditionedQuadratic(dim=6, k=1, eps=0.01)
    plane, meta = slice_plane(f, "hessian", seed=0, normalization="mean_length")
    ls = take_slice(f, plane, extent=0.5, resolution=3, center_name="optimum", metadata=meta).landscape
    assert ls.alpha[-1] == 0.5 and np.linalg.norm(ls.plane.u) == pytest.approx(1.0)
    assert np.linalg.norm(ls.plane.v) == pytest.approx(1.0)


class Noisy(Objective):
    """A black-box quadratic with fresh noise at every point: its finite differences measure noise."""

    def __init__(self) -> None:
        super().__init__(dim=4, center=np.zeros(4), sense="min", name="noisy", label="cost")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return (X**2).sum(axis=1) + np.random.default_rng().normal(0, 1e-3, len(X))


def test_a_curvature_warning_goes_to_warn_and_into_the_metadata():
    seen: list[str] = []
    _, meta = slice_plane(Noisy(), "hessian", seed=0, normalization="unit", warn=seen.append)
    assert seen and seen == meta["hessian"]["warnings"] and "not repeatable" in " ".join(seen)
    with warnings.catch_warnings(record=True) as caught:  # no `warn`: warnings of their own
        warnings.simplefilter("always")
        slice_plane(Noisy(), "hessian", seed=0, normalization="unit")
    assert caught and all(w.category is CurvatureWarning for w in caught)
    assert any("not repeatable" in str(w.message) for w in caught)


def test_slice_plane_refuses_an_unknown_plane():
    with pytest.raises(ValueError, match="`plane` should be one of"):
        slice_plane(IllConditionedQuadratic(dim=3), "pca", seed=0, normalization="unit")


def test_slice_of_a_ppo_snapshot_on_its_hessian_plane(snapshot, tmp_path, capsys):  # noqa: F811
    code, out, err = slice_main([str(snapshot), "--plane", "hessian", "--resolution", "3", "--no-progress",
                                 "--hessian-tol", "1e-3", "--out", str(tmp_path)], capsys)
    assert code == 0, err
    ls = load_landscape(tmp_path / "landscape")
    h = ls.metadata["hessian"]
    assert ls.plane.kind == "eigenvector" and ls.metadata["center"] == "checkpoint" and np.isfinite(ls.values).all()
    assert h["method"] == "fd" and np.isfinite([h["eigenvalue_u"], h["eigenvalue_v"]]).all()
    assert abs(h["eigenvalue_u"]) >= abs(h["eigenvalue_v"]) and ls.alpha[-1] == 1.0  # the snapshot's extent
    assert hessian_text(h) in out and out.startswith("Hessian plane: λ_u = ")
    assert ls.plane.info["eigenpairs"]["kappa"] == h["kappa"]
    assert json.loads((tmp_path / "landscape.json").read_text())["plane"]["kind"] == "eigenvector"


def test_diagnostics_panels_on_request(snapshot, tmp_path, capsys):  # noqa: F811
    from PIL import Image

    code, _, err = slice_main([str(snapshot), "--resolution", "3", "--no-progress", "--out", str(tmp_path / "plain")],
                              capsys)
    assert code == 0, err
    assert not (tmp_path / "plain" / "landscape_diagnostics.png").exists()  # only on request
    code, _, err = slice_main([str(snapshot), "--resolution", "3", "--no-progress", "--diagnostics",
                               "--out", str(tmp_path / "diag")], capsys)
    assert code == 0, err
    png = tmp_path / "diag" / "landscape_diagnostics.png"
    with Image.open(png) as im:
        assert im.info["dpi"][0] == pytest.approx(200, abs=1) and im.size[0] > 2 * im.size[1]  # 4 panels in a row
    assert set(load_landscape(tmp_path / "diag" / "landscape").diagnostics) >= {"length", "terminated", "stderr"}


def test_slice_of_a_trajectory_on_its_hessian_plane(cmaes_run, tmp_path, capsys):  # noqa: F811
    code, out, err = slice_main([str(cmaes_run / "trajectory.npz"), "--plane", "hessian", "--resolution", "3",
                                 "--out", str(tmp_path)], capsys)
    assert code == 0, err
    h = load_landscape(tmp_path / "landscape").metadata["hessian"]
    assert h["resolvable"] and h["solver"] == "dense" and "resolved" in out
    code, _, err = slice_main([str(cmaes_run / "trajectory.npz"), "--resolution", "3", "--out", str(tmp_path / "r")],
                              capsys)
    assert code == 0 and "hessian" not in load_landscape(tmp_path / "r" / "landscape").metadata, err


def test_a_curvature_warning_is_printed_by_the_command(cmaes_run, tmp_path, capsys, monkeypatch):  # noqa: F811
    import landscape_gym.analysis.curvature as curvature

    real = curvature.hessian_plane

    def warning_plane(*args, **kwargs):
        warnings.warn("top_eigenpairs on test: eigenvalue 1 is not resolved", CurvatureWarning, stacklevel=2)
        return real(*args, **kwargs)

    monkeypatch.setattr(curvature, "hessian_plane", warning_plane)
    code, out, err = slice_main([str(cmaes_run / "trajectory.npz"), "--plane", "hessian", "--resolution", "3",
                                 "--out", str(tmp_path)], capsys)
    assert code == 0 and "landscape-gym-slice: warning: top_eigenpairs on test: eigenvalue 1" in err, err
    assert load_landscape(tmp_path / "landscape").metadata["hessian"]["warnings"] == [
        "top_eigenpairs on test: eigenvalue 1 is not resolved"]


@pytest.mark.parametrize("argv, key", [(["--hessian-maxiter", "0"], "--hessian-maxiter"),
                                       (["--hessian-tol", "-1"], "--hessian-tol")])
def test_slice_refuses_bad_hessian_options_naming_them(snapshot, capsys, argv, key):  # noqa: F811
    code, _, err = slice_main([str(snapshot), "--plane", "hessian", *argv], capsys)
    assert code == 1 and f"`{key}`" in err and err.count("\n") == 1, err
    code, _, err = slice_main([str(snapshot), "--plane", "eigen"], capsys)
    assert code == 1 and err == ("landscape-gym-slice: error: argument --plane: invalid choice: 'eigen' (choose from "
                                 "'random', 'hessian') (--help lists the options)\n"), err


# -- the config fields and where they go ---------------------------------------------------------------------------
def test_the_landscape_fields_compose_validate_and_refuse_bad_values(compose_config):
    from hydra.errors import ConfigCompositionException

    from landscape_gym.cli.config import validate

    cfg = compose_config("config")
    assert (cfg.landscape.plane, list(cfg.landscape.health), cfg.landscape.path) == ("random", [], True)
    cfg = compose_config("config", overrides=["landscape.plane=hessian", "landscape.health=[gradient_line,curvature]",
                                              "landscape.path=false"])
    validate(cfg)
    assert cfg.landscape.plane == "hessian" and not cfg.landscape.path
    assert compose_config("config", overrides=["landscape=off"]).landscape.path is False
    with pytest.raises(ConfigCompositionException) as info:
        compose_config("config", overrides=["landscape.plane=pca"])
    assert "Invalid value 'pca', expected one of [random, hessian]" in str(info.value.__cause__), info.value
    for bad in ("[roughness]", "[curvature,curvature]"):
        with pytest.raises(ValueError, match=r"`landscape.health` should be a list of distinct probes out of "
                                             r"\['gradient_line', 'curvature'\]"):
            validate(compose_config("config", overrides=[f"landscape.health={bad}"]))


def tiny_cfg(compose_config, *overrides: str):
    from omegaconf import OmegaConf

    return OmegaConf.to_object(compose_config("config", overrides=[
        "env=gym", "env.id=Pendulum-v1", "horizon_steps=16", "+algo.policy_kwargs.net_arch=[8]",
        "landscape.final_resolution=3", "progress=false", *overrides]))


def test_the_sb3_callback_gets_plane_health_and_path(compose_config, monkeypatch, tmp_path):
    import landscape_gym.callbacks as callbacks
    from landscape_gym.cli.train_sb3 import _landscape_callback

    got: dict = {}

    class Recorder:
        def __init__(self, eval_env, **kwargs):
            got.update(kwargs)

    monkeypatch.setattr(callbacks, "LandscapeCallback", Recorder)
    cfg = tiny_cfg(compose_config, "landscape.plane=hessian", "landscape.health=[curvature]", "landscape.path=false")
    _landscape_callback(cfg, None, 16, tmp_path, {})
    assert (got["directions"], got["health"], got["path"]) == ("hessian", ("curvature",), False)
    assert type(got["directions"]) is str and all(type(h) is str for h in got["health"])


def test_the_final_slice_of_a_ppo_run_on_the_hessian_plane(compose_config, tmp_path):
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.cli.run_env import env_factory_from_config
    from landscape_gym.cli.train_sb3 import _final_slice

    torch.set_num_threads(1)
    cfg = tiny_cfg(compose_config, "landscape.plane=hessian")
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=16, seed=0)
    model = PPO("MlpPolicy", make(), n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    out = _final_slice(cfg, model, make, 16, tmp_path, tmp_path / "tb")
    ls = load_landscape(Path(out["final_landscape"]).with_suffix(""))
    assert ls.plane.kind == "eigenvector" and ls.metadata["center"] == "trained policy"
    assert {"eigenvalue_u", "eigenvalue_v", "kappa", "resolvable", "warnings"} <= set(ls.metadata["hessian"])
    assert (tmp_path / "final_landscape.png").exists()
