"""Execution backends give the same grid; the chunk store keeps work across backends."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.grid.execution import run_chunks
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.pendulum import PendulumTrajectory


def test_run_chunks_reports_every_chunk_once():
    seen = {}
    chunks = [(i, np.full((3, 2), float(i))) for i in range(5)]
    run_chunks(lambda X: X.sum(axis=1), chunks, lambda i, v: seen.setdefault(i, v))
    assert sorted(seen) == list(range(5))
    np.testing.assert_array_equal(seen[4], [8.0, 8.0, 8.0])


def test_bad_backend_and_workers():
    with pytest.raises(ValueError, match="`backend` should be one of"):
        run_chunks(lambda X: X, [(0, np.zeros((1, 1)))], lambda i, v: None, backend="threads")
    with pytest.raises(ValueError, match="`workers` should be None or an int >= 1. Received 0"):
        run_chunks(lambda X: X, [(0, np.zeros((1, 1)))], lambda i, v: None, backend="processes", workers=0)


@pytest.mark.slow
def test_ray_backend_equals_inprocess_and_resumes(tmp_path):
    ray = pytest.importorskip("ray")
    f = PendulumTrajectory(40)
    plane = random_plane(f.center, seed=1)
    reference = evaluate(f, plane, extent=0.5, resolution=11, batch_size=16)
    try:
        first = evaluate(f, plane, extent=0.5, resolution=11, batch_size=16, backend="ray", workers=2,
                         chunk_dir=tmp_path)
        np.testing.assert_array_equal(first.values, reference.values)
        for suffix in (".npy", ".json"):
            (tmp_path / f"chunk-000003{suffix}").unlink()
        again = evaluate(f, plane, extent=0.5, resolution=11, batch_size=16, backend="ray", workers=2,
                         chunk_dir=tmp_path)
        assert again.metadata["n_evaluated_now"] == 16
        np.testing.assert_array_equal(again.values, reference.values)
    finally:
        ray.shutdown()


def test_chunks_are_taken_lazily_as_workers_free_up():
    drawn, seen = [], []

    def chunks():
        for i in range(10):
            drawn.append(i)
            yield i, np.full((2, 3), float(i))

    run_chunks(lambda X: X.sum(axis=1), chunks(), lambda i, v: seen.append((i, len(drawn), v[0])),
               backend="processes", workers=2)
    assert sorted(i for i, _, _ in seen) == list(range(10))
    assert all(v == 3.0 * i for i, _, v in seen)
    # at most 2 × workers chunks in flight: the k-th result arrives before chunk k + 4 is drawn
    assert all(n_drawn <= k + 4 for k, (_, n_drawn, _) in enumerate(seen))


def test_no_pool_starts_for_no_chunks(monkeypatch):
    import landscape_gym.grid.execution as execution

    def refuse(*args, **kwargs):
        raise AssertionError("a pool was started for nothing")

    monkeypatch.setattr(execution, "ProcessPoolExecutor", refuse)
    run_chunks(lambda X: X, iter([]), lambda i, v: None, backend="processes", workers=2)
