"""Hessians, condition numbers and kappa_2D against closed forms (section 10)."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.analysis import (
    condition_number,
    count_local_optima,
    fit_quadratic,
    hessian,
    kappa_2d,
    kappa_2d_from_slice,
    local_optima,
)
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.pendulum import PendulumTrajectory
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic, Rastrigin


def test_quadratic_hessian_and_kappa_closed_form():
    f = IllConditionedQuadratic(dim=6, k=2, eps=0.01)
    np.testing.assert_allclose(hessian(f), np.diag([2, 2, 0.02, 0.02, 0.02, 0.02]), atol=1e-12)
    assert condition_number(hessian(f)) == pytest.approx(100.0)


def test_rastrigin_and_bimodal_hessians_closed_form():
    # Rastrigin at 0: 2 + 40 pi^2 on the diagonal
    np.testing.assert_allclose(hessian(Rastrigin(3)), np.eye(3) * (2 + 40 * np.pi**2), rtol=1e-12)
    # bimodal at its mode 1: -exp(0)*I + 1*1^T terms of the second bump are tiny but present
    d = 2
    x = np.ones(d)
    g2 = 0.8 * np.exp(-0.5 * np.sum((x + 1) ** 2))
    expected = -np.eye(d) + g2 * (np.outer(x + 1, x + 1) - np.eye(d))
    np.testing.assert_allclose(hessian(Bimodal(d)), expected, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("seed", range(25))
def test_kappa_2d_never_exceeds_kappa(seed):
    rng = np.random.default_rng(seed)
    d = int(rng.integers(3, 60))
    q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    h = q @ np.diag(rng.uniform(0.01, 10.0, d)) @ q.T
    plane = random_plane(np.zeros(d), seed=seed)
    assert kappa_2d(h, plane) <= condition_number(h) * (1 + 1e-9)


@pytest.mark.parametrize("T", [20, 100])
def test_kappa_2d_of_pendulum_slices_never_exceeds_kappa(T):
    f = PendulumTrajectory(T)
    h = hessian(f)
    for seed in range(20):
        assert kappa_2d(h, random_plane(f.center, seed=seed)) <= condition_number(h)


def test_kappa_2d_k1_is_infinite_and_k_equals_d_is_one():
    """Section 10.2: k = 1 gives kappa_2D = inf, k = d gives 1 (eps = 0)."""
    for seed in range(5):
        plane = random_plane(np.zeros(10), seed=seed)
        assert kappa_2d(hessian(IllConditionedQuadratic(10, k=1)), plane) == np.inf
        assert kappa_2d(hessian(IllConditionedQuadratic(10, k=10)), plane) == pytest.approx(1.0)


def test_quadratic_fit_recovers_the_restricted_hessian():
    f = IllConditionedQuadratic(dim=8, k=3, eps=0.2)
    plane = random_plane(f.center, seed=4)
    ls = evaluate(f, plane, extent=1.0, resolution=21)
    fit = fit_quadratic(ls)
    np.testing.assert_allclose(fit["hessian"], plane.basis.T @ hessian(f) @ plane.basis, atol=1e-9)
    assert kappa_2d_from_slice(ls) == pytest.approx(kappa_2d(hessian(f), plane), rel=1e-8)
    assert fit["r2"] == pytest.approx(1.0)


def test_local_optima_counts():
    f = Rastrigin(2)
    from landscape_gym.grid.planes import plane_from_directions

    plane = plane_from_directions(np.zeros(2), [1.0, 0.0], [0.0, 1.0])
    # Rastrigin's local minima lie next to the integer lattice points (one per cell): on [-2.5, 2.5]^2 the 5 x 5
    # of them are inside the grid; on [-2, 2]^2 those of the outer ring lie on the border, which never counts.
    assert count_local_optima(evaluate(f, plane, extent=2.5, resolution=101)) == 25
    assert count_local_optima(evaluate(f, plane, extent=2.0, resolution=81)) == 9
    assert count_local_optima(evaluate(IllConditionedQuadratic(2, k=2), plane, 1.0, 11)) == 1
    assert local_optima(np.array([[1.0, 0.0, 1.0]]), "max").sum() == 0  # a one-row grid is all border


def test_local_optima_rule_border_nan_and_curves():
    bowl = np.add.outer(np.linspace(-1, 1, 5) ** 2, np.linspace(-1, 1, 5) ** 2)
    bowl[0, 0] = -1.0  # a corner lower than its neighbours: on the border, not an optimum
    assert local_optima(bowl).nonzero() == (np.array([2]), np.array([2]))
    assert local_optima(-bowl, "max").sum() == 1
    holed = bowl.copy()
    holed[2, 3] = np.nan  # a NaN neighbour does not count against the center; a NaN point is never an optimum
    assert local_optima(holed).nonzero() == (np.array([2]), np.array([2]))
    assert local_optima(np.array([3.0, 1.0, 2.0, 0.5, 4.0])).nonzero()[0].tolist() == [1, 3]
    assert local_optima(np.array([0.0, 1.0, 2.0])).sum() == 0  # a monotone curve has none
    assert local_optima(np.array([2.0, 1.0, 1.0, 2.0])).sum() == 0  # a flat bottom is not strictly better


def test_refined_optima_keeps_real_minima_where_they_are():
    from scipy.optimize import brentq

    from landscape_gym.analysis import other_optima, refined_optima
    from landscape_gym.grid.planes import plane_from_directions

    f = Rastrigin(2)
    plane = plane_from_directions(np.zeros(2), [1.0, 0.0], [0.0, 1.0])
    found = refined_optima(f, evaluate(f, plane, extent=2.5, resolution=101))
    assert len(found) == 25 and found[0] == (0.0, 0.0, 0.0)  # best first
    # Along one axis the minimum next to 1 solves d/dx [x² + 10 (1 − cos 2πx)] = 2x + 20π sin 2πx = 0.
    x1 = brentq(lambda x: 2 * x + 20 * np.pi * np.sin(2 * np.pi * x), 0.9, 1.1)
    a, b, value = next(m for m in found if m[0] > 0.5 and abs(m[1]) < 0.5)
    assert a == pytest.approx(x1, abs=1e-3) and abs(b) < 1e-3
    assert value == pytest.approx(x1**2 + 10 * (1 - np.cos(2 * np.pi * x1)), abs=1e-5)
    assert len(other_optima(found, evaluate(f, plane, extent=2.5, resolution=101))) == 24


def test_refined_optima_drops_the_grid_optima_of_a_narrow_valley():
    from landscape_gym.analysis import refined_optima
    from landscape_gym.grid.planes import plane_from_directions

    # x0² + 1e-4·x1² seen on a plane turned by 0.3 rad: a thin valley across the grid's rows. The grid finds
    # several points below their 8 neighbours along the valley floor; only the center is an optimum.
    f = IllConditionedQuadratic(dim=2, k=1, eps=1e-4)
    t = 0.3
    plane = plane_from_directions(np.zeros(2), [np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)])
    ls = evaluate(f, plane, 1.0, 21)
    assert count_local_optima(ls) > 1
    assert refined_optima(f, ls) == [(0.0, 0.0, 0.0)]


def test_hessian_refuses_black_box_objectives():
    from landscape_gym.objectives.base import Objective

    class BlackBox(Objective):
        def __init__(self):
            super().__init__(dim=2, center=np.zeros(2), sense="min", name="bb")

        def _evaluate(self, X):
            return X.sum(axis=1)

    with pytest.raises(TypeError, match="TorchObjective"):
        hessian(BlackBox())


def test_condition_number_bad_input():
    with pytest.raises(ValueError, match="square"):
        condition_number(np.ones((2, 3)))
