"""ObjectiveWrapper: a wrapped objective's contract, values, statistics and other attributes pass through."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from landscape_gym.grid.slicing import BudgetedObjective
from landscape_gym.objectives.base import Objective, ObjectiveWrapper
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.objectives.trajectory import TrajectoryObjective

PENDULUM_ID = "landscape_gym/InvertedPendulum-v0"


class Counted(ObjectiveWrapper):
    """Counts the batches it passes on (what a user's wrapper typically adds)."""

    batches = 0

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        self.batches += 1
        return self.objective(X)


def test_values_contract_and_metadata_are_the_wrapped_objectives():
    f = IllConditionedQuadratic(dim=3, k=2, eps=0.1)
    w = Counted(f)
    X = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_array_equal(w(X), f(X))
    assert (w.dim, w.sense, w.name, w.label, w.metadata()) == (f.dim, f.sense, f.name, f.label, f.metadata())
    np.testing.assert_array_equal(w.center, f.center)
    assert w.batches == 1 and w.unwrapped is f


def test_episode_statistics_and_counters_pass_through():
    f = TrajectoryObjective(PENDULUM_ID, horizon_steps=6)
    w = Counted(Counted(f))  # wrappers stack
    X = np.zeros((2, f.dim))
    values, stats = w.evaluate_with_diagnostics(X)
    ref_values, ref_stats = f.evaluate_with_diagnostics(X)
    np.testing.assert_array_equal(values, ref_values)
    assert w.diagnostic_names == f.diagnostic_names and set(stats) == set(ref_stats)
    assert w.simulated_steps == f.simulated_steps == 2 * 2 * 6  # read from the innermost objective
    assert w.unwrapped is f


def test_a_missing_attribute_names_the_wrapped_objective():
    w = Counted(IllConditionedQuadratic(dim=2, k=1, eps=0.1))
    with pytest.raises(AttributeError, match="no_such_thing"):
        w.no_such_thing  # noqa: B018


def test_only_objectives_are_wrapped():
    with pytest.raises(TypeError, match="`objective` should be a landscape_gym Objective. Received function"):
        ObjectiveWrapper(lambda X: X)


def test_wrappers_pickle():
    w = BudgetedObjective(IllConditionedQuadratic(dim=2, k=1, eps=0.1), deadline=None)
    back = pickle.loads(pickle.dumps(w))
    X = np.ones((2, 2))
    np.testing.assert_array_equal(back(X), w(X))
    assert isinstance(back, Objective) and back.cut == 0
