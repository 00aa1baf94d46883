"""take_slice: isolation of the global state, the step counter, the time budget, saving and logging."""

from __future__ import annotations

import random
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from landscape_gym.grid import slicing
from landscape_gym.grid.landscape import Landscape, evaluate, load_landscape
from landscape_gym.grid.planes import Plane, random_plane
from landscape_gym.grid.slicing import BudgetedObjective, Slice, take_slice
from landscape_gym.objectives.base import Objective


class NoisySphere(Objective):
    """A cost that draws from every global random stream and counts steps, as a rollout objective would."""

    def __init__(self, dim: int = 3, clock: list[float] | None = None) -> None:
        super().__init__(dim=dim, center=np.zeros(dim), sense="min", name="sphere")
        self.simulated_steps = 7
        self.most_steps = 7
        self.clock = clock

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        np.random.rand(3)  # noqa: NPY002
        random.random()
        self.simulated_steps += 10 * X.shape[0]
        self.most_steps = max(self.most_steps, self.simulated_steps)
        if self.clock is not None:
            self.clock[0] += 1.0  # every batch takes one (fake) second
        return (X**2).sum(axis=1)


class Failing(NoisySphere):
    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        super()._evaluate(X)
        raise RuntimeError("the simulator fell over")


class RecordingSink:
    def __init__(self) -> None:
        self.calls: list[tuple[Landscape, int, dict[str, Any]]] = []

    def log(self, landscape: Landscape, step: int, *, eval_seconds: float | None = None, title: str | None = None,
            extra_scalars: dict[str, float] | None = None) -> dict[str, float]:
        self.calls.append((landscape, step, dict(eval_seconds=eval_seconds, title=title, extra_scalars=extra_scalars)))
        return {"center_value": landscape.center_value, **(extra_scalars or {})}


def _plane(dim: int = 3) -> Plane:
    return random_plane(np.zeros(dim), seed=0).at(np.full(dim, 0.5))


def test_global_random_streams_are_restored():
    torch = pytest.importorskip("torch")

    class TorchNoisy(NoisySphere):
        def _evaluate(self, X: np.ndarray) -> np.ndarray:
            torch.rand(2)
            return super()._evaluate(X)

    np.random.seed(1)  # noqa: NPY002
    random.seed(1)
    torch.manual_seed(1)
    before = (np.random.get_state()[1].copy(), random.getstate(), torch.get_rng_state().clone())  # noqa: NPY002
    take_slice(TorchNoisy(), _plane(), extent=1.0, resolution=3)
    np.testing.assert_array_equal(np.random.get_state()[1], before[0])  # noqa: NPY002
    assert random.getstate() == before[1]
    assert torch.equal(torch.get_rng_state(), before[2])


def test_step_counter_is_put_back():
    f = NoisySphere()
    result = take_slice(f, _plane(), extent=1.0, resolution=3)
    assert f.most_steps == 7 + 10 * 9  # the slice did simulate
    assert f.simulated_steps == 7
    assert result.landscape.values.shape == (3, 3)


def test_counter_and_streams_are_put_back_when_the_objective_fails():
    f = Failing()
    state = np.random.get_state()[1].copy()  # noqa: NPY002
    with pytest.raises(RuntimeError, match="fell over"):
        take_slice(f, _plane(), extent=1.0, resolution=3)
    assert f.simulated_steps == 7
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


def test_after_the_deadline_batches_are_nan_except_the_centre_one(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(slicing, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    f = NoisySphere(clock=clock)
    plane = _plane()
    # One batch per grid row; the deadline passes during row 0; row 2 holds the centre (a = 0, b = 0).
    result = take_slice(f, plane, extent=1.0, resolution=5, batch_size=5, max_eval_seconds=0.5)
    values = result.landscape.values
    assert np.isfinite(values[0]).all() and np.isfinite(values[2]).all()
    assert np.isnan(values[[1, 3, 4]]).all()
    assert result.landscape.center_value == pytest.approx(float(plane.center @ plane.center))
    assert result.seconds == pytest.approx(2.0)  # rows 0 and 2


def test_without_a_deadline_every_point_is_evaluated():
    result = take_slice(NoisySphere(), _plane(), extent=1.0, resolution=5, batch_size=2)
    assert np.isfinite(result.landscape.values).all()


def test_budgeted_objective_keeps_the_batch_holding_the_centre():
    f = NoisySphere()
    late = BudgetedObjective(f, deadline=0.0, keep=np.ones(3))
    assert np.isnan(late(np.zeros((2, 3)))).all()
    assert late(np.stack([np.zeros(3), np.ones(3)])).tolist() == [0.0, 3.0]
    assert late.cut == 2


def test_saved_file_loads_back_equal(tmp_path):
    result = take_slice(NoisySphere(), _plane(), extent=(1.0, 2.0), resolution=(3, 5), save_to=tmp_path / "a" / "ls",
                        metadata={"generation": 4})
    assert isinstance(result, Slice)
    assert result.path == tmp_path / "a" / "ls.npz"
    back = load_landscape(result.path)
    np.testing.assert_array_equal(back.values, result.landscape.values)
    np.testing.assert_array_equal(back.alpha, result.landscape.alpha)
    np.testing.assert_array_equal(back.beta, result.landscape.beta)
    for name in ("center", "u", "v"):
        np.testing.assert_array_equal(getattr(back.plane, name), getattr(result.landscape.plane, name))
    assert back.metadata["generation"] == 4
    assert back.sense == "min"


def test_sink_gets_the_landscape_step_title_and_extras():
    sink = RecordingSink()
    result = take_slice(NoisySphere(), _plane(), extent=1.0, resolution=3, sink=sink, step=12, title="t",
                        extra_scalars={"sigma": 0.5})
    [(landscape, step, kwargs)] = sink.calls
    assert landscape is result.landscape and step == 12
    assert kwargs == dict(eval_seconds=result.seconds, title="t", extra_scalars={"sigma": 0.5})
    assert result.scalars == {"center_value": result.landscape.center_value, "sigma": 0.5}
    assert result.path is None


def test_same_values_as_evaluate():
    f, plane = NoisySphere(), _plane()
    expected = evaluate(f, plane, 1.0, 5, batch_size=5)
    np.testing.assert_array_equal(take_slice(f, plane, extent=1.0, resolution=5).landscape.values, expected.values)


def test_a_random_slice_around_a_point_of_make_plane():
    from landscape_gym.analysis.plane_kinds import make_plane

    f, x = NoisySphere(), np.array([0.2, -0.1, 0.3])
    got = take_slice(f, make_plane("random", x, seed=3), extent=0.5, resolution=5, batch_size=25,
                     metadata={"kind": "trajectory"}).landscape
    assert f.simulated_steps == 7
    expected = evaluate(f, random_plane(x, seed=3, normalization="unit"), 0.5, 5, batch_size=25)
    np.testing.assert_array_equal(got.values, expected.values)
    assert got.metadata["kind"] == "trajectory"


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(max_eval_seconds=0), r"`max_eval_seconds` should be None or a finite number > 0. Received 0"),
    (dict(batch_size=0), r"`batch_size` should be None or an int >= 1. Received 0"),
    (dict(sink=RecordingSink()), r"`step` should be an int >= 0. Received None"),
    (dict(resolution=1), r"`resolution`"),
    (dict(extent=-1.0), r"`extent`"),
])
def test_bad_arguments(kwargs, match):
    args: dict[str, Any] = {"extent": 1.0, "resolution": 3, **kwargs}
    with pytest.raises(ValueError, match=match):
        take_slice(NoisySphere(), _plane(), **args)


def test_a_sink_without_log_is_refused():
    with pytest.raises(TypeError, match="`sink` should have a `log"):
        take_slice(NoisySphere(), _plane(), extent=1.0, resolution=3, sink=object(), step=0)


# -- a slice with no finite value is a failed slice -----------------------------------------------------------------
class NowhereFinite(NoisySphere):
    """Every point fails (a simulator that returns NaN everywhere, e.g. an unstable integrator)."""

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        super()._evaluate(X)
        return np.full(X.shape[0], np.nan)


def test_an_all_nan_slice_raises_and_saves_and_logs_nothing(tmp_path):
    f, sink = NowhereFinite(), RecordingSink()
    np.random.seed(3)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    with pytest.raises(slicing.EmptySliceError, match=r"'sphere' has no finite value: all 15 points of its 3 × 5 grid"
                                                      r" are NaN") as err:
        take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=(3, 5), save_to=tmp_path / "ls",
                   sink=sink, step=4)
    assert err.value.landscape.values.shape == (3, 5) and np.isnan(err.value.landscape.values).all()
    assert list(tmp_path.iterdir()) == [] and sink.calls == []
    assert f.simulated_steps == 7  # the counter and the global streams are put back on the error too
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002


def test_one_finite_value_is_a_slice():
    class OnlyTheCenter(NowhereFinite):
        def _evaluate(self, X: np.ndarray) -> np.ndarray:
            values = super()._evaluate(X)
            return np.where(np.all(X == 0.0, axis=1), 0.0, values)

    f = OnlyTheCenter()
    result = take_slice(f, random_plane(f.center, seed=0), extent=1.0, resolution=3)
    assert np.count_nonzero(np.isfinite(result.landscape.values)) == 1 and result.landscape.center_value == 0.0


def test_an_all_nan_slice_is_counted_and_logged_as_a_failed_one_by_the_cmaes_hook(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import SCALARS, TENSORS, EventAccumulator

    from landscape_gym.callbacks import CMAESLandscapeHook, LandscapeWarning

    hook = CMAESLandscapeHook(tmp_path, every_generations=1, resolution=3)
    good, empty = NoisySphere(), NowhereFinite()
    with pytest.warns(LandscapeWarning, match="step 2 failed.*EmptySliceError.*no finite value"):
        for g, f in enumerate([good, empty, good], start=1):
            state = SimpleNamespace(generation=g, mean=np.full(3, 0.1 * g), sigma=0.5, evaluations=8 * g,
                                    objective=f, simulated_steps=0)
            assert hook(state) is None
    hook.close()
    assert hook.logged == [1, 3] and (hook.faults.errors, hook.faults.skipped) == (1, 1)
    acc = EventAccumulator(str(tmp_path), size_guidance={SCALARS: 0, TENSORS: 0})
    acc.Reload()
    assert [(e.step, e.value) for e in acc.Scalars("landscape/errors")] == [(2, 1.0)]
    assert [e.step for e in acc.Scalars("landscape/best_value")] == [1, 3]
    assert b"no finite value" in acc.Tensors("landscape/error/text_summary")[0].tensor_proto.string_val[0]
    assert not list(tmp_path.glob("**/generation-000002.*"))


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    (dict(progress="no"), ValueError, r"`progress` should be True or False. Received 'no'"),
    (dict(save_to=""), ValueError, r"`save_to` should be None or a path stem .*Received ''"),
    (dict(save_to=123), ValueError, r"`save_to` should be None or a path stem .*Received 123"),
    (dict(metadata="notadict"), ValueError, r"`metadata` should be None or a mapping \(a dict\). Received 'notadict'"),
    (dict(metadata={"x": object()}, save_to="ls"), TypeError, r"`metadata` should be plain JSON"),
    (dict(resolution="5"), ValueError, r"`resolution` should be a number or a pair of numbers. Received '5'"),
    (dict(extent=-1.0), ValueError, r"`extent` should be a finite number > 0. Received -1.0"),
    (dict(title=3), ValueError, r"`title` should be None or a str. Received 3"),
    (dict(extra_scalars={"kappa": "big"}), ValueError, r"`extra_scalars` should map str names to numbers"),
    (dict(extra_scalars=[("kappa", 1.0)]), ValueError, r"`extra_scalars` should be None or a mapping"),
])
def test_take_slice_checks_every_argument_before_evaluating(tmp_path, monkeypatch, kwargs, error, match):
    monkeypatch.chdir(tmp_path)
    f = NoisySphere()
    args = {"extent": 1.0, "resolution": 3, **kwargs}
    with pytest.raises(error, match=match):
        take_slice(f, random_plane(f.center, seed=0), **args)
    assert f.simulated_steps == 7 and f.most_steps == 7  # not one point evaluated
    assert list(tmp_path.iterdir()) == []


def test_a_bad_extent_is_named_before_a_plane_of_another_dimension():
    """take_slice checks its own arguments first; the plane's dimension is evaluate's check, after them."""
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic

    f = IllConditionedQuadratic(dim=4, k=1, eps=0.1)
    with pytest.raises(ValueError, match="`extent`"):
        take_slice(f, random_plane(np.zeros(3), seed=0), extent=-1.0, resolution=5)
    with pytest.raises(ValueError, match="`plane` has dimension 3 but the objective takes 4"):
        take_slice(f, random_plane(np.zeros(3), seed=0), extent=1.0, resolution=5)
