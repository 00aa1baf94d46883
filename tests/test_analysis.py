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
    ls = evaluate(f, plane, extent=2.0, resolution=81)
    # Rastrigin in 2D on [-2, 2]^2 has its local minima at the integer lattice points: 5 x 5 = 25
    assert count_local_optima(ls) == 25
    assert count_local_optima(evaluate(IllConditionedQuadratic(2, k=2), plane, 1.0, 11)) == 1
    assert local_optima(np.array([[1.0, 0.0, 1.0]]), "max").sum() == 2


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
