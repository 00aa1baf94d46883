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
