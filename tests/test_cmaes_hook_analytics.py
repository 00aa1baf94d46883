"""CMAESLandscapeHook's analytics: Hessian planes, health probes and the optimizer's path (off the step budget)."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import IMAGES, SCALARS, EventAccumulator

from landscape_gym.callbacks import CMAESLandscapeHook, LandscapeWarning
from landscape_gym.cmaes import run_cmaes
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.runs.path_slice import load_path


class CountingQuadratic(Objective):
    """A cost with a step counter, like the trajectory objectives' ``simulated_steps``, and a count of points."""

    def __init__(self, dim: int = 4) -> None:
        super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="counting_quadratic")
        self.simulated_steps = 0
        self.points = 0  # never restored: how much was evaluated
        self.broken = False

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        if self.broken:
            raise RuntimeError("the simulator went away")
        self.simulated_steps += 10 * X.shape[0]
        self.points += X.shape[0]
        return (X**2 * np.arange(1.0, self.dim + 1)).sum(axis=1)


def _state(generation: int, objective: Objective, mean: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(generation=generation, mean=mean, sigma=0.5, evaluations=8 * generation,
                           simulated_steps=0, objective=objective)


def _events(path) -> EventAccumulator:
    acc = EventAccumulator(str(path), size_guidance={SCALARS: 0, IMAGES: 0})
    acc.Reload()
    return acc


def test_hessian_plane_logs_the_known_condition_number(tmp_path):
    f = IllConditionedQuadratic(dim=10, k=3, eps=0.01)  # Hessian 2 (x3) and 0.02 (x7): κ = 1/eps = 100
    hook = CMAESLandscapeHook(tmp_path, plane="hessian", hessian_options={"method": "fd"}, every_generations=2,
                              resolution=5, extent=1.0, extent_unit="sigma")
    run_cmaes(f, sigma0=0.3, x0=np.ones(10), popsize=8, max_generations=3, seed=0, hooks=[hook], progress=False)
    hook.close()
    assert hook.logged == [1, 2] and hook.plane is None  # no random plane drawn
    acc = _events(tmp_path)
    for event in acc.Scalars("landscape/hessian_kappa"):
        assert event.value == pytest.approx(100.0, rel=0.01)
    assert [e.value for e in acc.Scalars("landscape/hessian_eigenvalue_u")] == pytest.approx([2.0, 2.0], rel=0.01)
    assert [e.value for e in acc.Scalars("landscape/hessian_eigenvalue_v")] == pytest.approx([0.02, 0.02], rel=0.01)
    assert len(acc.Scalars("landscape/sigma")) == 2
    ls = load_landscape(hook.landscapes[-1])
    assert ls.plane.kind == "eigenvector" and ls.metadata["plane_kind"] == "hessian"
    assert abs(ls.plane.u[:3]).sum() > 0.99 and abs(ls.plane.v[3:]).sum() > 0.99  # stiff and flat directions
    assert ls.metadata["hessian_kappa"] == pytest.approx(100.0, rel=0.01)


def test_probes_are_logged_and_spend_no_steps(tmp_path):
    f, plain = CountingQuadratic(), CountingQuadratic()
    hook = CMAESLandscapeHook(tmp_path / "probed", health=("gradient_line", "curvature"), every_generations=2,
                              resolution=3)
    bare = CMAESLandscapeHook(tmp_path / "bare", every_generations=2, resolution=3)
    for g in range(1, 5):
        hook(_state(g, f, np.full(4, 0.5)))
        bare(_state(g, plain, np.full(4, 0.5)))
    hook.close()
    bare.close()
    assert f.simulated_steps == plain.simulated_steps == 0  # neither the slices nor the probes spend the budget
    assert f.points > plain.points  # the probes did evaluate
    acc = _events(tmp_path / "probed")
    for name in ("gradient_cliffs", "gradient_norm", "top_curvature", "top_curvature_residual"):
        assert [e.step for e in acc.Scalars(f"landscape/{name}")] == [1, 2, 4], name
    gradient = 2 * np.arange(1.0, 5.0) * 0.5
    assert acc.Scalars("landscape/gradient_norm")[0].value == pytest.approx(np.linalg.norm(gradient), rel=1e-4)
    assert acc.Scalars("landscape/top_curvature")[0].value == pytest.approx(8.0, rel=1e-3)  # 2 x the top weight
    assert "landscape/top_curvature" not in _events(tmp_path / "bare").Tags()["scalars"]


def test_path_writes_every_generation_its_files_and_images(tmp_path):
    f = CountingQuadratic(dim=5)
    hook = CMAESLandscapeHook(tmp_path, path=True, every_generations=3, resolution=5)
    run_cmaes(f, sigma0=0.5, x0=np.ones(5), popsize=8, max_generations=7, seed=1, hooks=[hook], progress=False)
    assert hook.path_report is None
    steps_before = f.simulated_steps
    hook.close()
    assert f.simulated_steps == steps_before  # the path's slices spend no steps
    snapshots, steps = load_path(tmp_path / "landscapes" / "path.npz")
    assert snapshots.shape == (7, 5) and steps.tolist() == list(range(1, 8))  # every generation, sliced or not
    for name in ("path_pca.png", "path_random.png", "path_line.png"):
        assert (tmp_path / "landscapes" / name).is_file(), name
    assert set(hook.path_report.slices) == {"pca", "random"} and hook.path_report.line is not None
    np.testing.assert_array_equal(hook.path_report.slices["random"].plane.u, hook.plane.u)  # the run's own plane
    np.testing.assert_array_equal(hook.path_report.slices["pca"].plane.center, snapshots[-1])
    # the path ends at the final mean (not the best solution, the CLI's final slice): its figures say so
    assert {ps.landscape.metadata["center"] for ps in hook.path_report.slices.values()} == {"final CMA-ES mean"}
    assert [name for _, name in hook.path_report.line.landmarks] == ["first snapshot", "final CMA-ES mean"]
    images = _events(tmp_path).Tags()["images"]
    assert {"Landscape/slice_path", "Landscape/slice_path_random", "Landscape/slice_path_line"} <= set(images)
    assert hook.logged == [1, 3, 6] and hook.faults.errors == 0


def test_record_keeps_one_snapshot_per_generation(tmp_path):
    f = CountingQuadratic()
    hook = CMAESLandscapeHook(tmp_path, path=True, every_generations=100, resolution=3)
    state = _state(1, f, np.ones(4))
    hook.record(state)
    hook(state)  # the same generation again: still one snapshot
    hook.record(_state(2, f, np.full(4, 2.0)))
    assert len(hook.snapshots) == 2 and hook.snapshot_steps == [1, 2] and hook.objective is f
    state.mean[:] = 0.0  # the hook keeps copies
    np.testing.assert_array_equal(hook.snapshots[0], np.ones(4))
    off = CMAESLandscapeHook(tmp_path / "off", resolution=3)
    off.record(state)
    assert off.snapshots == [] and off.objective is f
    off.close()
    assert off.path_report is None


def test_a_failing_path_is_counted_and_close_still_flushes(tmp_path):
    f = CountingQuadratic()
    hook = CMAESLandscapeHook(tmp_path, path=True, every_generations=100, resolution=3)
    for g in (1, 2, 3):
        hook(_state(g, f, np.full(4, float(g)) + np.eye(4)[g % 4]))
    f.broken = True
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        hook.close()
    assert hook.path_report is None and hook.faults.errors == 1
    assert any(issubclass(w.category, LandscapeWarning) and "the simulator went away" in str(w.message)
               for w in caught)
    assert _events(tmp_path).Scalars("landscape/errors")[0].value == 1.0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"health": ("gradient_line", "curvatur")}, "`health` should be one of"),
    ({"health": "noise"}, "`health` should be one of"),
    ({"health": 3}, "`health` should be a probe name, a sequence of them"),
    ({"path": "yes"}, "`path` should be True or False"),
    ({"hessian_options": {"method": "fd"}}, "`hessian_options` is for Hessian planes"),
    ({"plane": "hessian", "hessian_options": {"k": 3}}, "`hessian_options` may not set 'k'"),
    ({"plane": "hessian", "hessian_options": ["fd"]}, "`hessian_options` should be a dict"),
    ({"plane": "curvature"}, "`plane` should be one of"),
])
def test_bad_arguments_name_themselves(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        CMAESLandscapeHook(tmp_path, **kwargs)
