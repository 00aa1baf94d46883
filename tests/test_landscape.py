"""The grid: batching, chunk store and resume, NaN handling, save/load, bad files and grids too large."""

from __future__ import annotations

import io
import json
import tracemalloc

import numpy as np
import pytest

from landscape_gym.grid.landscape import Landscape, evaluate, grid_coordinates, load_landscape
from landscape_gym.grid.planes import plane_from_directions, random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.pendulum import PendulumTrajectory
from landscape_gym.objectives.synthetic import IllConditionedQuadratic


class Counting(Objective):
    """A sphere that records the batch sizes it is called with and can fail at some points."""

    def __init__(self, dim=4, fail_above=None):
        super().__init__(dim=dim, center=np.zeros(dim), sense="max", name="counting", label="return")
        self.batches = []
        self.fail_above = fail_above

    def _evaluate(self, X):
        self.batches.append(len(X))
        v = -(X**2).sum(axis=1) - 5.0  # negative returns: NaN must not be confused with <= 0
        if self.fail_above is not None:
            v[(X**2).sum(axis=1) > self.fail_above] = np.inf
        return v


def test_grid_values_are_the_objective_at_the_plane_points():
    f = PendulumTrajectory(20)
    plane = random_plane(f.center, seed=0)
    ls = evaluate(f, plane, extent=0.5, resolution=(7, 5), batch_size=8)
    for i in (0, 3, 6):
        for j in (0, 2, 4):
            x = plane.center + ls.alpha[i] * plane.u + ls.beta[j] * plane.v
            assert ls.values[i, j] == pytest.approx(f(x[None])[0], rel=1e-13)
    assert ls.values.shape == (7, 5) and ls.center_index == (3, 2)


def test_points_go_in_batches_never_one_by_one():
    f = Counting()
    evaluate(f, random_plane(f.center, seed=0), resolution=10, batch_size=32)
    assert f.batches == [32, 32, 32, 4]


def test_failed_points_are_nan_and_negative_values_are_kept():
    f = Counting(fail_above=0.5)
    ls = evaluate(f, random_plane(f.center, seed=0), extent=1.0, resolution=9)
    assert np.isnan(ls.values).any()
    finite = ls.values[np.isfinite(ls.values)]
    assert (finite < 0).all()
    assert ls.metadata["n_failed"] == int(np.isnan(ls.values).sum())
    assert ls.best_value == pytest.approx(-5.0)


def test_save_load_round_trip(tmp_path):
    f = IllConditionedQuadratic(5, k=2, eps=0.1)
    ls = evaluate(f, random_plane(f.center, seed=3, normalization="mean_length"), extent=2.0, resolution=6)
    path = ls.save(tmp_path / "sub" / "slice")
    assert path.name == "slice.npz" and (tmp_path / "sub" / "slice.json").exists()
    back = load_landscape(path)
    np.testing.assert_array_equal(back.values, ls.values)
    np.testing.assert_array_equal(back.plane.u, ls.plane.u)
    assert back.sense == "min" and back.plane.seed == 3 and back.plane.normalization == "mean_length"
    assert back.objective["eps"] == 0.1
    doc = json.loads((tmp_path / "sub" / "slice.json").read_text())
    assert "numpy" in doc["metadata"]["versions"]
    assert not list((tmp_path / "sub").glob("*.tmp"))


def test_chunk_store_resumes_without_recomputing(tmp_path):
    f = Counting()
    plane = random_plane(f.center, seed=0)
    first = evaluate(f, plane, resolution=6, batch_size=10, chunk_dir=tmp_path)
    assert sum(f.batches) == 36
    for suffix in (".npy", ".json"):  # as if the run had been killed before this chunk
        (tmp_path / f"chunk-000002{suffix}").unlink()
    f.batches.clear()
    again = evaluate(f, plane, resolution=6, batch_size=10, chunk_dir=tmp_path)
    assert f.batches == [10]
    np.testing.assert_array_equal(first.values, again.values)
    with pytest.raises(ValueError, match="different landscape"):
        evaluate(f, random_plane(f.center, seed=1), resolution=6, batch_size=10, chunk_dir=tmp_path)


def test_process_backend_equals_inprocess():
    f = PendulumTrajectory(30)
    plane = random_plane(f.center, seed=2)
    a = evaluate(f, plane, resolution=9, batch_size=20)
    b = evaluate(f, plane, resolution=9, batch_size=20, backend="processes", workers=2)
    np.testing.assert_array_equal(a.values, b.values)


def test_blur_keeps_nan_and_smooths():
    f = Counting(fail_above=0.8)
    ls = evaluate(f, random_plane(f.center, seed=0), extent=1.0, resolution=15)
    blurred = ls.blurred(1.0)
    assert np.array_equal(np.isnan(blurred.values), np.isnan(ls.values))
    assert np.nanstd(np.diff(blurred.values, axis=0)) < np.nanstd(np.diff(ls.values, axis=0))


@pytest.mark.parametrize("kwargs,match", [
    ({"resolution": 1}, "`resolution` should be an int >= 2. Received 1"),
    ({"resolution": 5.0}, "`resolution` should be an int >= 2. Received 5.0"),
    ({"resolution": (5, 5, 5)}, "`resolution` should be a scalar or a pair"),
    ({"extent": 0.0}, "`extent` should be a finite number > 0. Received 0.0"),
    ({"extent": -1.0}, "`extent` should be a finite number > 0"),
    ({"extent": (1.0, float("inf"))}, "`extent` should be a finite number > 0. Received inf"),
    ({"batch_size": 0}, "`batch_size` should be an int >= 1. Received 0"),
    ({"workers": 0}, "`workers` should be None or an int >= 1"),
    ({"backend": "gpu"}, "`backend` should be one of"),
])
def test_bad_grid_arguments(kwargs, match):
    f = IllConditionedQuadratic(3)
    with pytest.raises(ValueError, match=match):
        evaluate(f, random_plane(f.center, seed=0), **kwargs)


def test_bad_arguments_fail_before_the_chunk_store_is_written(tmp_path):
    f = IllConditionedQuadratic(3)
    with pytest.raises(ValueError, match="`backend`"):
        evaluate(f, random_plane(f.center, seed=0), chunk_dir=tmp_path / "chunks", backend="gpu")
    assert not (tmp_path / "chunks").exists()


def test_dimension_mismatch():
    with pytest.raises(ValueError, match="dimension"):
        evaluate(IllConditionedQuadratic(3), random_plane(np.zeros(4), seed=0))
    with pytest.raises(ValueError, match="`resolution`"):
        grid_coordinates(1.0, (3, 1))


# -- files -------------------------------------------------------------------------------------------------------
def _saved(tmp_path):
    f = IllConditionedQuadratic(3)
    ls = evaluate(f, random_plane(f.center, seed=0), resolution=3)
    return ls.save(tmp_path / "ls")


def _npz_bytes(**arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@pytest.mark.parametrize("suffix,damage,match", [
    (".npz", lambda b: b"", "not a readable landscape file"),
    (".npz", lambda b: b[: len(b) // 2], "not a readable landscape file .*BadZipFile"),
    (".npz", lambda b: b"hello, not numpy", "not a readable landscape file"),
    (".npz", lambda b: b[:100] + bytes([b[100] ^ 0xFF]) + b[101:], "not a readable landscape file"),
    (".npz", lambda b: _npz_bytes(values=np.zeros((3, 3))), r"lacks \['alpha'"),
    (".json", lambda b: b[: len(b) // 2], "not a readable landscape file .*JSONDecodeError"),
    (".json", lambda b: b"\xff\xfe", "not a readable landscape file .*UnicodeDecodeError"),
    (".json", lambda b: b"[1, 2, 3]", "not a landscape file written by Landscape.save"),
    (".json", lambda b: json.dumps({**json.loads(b), "sense": "up"}).encode(), "do not make a landscape"),
])
def test_bad_landscape_files_raise_an_error_naming_the_file(tmp_path, suffix, damage, match):
    path = _saved(tmp_path).with_suffix(suffix)
    path.write_bytes(damage(path.read_bytes()))
    with pytest.raises(ValueError, match=match) as info:
        load_landscape(tmp_path / "ls.npz")
    assert str(tmp_path / "ls") in str(info.value)


def test_a_single_array_in_place_of_the_npz(tmp_path):
    path = _saved(tmp_path)
    with open(path, "wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(ValueError, match=f"{path} is not a readable landscape file .*single .npy array"):
        load_landscape(path)


@pytest.mark.parametrize("missing", [".npz", ".json"])
def test_a_missing_landscape_file_is_named(tmp_path, missing):
    path = _saved(tmp_path).with_suffix(missing)
    path.unlink()
    with pytest.raises(FileNotFoundError, match=f"landscape file {path} does not exist"):
        load_landscape(tmp_path / "ls")


def test_save_writes_nothing_when_the_metadata_is_not_json(tmp_path):
    ls = load_landscape(_saved(tmp_path))
    bad = Landscape(values=ls.values, alpha=ls.alpha, beta=ls.beta, plane=ls.plane, metadata={"x": object()})
    with pytest.raises(TypeError, match="`metadata`.*not JSON serializable"):
        bad.save(tmp_path / "bad")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ls.json", "ls.npz"]


# -- grid sizes ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("resolution", [20_000, (2, 10**8 // 2 + 1), (10**9, 2)])
def test_a_grid_too_large_is_refused_before_anything_is_allocated(resolution):
    f = IllConditionedQuadratic(3)
    plane = random_plane(f.center, seed=0)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"`resolution` should give at most 100000000 grid points"):
            evaluate(f, plane, resolution=resolution)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20  # far below the 800 MB+ that the values alone would take


def test_a_batch_too_large_for_memory_is_refused():
    f = Counting(dim=10**6)
    with pytest.raises(ValueError, match=r"`batch_size` should give batches of points that fit in memory"):
        evaluate(f, random_plane(f.center, seed=0), resolution=1000, batch_size=10**6)
    assert f.batches == []


@pytest.mark.parametrize("extent,match", [
    (1e308, r"`extent` should be at most 8.988e\+307"),
    ((1.0, 2e308), r"`extent` should be a finite number > 0. Received inf"),  # 2e308 is inf in float64
])
def test_an_extent_beyond_float64_names_extent(extent, match):
    f = IllConditionedQuadratic(3)
    with pytest.raises(ValueError, match=match):
        evaluate(f, random_plane(f.center, seed=0), extent=extent, resolution=3)


def test_grid_points_that_overflow_on_the_plane_name_extent():
    f = IllConditionedQuadratic(3)
    plane = plane_from_directions(np.full(3, 1e308), [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match=r"`extent` should keep the grid points within float64"):
        evaluate(f, plane, extent=8e307, resolution=3)


def test_a_plane_of_the_wrong_type():
    with pytest.raises(TypeError, match="`plane` should be a landscape_gym Plane"):
        evaluate(IllConditionedQuadratic(3), np.zeros(3))
