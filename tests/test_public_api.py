"""The public face, ``import landscape_gym as lg``: its names are pinned, each is the object its module defines,
and none of them loads a heavy library before it is used."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import landscape_gym as lg

# The names users were shown. Removing or renaming one is a breaking change: keep a deprecated alias for one minor
# version and record it in CHANGELOG.md.
PUBLIC = {
    "Objective", "PendulumTrajectory", "PendulumPolicy", "TrajectoryObjective", "SB3PolicyObjective",
    "TorchPolicyObjective", "make_env",
    "Plane", "random_plane", "eigenvector_plane", "make_plane",
    "evaluate", "Landscape", "load_landscape", "load_run", "find_runs",
    "hessian", "condition_number", "kappa_2d",
    "landscape_figure", "save_figure",
    "run_cmaes", "LandscapeLogger", "LandscapeCallback", "CMAESLandscapeHook",
}
HEAVY = ("torch", "stable_baselines3", "mujoco", "cma", "hydra", "tensorboard")


def test_public_names_are_pinned():
    assert set(lg.__all__) == PUBLIC | {"__version__"}
    assert PUBLIC <= set(dir(lg))


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_each_name_is_its_modules_object(name):
    import importlib

    module = importlib.import_module(lg._PUBLIC[name])
    assert getattr(lg, name) is getattr(module, name)


def test_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="has no attribute 'evalute'"):
        lg.evalute  # noqa: B018


def test_import_is_light_and_names_load_on_first_use():
    probe = (
        f"HEAVY = {HEAVY!r}; "
        "import json, sys; import landscape_gym as lg; before = sorted(m for m in HEAVY if m in sys.modules); "
        "lg.evaluate; lg.random_plane; light = sorted(m for m in HEAVY if m in sys.modules); "
        "m = 'landscape_gym.objectives.pendulum'; was = m in sys.modules; lg.PendulumTrajectory; "
        "print(json.dumps([before, light, was, m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    before, light, loaded_before, loaded_after = json.loads(out.stdout)
    assert before == [] and light == []  # the grid and the planes need none of them
    assert (loaded_before, loaded_after) == (False, True)  # a name's module is imported when the name is first used


def test_the_face_takes_a_slice_end_to_end():
    """The README's plain API through `lg.`: the values are the objective's own at the plane's points."""
    import numpy as np

    f = lg.PendulumTrajectory(horizon=10, action_mode="torque", reward_mode="cost")
    plane = lg.random_plane(f.center, seed=0, normalization="unit")
    ls = lg.evaluate(f, plane, extent=0.5, resolution=3)
    i, j = 0, 2
    point = plane.center + ls.alpha[i] * plane.u + ls.beta[j] * plane.v
    np.testing.assert_allclose(ls.values[i, j], f(point[None])[0], rtol=1e-12)
    assert lg.condition_number(lg.hessian(f)) >= lg.kappa_2d(lg.hessian(f), plane) - 1e-9


def test_subpackages_state_their_surface():
    """Each subpackage's names are its modules' own objects (the objectives' load on first use)."""
    import importlib

    import landscape_gym.analysis as analysis
    import landscape_gym.grid as grid
    import landscape_gym.objectives as objectives
    import landscape_gym.runs as runs

    for package in (objectives, grid, analysis, runs):
        assert package.__all__ and package.__doc__
        for name in package.__all__:
            obj = getattr(package, name)
            home = importlib.import_module(obj.__module__)
            assert getattr(home, name) is obj, f"{package.__name__}.{name}"
    assert objectives.TrajectoryObjective.__module__ == "landscape_gym.objectives.trajectory"
    assert {"Slice", "take_slice"} <= set(grid.__all__) and "SliceResult" not in grid.__all__  # a deprecated alias
    with pytest.raises(AttributeError, match="has no attribute 'Trajectory'"):
        objectives.Trajectory  # noqa: B018
