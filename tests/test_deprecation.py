"""The names of version 0.1 that moved or were renamed keep working until 0.3, each warning once with its new name.

The 0.1 module paths are checked in a fresh interpreter (this process imports the new paths everywhere), so each
old path is imported for the first time there.
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest

import landscape_gym as lg
from landscape_gym.common import deprecation
from landscape_gym.common.deprecation import MOVED_MODULES, renamed_keywords


def _fresh(code: str) -> object:
    out = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_every_old_module_path_is_the_new_module_and_warns_once_naming_it():
    code = f"""
import importlib, json, warnings
import landscape_gym
moved = {MOVED_MODULES!r}
out = {{}}
for old, new in moved.items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        a = importlib.import_module(old)
        b = importlib.import_module(old)  # the second import is the cached module: no second warning
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    out[old] = [a is importlib.import_module(new), a.__spec__.name, messages]
print(json.dumps(out))
"""
    out = _fresh(code)
    assert set(out) == set(MOVED_MODULES)
    for old, (same, spec_name, messages) in out.items():
        new = MOVED_MODULES[old]
        assert same, old
        assert spec_name == new, f"importing {old} changed the spec of {new}"
        assert len(messages) == 1 and old in messages[0] and new in messages[0], (old, messages)


def test_the_old_forms_of_import_and_attribute_access_work():
    code = """
import json, warnings
warnings.simplefilter("ignore")
import landscape_gym
from landscape_gym import directions
from landscape_gym.landscape import evaluate
from landscape_gym.validation import check_int
import landscape_gym.app_console as console
from landscape_gym.grid import planes, landscape
print(json.dumps([directions is planes, evaluate is landscape.evaluate, landscape_gym.offline.__name__,
                  check_int(3, "n"), console.__name__]))
"""
    assert _fresh(code) == [True, True, "landscape_gym.cli.slice", 3, "landscape_gym.cli.console"]


def test_the_warning_points_at_the_importing_line(tmp_path):
    script = tmp_path / "user_script.py"
    script.write_text("import landscape_gym\nfrom landscape_gym import directions\nimport landscape_gym.chunk_store\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True)
    lines = [line for line in out.stderr.splitlines() if "DeprecationWarning" in line]
    assert len(lines) == 2, out.stderr
    assert lines[0].startswith(f"{script}:2: DeprecationWarning: the module path landscape_gym.directions")
    assert "use landscape_gym.grid.planes" in lines[0]
    assert lines[1].startswith(f"{script}:3: ")


def test_a_pickle_that_names_an_old_module_path_loads():
    plane = lg.random_plane(np.arange(4.0), seed=3)
    old = pickle.dumps(plane, protocol=0).replace(b"landscape_gym.grid.planes", b"landscape_gym.directions")
    assert b"landscape_gym.directions" in old
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        back = pickle.loads(old)
    assert type(back) is type(plane)
    np.testing.assert_array_equal(back.u, plane.u)


def test_an_old_hydra_target_resolves():
    from hydra.utils import get_class

    from landscape_gym.cli.summary import SweepSummary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        assert get_class("landscape_gym.app_summary.SweepSummary") is SweepSummary


@pytest.fixture
def fresh_warnings(monkeypatch):
    monkeypatch.setattr(deprecation, "_WARNED", set())


def test_the_01_keywords_of_the_pendulum_objectives(fresh_warnings):
    """`PendulumTrajectory(action_space=, kind=)` and `PendulumPolicy(kind=)`: what the 0.1 README showed."""
    with pytest.warns(DeprecationWarning) as caught:
        old = lg.PendulumTrajectory(horizon=20, action_space="target_angle", kind="reward")
    assert sorted(str(w.message) for w in caught) == [
        "`action_space=` of PendulumTrajectory() is deprecated since landscape-gym 0.2 and goes in 0.3: use "
        "`action_mode=`",
        "`kind=` of PendulumTrajectory() is deprecated since landscape-gym 0.2 and goes in 0.3: use `reward_mode=`"]
    new = lg.PendulumTrajectory(horizon=20, action_mode="target_angle", reward_mode="reward")
    X = np.random.default_rng(0).normal(size=(4, 20))
    np.testing.assert_array_equal(old(X), new(X))
    assert old.metadata() == new.metadata()
    with pytest.warns(DeprecationWarning, match=r"`kind=` of PendulumPolicy\(\)"):
        policy = lg.PendulumPolicy(horizon=30, kind="reward")
    assert policy.sense == lg.PendulumPolicy(horizon=30, reward_mode="reward").sense == "max"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lg.PendulumTrajectory(horizon=20, kind="reward")  # a second use: no second warning


def test_old_and_new_keyword_together_is_an_error_naming_both(fresh_warnings):
    with pytest.raises(TypeError, match=r"PendulumTrajectory\(\) got `kind` .*`reward_mode`.*give `reward_mode` only"):
        lg.PendulumTrajectory(horizon=5, kind="cost", reward_mode="reward")


def test_renamed_keywords_keeps_the_signature(fresh_warnings):
    import inspect

    @renamed_keywords(old="new")
    def f(new: int = 1) -> int:
        return new

    assert list(inspect.signature(f).parameters) == ["new"]
    with pytest.warns(DeprecationWarning, match="`old=` of .*f\\(\\).*use `new=`"):
        assert f(old=5) == 5


def test_the_01_log_keyword_of_the_contour_figures_is_scale_log(fresh_warnings):
    f = lg.PendulumTrajectory(horizon=10)
    ls = lg.evaluate(f, lg.random_plane(f.center, seed=0), extent=0.5, resolution=5)
    with pytest.warns(DeprecationWarning, match='`log=` of the contour figures.*use `scale="log"`'):
        old = lg.landscape_figure(ls, log=True)
    new = lg.landscape_figure(ls, scale="log")
    assert [ax.get_label() for ax in old.axes] == [ax.get_label() for ax in new.axes]
    assert old.axes[0].collections[0].norm.__class__.__name__ == "LogNorm"


def test_python_dash_m_runs_an_old_command_path():
    """`python -m landscape_gym.lines_cli --help` (what the 0.1 docs showed) runs the command, with the warning."""
    out = subprocess.run([sys.executable, "-W", "default::DeprecationWarning", "-m", "landscape_gym.lines_cli",
                          "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "landscape-gym-lines" in out.stdout
    assert "landscape_gym.lines_cli is deprecated" in out.stderr and "landscape_gym.cli.lines" in out.stderr


def test_slice_result_is_slice_from_both_modules_warning_once_per_path_at_the_users_line(fresh_warnings):
    import landscape_gym.grid as grid
    from landscape_gym.grid import slicing

    with pytest.warns(DeprecationWarning) as caught:
        from landscape_gym.grid import SliceResult
        from landscape_gym.grid import SliceResult as again  # no second warning
        from landscape_gym.grid.slicing import SliceResult as from_module
    assert SliceResult is from_module is again is grid.Slice is slicing.Slice
    assert [str(w.message) for w in caught] == [
        f"landscape_gym.grid{path}.SliceResult is deprecated since landscape-gym 0.3 and goes in 0.4: use "
        "landscape_gym.grid.Slice" for path in ("", ".slicing")]
    assert {w.filename for w in caught} == {__file__}
    assert "SliceResult" not in grid.__all__ and "SliceResult" not in slicing.__all__
    with pytest.raises(AttributeError, match="has no attribute 'SliceRes'"):
        slicing.SliceRes  # noqa: B018


def _random_slice(objective, center, **kwargs):
    """The replacement of the deprecated random slices, spelled out."""
    from landscape_gym.grid.slicing import take_slice

    plane = lg.make_plane("random", center, objective=objective, seed=kwargs.pop("seed"),
                          normalization=kwargs.pop("normalization"))
    return take_slice(objective, plane, **kwargs).landscape


def _same_landscape(old, new):
    np.testing.assert_array_equal(old.values, new.values)
    for name in ("center", "u", "v"):
        np.testing.assert_array_equal(getattr(old.plane, name), getattr(new.plane, name))
    np.testing.assert_array_equal(old.alpha, new.alpha)
    assert old.diagnostics.keys() == new.diagnostics.keys()
    for name in old.diagnostics:
        np.testing.assert_array_equal(old.diagnostics[name], new.diagnostics[name])
    clock = {"eval_seconds", "created"}  # when and how fast it ran
    assert {k: v for k, v in old.metadata.items() if k not in clock} == {
        k: v for k, v in new.metadata.items() if k not in clock}


def test_trajectory_landscape_is_take_slice_on_make_plane_random(fresh_warnings):
    from landscape_gym.cli import slice as cli_slice
    from landscape_gym.grid import slicing
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    f, x = IllConditionedQuadratic(dim=5, k=2, eps=0.01), np.array([0.2, -0.1, 0.3, 0.0, 1.0])
    with pytest.warns(DeprecationWarning) as caught:
        old = slicing.trajectory_landscape(f, x, resolution=5, extent=0.5, seed=3, center_name="optimum")
    assert [str(w.message) for w in caught] == [
        "landscape_gym.grid.slicing.trajectory_landscape is deprecated since landscape-gym 0.3 and goes in 0.4: use "
        'take_slice(objective, make_plane("random", ...), ...)']
    assert caught[0].filename == __file__
    new = _random_slice(f, x, seed=3, normalization="unit", extent=0.5, resolution=5, batch_size=25,
                        metadata={"kind": "trajectory"}, center_name="optimum")
    _same_landscape(old, new)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once
        default = cli_slice.trajectory_landscape(f, x, resolution=3)  # still importable from the command's module
    assert (default.metadata["kind"], default.metadata["center"]) == ("trajectory", "center")
    assert "trajectory_landscape" not in slicing.__all__ and "trajectory_landscape" not in cli_slice.__all__


def test_policy_landscape_is_take_slice_of_the_sb3_objective_on_make_plane_random(fresh_warnings):
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.cli import slice as cli_slice
    from landscape_gym.cli.train_common import policy_objective
    from landscape_gym.grid import slicing

    torch.manual_seed(0)
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=32, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    with pytest.warns(DeprecationWarning) as caught:
        old = slicing.policy_landscape(model, "Pendulum-v1", resolution=3, max_steps=10, episodes=2, seed=4,
                                       center_name="trained policy")
    assert len(caught) == 1 and caught[0].filename == __file__
    assert str(caught[0].message).startswith("landscape_gym.grid.slicing.policy_landscape is deprecated since "
                                             'landscape-gym 0.3 and goes in 0.4: use take_slice(objective, '
                                             'make_plane("random", ...), ...)')
    f = policy_objective(model, "Pendulum-v1", n_episodes=2, max_steps=10, deterministic=True, seed=4)
    try:
        new = _random_slice(f, f.center, seed=4, normalization="filter", extent=1.0, resolution=3, batch_size=3,
                            metadata={"kind": "policy", "algorithm": "PPO"}, center_name="trained policy")
    finally:
        f.close()
    assert old.plane.normalization == "filter"
    _same_landscape(old, new)
    assert "policy_landscape" not in slicing.__all__ and "policy_landscape" not in cli_slice.__all__
    assert cli_slice.policy_landscape is slicing.policy_landscape


def test_color_scale_is_run_color_limits_with_one_warning_per_import_path(fresh_warnings):
    """`ColorScale` (the earlier name of RunColorLimits) from its module and from landscape_gym.plotting."""
    from landscape_gym.plotting.color_scale import RunColorLimits

    with pytest.warns(DeprecationWarning) as caught:
        from landscape_gym.plotting import ColorScale as from_package
        from landscape_gym.plotting.color_scale import ColorScale
        from landscape_gym.plotting.color_scale import ColorScale as again  # no second warning
    assert ColorScale is from_package is again is RunColorLimits
    assert [str(w.message) for w in caught] == [
        f"landscape_gym.plotting{path}.ColorScale is deprecated since landscape-gym 0.3 and goes in 0.4: use "
        "landscape_gym.plotting.RunColorLimits (the same class)" for path in ("", ".color_scale")]
    assert {w.filename for w in caught} == {__file__}  # the importing line, not the alias's module
    ab = np.linspace(-1, 1, 3)
    plane = lg.random_plane(np.zeros(2), seed=0)
    slices = [lg.Landscape(np.full((3, 3), v), ab, ab, plane) for v in (0.0, 4.0, 2.0)]
    old, new = ColorScale("running"), RunColorLimits("running")
    assert [old.update(ls) for ls in slices] == [new.update(ls) for ls in slices] == [(-0.5, 0.5), (-0.5, 4.5),
                                                                                      (-0.5, 4.5)]
    import landscape_gym.plotting as plotting

    assert "ColorScale" not in plotting.__all__ and "RunColorLimits" in plotting.__all__
    with pytest.raises(AttributeError, match="has no attribute 'ColorScal'"):
        plotting.ColorScal  # noqa: B018


def _grid_slices():
    f = lg.PendulumTrajectory(horizon=10)
    return [[lg.evaluate(f, lg.random_plane(f.center, seed=s), extent=0.5, resolution=5) for s in (0, 1)]]


def test_the_mappings_keyword_of_the_grid_figure_is_share_color(fresh_warnings):
    from landscape_gym.plotting import ColorMapping, figure_to_array, landscape_grid_figure

    rows = _grid_slices()
    grid = [[ColorMapping.over([rows[0][0]], "log"), None]]
    with pytest.warns(DeprecationWarning, match=r"`mappings=` of landscape_grid_figure\(\).*use `share_color=`") as w:
        old = landscape_grid_figure(rows, mappings=grid)
    assert w[0].filename == __file__
    new = landscape_grid_figure(rows, share_color=grid)
    norms = [[(type(c.norm), c.norm.vmin, c.norm.vmax, tuple(c.levels)) for c in ax.collections if
              getattr(c, "filled", False)] for fig in (old, new) for ax in fig.axes]
    assert norms[:len(norms) // 2] == norms[len(norms) // 2:]
    np.testing.assert_array_equal(figure_to_array(old), figure_to_array(new))
    with pytest.raises(ValueError, match="got `mappings`.*and `share_color`: give `share_color` only"):
        landscape_grid_figure(rows, mappings=grid, share_color="row")


def test_the_03_renames_of_the_optimum_rule_and_the_cli_planes(fresh_warnings):
    """`refined_optima` and `interior_optima` of the studies are the analysis' rule; `plane_slice` and
    `random_directions` of the CLI give what `slice_plane` + `take_slice` and `make_plane` give."""
    from landscape_gym.analysis import local_optima, refined_optima
    from landscape_gym.cli import train_common
    from landscape_gym.grid.slicing import take_slice
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    with pytest.warns(DeprecationWarning) as caught:
        from landscape_gym.studies.pendulum_common import refined_optima as old_refined
        from landscape_gym.studies.scans import interior_optima
    assert old_refined is refined_optima and interior_optima is local_optima
    assert [str(w.message).split(" is deprecated since landscape-gym 0.3 and goes in 0.4: use ")[1].split(" ")[0]
            for w in caught] == ["landscape_gym.analysis.refined_optima", "landscape_gym.analysis.local_optima"]
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.01)
    with pytest.warns(DeprecationWarning, match="plane_slice is deprecated"):
        old = train_common.plane_slice(f, extent=1.0, resolution=5, seed=3, normalization="unit", center_name="optimum")
    with pytest.warns(DeprecationWarning, match="random_directions is deprecated"):
        old_plane = train_common.random_directions(f, seed=3, normalization="unit")
    plane, meta = train_common.slice_plane(f, "random", seed=3, normalization="unit")
    new = take_slice(f, plane, extent=1.0, resolution=5, center_name="optimum", metadata=meta).landscape
    np.testing.assert_array_equal(old.values, new.values)
    np.testing.assert_array_equal(old_plane.u, plane.u)
    assert {w.filename for w in caught} == {__file__}
    assert "plane_slice" not in train_common.__all__ and "interior_optima" not in __import__(
        "landscape_gym.studies.scans", fromlist=["__all__"]).__all__
