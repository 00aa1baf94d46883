"""CMAESLandscapeHook: slices around the CMA-ES mean, the same TensorBoard layout, the run left unchanged."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import IMAGES, SCALARS, TENSORS, EventAccumulator

from landscape_gym.callbacks import SCALAR_TAGS, CMAESLandscapeHook, LandscapeTensorBoardWriter, LandscapeWarning
from landscape_gym.callbacks.tensorboard_tags import image_tag
from landscape_gym.cmaes import GenerationState, run_cmaes
from landscape_gym.grid.landscape import load_landscape
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import IllConditionedQuadratic


class CountingSphere(Objective):
    """A cost with a step counter, like the trajectory objectives' ``simulated_steps``."""

    def __init__(self, dim: int = 4) -> None:
        super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="sphere")
        self.simulated_steps = 0

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        self.simulated_steps += 10 * X.shape[0]
        return (X**2).sum(axis=1)


@dataclass
class StandInState:
    """landscape_gym.cmaes.GenerationState's fields, with principal axes set by the test."""

    generation: int
    mean: np.ndarray
    sigma: float
    best_x: np.ndarray
    best_value: float
    population_values: np.ndarray
    evaluations: int
    simulated_steps: int
    objective: Objective
    covariance: Any = None
    axes: np.ndarray | None = None

    def principal_axes(self, n: int = 2) -> np.ndarray:
        return self.axes[:, :n]


def _state(generation: int, objective: Objective, mean: np.ndarray, **kw: Any) -> StandInState:
    return StandInState(generation=generation, mean=mean, sigma=0.5, best_x=mean, best_value=0.0,
                        population_values=np.zeros(4), evaluations=8 * generation, simulated_steps=0,
                        objective=objective, **kw)


def _events(path) -> EventAccumulator:
    acc = EventAccumulator(str(path), size_guidance={SCALARS: 0, IMAGES: 0, TENSORS: 0})
    acc.Reload()
    return acc


def test_stand_in_has_the_driver_fields():
    from dataclasses import fields

    assert {f.name for f in fields(GenerationState)} <= {f.name for f in fields(StandInState)}


def test_hook_schedule_tags_and_files(tmp_path):
    f = CountingSphere()
    hook = CMAESLandscapeHook(tmp_path, every_generations=3, resolution=5, extent=2.0)
    np.random.seed(7)  # noqa: NPY002  (pycma draws from the legacy global stream: it must survive the hook)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    for g in range(1, 8):
        assert hook(_state(g, f, np.full(4, 0.1 * g))) is None
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    assert f.simulated_steps == 0  # the driver's step budget does not see the hook's evaluations
    hook.close()
    assert hook.logged == [1, 3, 6]
    acc = _events(tmp_path)
    for name in SCALAR_TAGS:
        assert [e.step for e in acc.Scalars(f"landscape/{name}")] == [1, 3, 6]
    assert [im.step for im in acc.Images(image_tag("slice"))] == [1, 3, 6]
    assert not [t for t in acc.Tags()["tensors"] if "mesh" in t]  # no mesh by default (docs/dashboard.md says why)
    assert acc.Scalars("landscape/sigma")[0].value == 0.5
    ls = load_landscape(hook.landscapes[-1])
    np.testing.assert_array_equal(ls.plane.center, np.full(4, 0.1 * 6))
    first = load_landscape(hook.landscapes[0])
    np.testing.assert_array_equal(first.plane.u, ls.plane.u)  # the random plane is drawn once
    assert ls.metadata["generation"] == 6
    # each slice in a snapshot folder like the SB3 callback's: the mean, the plane as logged, the document
    folder = hook.landscapes[-1].parent
    assert folder == tmp_path / "landscapes" / "generation-000006"
    np.testing.assert_array_equal(np.load(folder / "center.npy"), np.full(4, 0.1 * 6))
    with np.load(folder / "plane.npz") as z:
        np.testing.assert_array_equal(z["u"], ls.plane.u)
        np.testing.assert_array_equal(z["alpha"], ls.alpha)
    doc = json.loads((folder / "snapshot.json").read_text())
    assert (doc["algorithm"], doc["generation"], doc["step"], doc["landscape"]["resolution"]) == ("cmaes", 6, 6, [5, 5])


def test_slice_around_the_optimum_is_best_at_center(tmp_path):
    f = IllConditionedQuadratic(dim=6, k=2, eps=0.0)
    hook = CMAESLandscapeHook(tmp_path, resolution=7, extent=1.0, extent_unit="sigma", step="evaluations")
    hook(_state(1, f, f.center.copy()))
    hook.close()
    ls = load_landscape(hook.landscapes[0])
    assert ls.best_index == ls.center_index and ls.center_value == 0.0
    assert ls.alpha[-1] == pytest.approx(0.5)  # extent x sigma
    assert [e.step for e in _events(tmp_path).Scalars("landscape/best_value")] == [8]


def test_covariance_plane(tmp_path):
    f = CountingSphere(dim=3)
    axes = np.array([[0.0, 2.0], [0.0, 0.0], [3.0, 0.0]])
    hook = CMAESLandscapeHook(tmp_path, plane="covariance", resolution=3)
    hook(_state(1, f, np.ones(3), axes=axes))
    hook.close()
    ls = load_landscape(hook.landscapes[0])
    np.testing.assert_allclose(ls.plane.u, [0, 0, 1])
    np.testing.assert_allclose(ls.plane.v, [1, 0, 0])
    assert ls.plane.kind == "covariance"


def test_with_the_cmaes_driver(tmp_path):
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    x0 = np.ones(4)
    plain = run_cmaes(f, sigma0=0.5, x0=x0, popsize=8, max_generations=12, seed=3, progress=False)
    writer = LandscapeTensorBoardWriter(tmp_path)
    hooks = [CMAESLandscapeHook(writer=writer, every_generations=4, resolution=5),
             CMAESLandscapeHook(writer=writer, every_generations=6, resolution=5, plane="covariance",
                                save_dir=tmp_path / "cov")]
    logged = run_cmaes(f, sigma0=0.5, x0=x0, popsize=8, max_generations=12, seed=3, progress=False,
                             hooks=hooks)
    writer.close()
    np.testing.assert_array_equal(plain.xbest, logged.xbest)  # the hooks do not change the run
    assert hooks[0].logged == [1, 4, 8, 12] and hooks[1].logged == [1, 6, 12]


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(every_generations=0), "every_generations"),
    (dict(resolution=2), "resolution"),
    (dict(extent=-1.0), "extent"),
    (dict(plane="pca"), "plane"),
    (dict(normalization="filter"), "normalization"),
    (dict(extent_unit="cm"), "extent_unit"),
    (dict(step="wall"), "step"),
    (dict(max_eval_seconds=0), "max_eval_seconds"),
    (dict(on_error="ignore"), "on_error"),
    (dict(color_limits="last"), "color_limits"),
])
def test_bad_arguments(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        CMAESLandscapeHook(tmp_path, **kwargs)


def test_needs_a_destination():
    with pytest.raises(ValueError, match="log_dir"):
        CMAESLandscapeHook()


class Broken(CountingSphere):
    """A cost whose env broke: every evaluation raises."""

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        raise RuntimeError("the objective broke")


def test_an_error_in_a_slice_is_logged_and_the_run_goes_on(tmp_path):
    hook = CMAESLandscapeHook(tmp_path, every_generations=1, resolution=3)
    good, broken = CountingSphere(), Broken()
    with pytest.warns(LandscapeWarning, match="step 3 failed.*the objective broke"):
        for g in range(1, 5):
            assert hook(_state(g, broken if g == 3 else good, np.full(4, 0.1 * g))) is None
    hook.close()
    assert hook.logged == [1, 2, 4] and (hook.faults.errors, hook.faults.skipped) == (1, 1)
    acc = _events(tmp_path)
    assert [(e.step, e.value) for e in acc.Scalars("landscape/errors")] == [(3, 1.0)]
    assert [e.step for e in acc.Scalars("landscape/best_value")] == [1, 2, 4]
    assert b"the objective broke" in acc.Tensors("landscape/error/text_summary")[0].tensor_proto.string_val[0]


def test_on_error_raise_propagates(tmp_path):
    hook = CMAESLandscapeHook(tmp_path, resolution=3, on_error="raise")
    with pytest.raises(RuntimeError, match="the objective broke"):
        hook(_state(1, Broken(), np.zeros(4)))
    hook.close()


def test_color_limits_first_keeps_the_first_range(tmp_path):
    f = CountingSphere()
    hook = CMAESLandscapeHook(tmp_path, every_generations=1, resolution=3, color_limits="first")
    for g in (1, 2):
        hook(_state(g, f, np.full(4, float(g))))
    hook.close()
    first = load_landscape(hook.landscapes[0])
    assert hook.writer.color_scale.limits == (float(first.values.min()), float(first.values.max()))
    with pytest.raises(ValueError, match="color_limits"):
        CMAESLandscapeHook(writer=hook.writer, color_limits="first")


def test_the_slices_of_a_run_share_one_colour_scale_by_default(tmp_path):
    f = CountingSphere()
    hook = CMAESLandscapeHook(tmp_path, every_generations=1, resolution=3)
    for g in (1, 2, 3):  # the mean moves away from the sphere's center: each slice spans higher values
        hook(_state(g, f, np.full(4, float(g))))
    hook.close()
    values = np.concatenate([load_landscape(p).values.ravel() for p in hook.landscapes])
    assert hook.writer.color_scale.limits == (float(values.min()), float(values.max()))  # "running": the union


def test_a_resumed_hook_keeps_its_plane_its_slices_and_its_path(tmp_path):
    f = CountingSphere()
    first = CMAESLandscapeHook(tmp_path / "a", every_generations=2, resolution=3, path=True)
    for g in range(1, 4):
        first(_state(g, f, np.full(4, 0.1 * g)))
    state = first.state_dict()
    first.close()
    assert state["logged"] == [1, 2] and state["path_steps"] == [1, 2, 3] and state["next_at"] == 4
    assert isinstance(state["plane"], dict) and all(isinstance(p, str) for p in state["landscapes"])

    second = CMAESLandscapeHook(tmp_path / "b", every_generations=2, resolution=3, path=True)
    second.load_state_dict(state)
    for g in range(4, 6):
        second(_state(g, f, np.full(4, 0.1 * g)))
    second.close()
    assert second.logged == [1, 2, 4] and second.snapshot_steps == [1, 2, 3, 4, 5]  # as without the stop
    np.testing.assert_array_equal(second.plane.u, first.plane.u)  # the plane drawn at the first slice
    assert second.path_report is not None  # the path of all five generations, sliced at close()

    legacy = CMAESLandscapeHook(tmp_path / "c", every_generations=2, resolution=3, path=True)
    legacy.load_state_dict({"plane": first.plane, "logged": [1, 2], "landscapes": first.landscapes,
                            "snapshots": list(first.snapshots), "snapshot_steps": [1, 2, 3]})  # earlier checkpoints
    assert legacy.snapshot_steps == [1, 2, 3] and legacy.plane is first.plane and legacy.logged == [1, 2]
    assert legacy.trigger.next_at == 4
    legacy.close()


def test_every_steps_counts_the_cadence_in_the_step_quantity(tmp_path):
    f = CountingSphere()
    hook = CMAESLandscapeHook(tmp_path, every_steps=100, step="simulated_steps", resolution=3)
    for g in range(1, 9):  # 40 simulated steps per generation: 40, 80, ..., 320
        state = _state(g, f, np.full(4, 0.1 * g))
        state.simulated_steps = 40 * g
        hook(state)
    hook.close()
    # generation 1 (40 steps), then the first generation at or past each multiple of 100: 120, 200, 320 steps
    assert hook.logged == [1, 3, 5, 8]
    with pytest.raises(ValueError, match="give `every_generations` or `every_steps`, not both"):
        CMAESLandscapeHook(tmp_path / "x", every_generations=2, every_steps=100)
    with pytest.raises(ValueError, match="`every_steps` should be None or an int >= 1"):
        CMAESLandscapeHook(tmp_path / "y", every_steps=0)
