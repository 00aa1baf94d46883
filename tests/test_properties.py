"""Properties of the slicing core, over inputs drawn by hypothesis (derandomized, so CI sees the same examples).

- :func:`random_plane` keeps what each normalization promises: ``"unit"`` orthonormal; ``"mean_length"`` and
  ``"none"`` orthogonal (``"mean_length"`` both of the recorded mean length); ``"filter"`` and ``"layer"`` each
  group of the center's norm, orthogonal inside each group, biases zero or copied (or the plane refused as a
  line, which can happen only when every weight group has a single entry).
- :func:`evaluate` equals a plain Python loop over the grid points, one point at a time.
- :meth:`Landscape.save` then :func:`load_landscape` is the identity.
- a run killed after some chunks and run again equals one uninterrupted run, and evaluates only the rest.
"""

from __future__ import annotations

import math
import tempfile

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from landscape_gym.grid.landscape import Landscape, evaluate, grid_coordinates, load_landscape
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.base import Objective

SETTINGS = settings(derandomize=True, max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**32 - 1)


class Bowl(Objective):
    """``sum(w · x²) + sin(x_0)``: elementwise numpy only, so a batch equals its points one by one bit for bit."""

    def __init__(self, dim: int, fail_after: int | None = None):
        super().__init__(dim=dim, center=np.linspace(-1.0, 1.0, dim), sense="min", name="bowl")
        self.w = np.arange(1.0, dim + 1.0)
        self.fail_after, self.calls = fail_after, 0

    def _evaluate(self, X):
        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise RuntimeError("killed")
        return (self.w * X**2).sum(axis=1) + np.sin(X[:, 0])


# -- directions ------------------------------------------------------------------------------------------------
@SETTINGS
@given(dim=st.integers(2, 60), seed=seeds)
def test_unit_planes_are_orthonormal(dim, seed):
    p = random_plane(np.zeros(dim), seed=seed, normalization="unit")
    np.testing.assert_allclose([p.u @ p.u, p.v @ p.v, p.u @ p.v], [1.0, 1.0, 0.0], atol=1e-12)


@SETTINGS
@given(dim=st.integers(2, 60), seed=seeds, normalization=st.sampled_from(["mean_length", "none"]))
def test_mean_length_and_none_planes_are_orthogonal(dim, seed, normalization):
    p = random_plane(np.ones(dim), seed=seed, normalization=normalization)
    nu, nv = np.linalg.norm(p.u), np.linalg.norm(p.v)
    assert abs(p.u @ p.v) <= 1e-12 * nu * nv
    if normalization == "mean_length":
        np.testing.assert_allclose([nu, nv], p.info["mean_length"], rtol=1e-12)


shapes_lists = st.lists(st.one_of(
    st.tuples(st.integers(1, 4), st.integers(1, 5)),  # a weight matrix: filters are its rows
    st.tuples(st.integers(1, 6)),                      # a bias
), min_size=1, max_size=4).filter(lambda shapes: any(len(s) == 2 for s in shapes))


@SETTINGS
@given(shapes=shapes_lists, seed=seeds, normalization=st.sampled_from(["filter", "layer"]),
       bias=st.sampled_from(["zero", "copy"]))
def test_filter_and_layer_planes_take_the_centers_norms(shapes, seed, normalization, bias):
    sizes = [math.prod(s) for s in shapes]
    center = np.random.default_rng(seed).uniform(0.5, 2.0, sum(sizes))  # no zero filter
    try:
        p = random_plane(center, seed=seed, normalization=normalization, shapes=shapes, bias=bias)
    except ValueError as err:  # refused as a line, not a plane: possible only if every weight group has one entry
        assert "parallel" in str(err)
        assert all(s[1] == 1 if normalization == "filter" else s[0] * s[1] == 1 for s in shapes if len(s) == 2)
        return
    offset = 0
    for shape, size in zip(shapes, sizes, strict=True):
        groups = [(offset, offset + size)] if normalization == "layer" or len(shape) == 1 else [
            (offset + k * shape[1], offset + (k + 1) * shape[1]) for k in range(shape[0])]
        for a, b in groups:
            c, u, v = center[a:b], p.u[a:b], p.v[a:b]
            if len(shape) == 1:
                expected = np.zeros_like(c) if bias == "zero" else c
                np.testing.assert_array_equal(u, expected)
                np.testing.assert_array_equal(v, expected)
                continue
            np.testing.assert_allclose([np.linalg.norm(u), np.linalg.norm(v)], np.linalg.norm(c), rtol=1e-12)
            if b - a >= 2:
                assert abs(u @ v) <= 1e-12 * (c @ c)
        offset += size


# -- the grid --------------------------------------------------------------------------------------------------
grids = st.fixed_dictionaries({
    "dim": st.integers(2, 8),
    "seed": seeds,
    "extent": st.tuples(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3)),
    "resolution": st.tuples(st.integers(2, 7), st.integers(2, 7)),
    "batch_size": st.integers(1, 60),
})


@SETTINGS
@given(grid=grids)
def test_evaluate_equals_a_plain_loop(grid):
    f = Bowl(grid["dim"])
    plane = random_plane(f.center, seed=grid["seed"])
    ls = evaluate(f, plane, grid["extent"], grid["resolution"], batch_size=grid["batch_size"])
    alpha, beta = grid_coordinates(grid["extent"], grid["resolution"])
    for i, a in enumerate(alpha):
        for j, b in enumerate(beta):
            x = plane.center + a * plane.u + b * plane.v
            assert ls.values[i, j] == f(x[None])[0]


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**53, 2**53) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=8,
)


@SETTINGS
@given(grid=grids, nan_mask=st.integers(0, 2**49 - 1), sense=st.sampled_from(["min", "max"]),
       label=st.text(max_size=10), meta=st.dictionaries(st.text(max_size=6), json_values, max_size=4))
def test_save_then_load_is_the_identity(grid, nan_mask, sense, label, meta):
    f = Bowl(grid["dim"])
    plane = random_plane(f.center, seed=grid["seed"])
    alpha, beta = grid_coordinates(grid["extent"], grid["resolution"])
    values = np.random.default_rng(grid["seed"]).normal(size=(alpha.size, beta.size)) * 1e3
    bits = np.array([(nan_mask >> k) & 1 for k in range(values.size)], dtype=bool).reshape(values.shape)
    values[bits] = np.nan
    ls = Landscape(values=values, alpha=alpha, beta=beta, plane=plane, sense=sense, label=label,
                   objective=f.metadata(), metadata=meta)
    with tempfile.TemporaryDirectory() as folder:
        back = load_landscape(ls.save(f"{folder}/ls"))
    for name in ("values", "alpha", "beta"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ls, name))
    for name in ("center", "u", "v"):
        np.testing.assert_array_equal(getattr(back.plane, name), getattr(plane, name))
    assert (back.sense, back.label, back.objective, back.metadata) == (sense, label, ls.objective, meta)
    assert back.plane.to_dict() == plane.to_dict()


@SETTINGS
@given(grid=grids, killed_after=st.integers(0, 12), backend=st.sampled_from(["inprocess", "processes"]))
def test_resume_after_a_kill_equals_a_full_run(grid, killed_after, backend):
    event(f"backend {backend}")
    f = Bowl(grid["dim"])
    plane = random_plane(f.center, seed=grid["seed"])
    args = (plane, grid["extent"], grid["resolution"])
    full = evaluate(f, *args, batch_size=grid["batch_size"])
    n_chunks = -(-full.values.size // grid["batch_size"])
    with tempfile.TemporaryDirectory() as store:
        killed = Bowl(grid["dim"], fail_after=killed_after)  # in a pool, each worker counts its own calls
        raised = False
        try:
            evaluate(killed, *args, batch_size=grid["batch_size"], chunk_dir=store, backend=backend, workers=2)
        except RuntimeError as err:
            raised = str(err) == "killed"
        assert raised == (killed_after < n_chunks) or backend == "processes"
        again = evaluate(Bowl(grid["dim"]), *args, batch_size=grid["batch_size"], chunk_dir=store)
    np.testing.assert_array_equal(again.values, full.values)
    if backend == "inprocess":  # chunks finish in order: exactly the first ones are kept
        kept = min(killed_after, n_chunks) * grid["batch_size"]
        assert again.metadata["n_evaluated_now"] == max(full.values.size - kept, 0)
