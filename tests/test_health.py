"""The health numbers of a slice against values derived by hand: planes, bowls, ripples, a known spectrum, a cliff."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.analysis.health import (
    GRID_HEALTH,
    PROBE_HEALTH,
    grid_health,
    landscape_health,
    probe_health,
    roughness,
    top_curvature,
)
from landscape_gym.grid.landscape import Landscape, evaluate
from landscape_gym.grid.planes import Plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import IllConditionedQuadratic

AXES = Plane(center=np.zeros(2), u=np.array([1.0, 0.0]), v=np.array([0.0, 1.0]), kind="custom")


def _grid(values: np.ndarray, extent: float = 1.0) -> Landscape:
    a = np.linspace(-extent, extent, values.shape[0])
    return Landscape(alpha=a, beta=np.linspace(-extent, extent, values.shape[1]), values=values, plane=AXES)


class Quadratic(Objective):
    """f(x) = ½ xᵀ A x + bᵀx with a given symmetric A: its Hessian is A everywhere."""

    def __init__(self, a: np.ndarray, b: np.ndarray | None = None) -> None:
        super().__init__(dim=a.shape[0], center=np.zeros(a.shape[0]), sense="min", name="quadratic")
        self.a, self.b = a, np.zeros(a.shape[0]) if b is None else b

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return 0.5 * np.einsum("ki,ij,kj->k", X, self.a, X) + X @ self.b


class Cliff(Objective):
    """A reward rising along e_1 by 1 per unit that falls by 10 at x_1 = 0.5: one cliff along its gradient."""

    def __init__(self, dim: int = 4) -> None:
        super().__init__(dim=dim, center=np.zeros(dim), sense="max", name="cliff")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return X[:, 0] + np.where(X[:, 0] < 0.5, 10.0, 0.0)


@pytest.mark.parametrize("slope", [(1.0, 0.0), (1.0, 2.0), (-3.0, 0.5)])
def test_any_plane_has_roughness_one(slope):
    a = np.linspace(-1, 1, 7)
    assert roughness(_grid(slope[0] * a[:, None] + slope[1] * a[None, :])) == pytest.approx(1.0)


def test_a_bowl_inside_the_slice_has_roughness_two_and_ripples_more():
    a = np.linspace(-1, 1, 9)
    assert roughness(_grid(a[:, None] ** 2 + a[None, :] ** 2)) == pytest.approx(2.0)
    ripples = np.cos(2 * np.pi * a)[:, None] + 0 * a[None, :]  # 4 ups and 4 downs of height 1 over a range of 2
    assert roughness(_grid(ripples)) == pytest.approx(4.0)
    assert roughness(_grid(np.ones((5, 5)))) == 0.0


def test_roughness_leaves_out_pairs_with_a_nan():
    a = np.linspace(-1, 1, 5)
    v = a[:, None] + 0 * a[None, :]
    v[2, 2] = np.nan
    # along axis 0, five lines of four steps of 0.5 over a range of 2; the NaN's line keeps two of its steps
    assert roughness(_grid(v)) == pytest.approx((4 * 2.0 + 1.0) / 5 / 2)


def test_grid_health_of_a_quadratic_and_of_a_noisy_bowl():
    f = IllConditionedQuadratic(dim=2, k=1, eps=0.01)
    health = grid_health(evaluate(f, AXES, resolution=9))
    assert set(health) == set(GRID_HEALTH)
    assert health["kappa_2d"] == pytest.approx(100.0) and health["local_optima_blurred"] == 1.0
    a = np.linspace(-1, 1, 15)
    bowl = a[:, None] ** 2 + a[None, :] ** 2
    i, j = np.indices(bowl.shape)
    noisy = bowl + 0.3 * ((i % 2 == 1) | (j % 2 == 1))  # bumps: an optimum at every point of even (i, j)
    ls = _grid(noisy)
    from landscape_gym.analysis import count_local_optima

    assert count_local_optima(ls) > 5 and grid_health(ls)["local_optima_blurred"] == 1.0
    assert grid_health(ls)["roughness"] > 2.5  # the checkerboard adds its height at every step


def test_top_curvature_of_a_known_spectrum_and_its_error_bound():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((60, 60)))
    spectrum = np.concatenate([[10.0], rng.uniform(0.0, 1.0, 59)])
    f = Quadratic(q @ np.diag(spectrum) @ q.T)
    value, residual = top_curvature(f, np.zeros(60), n_products=8)
    assert abs(value - 10.0) <= 0.01 * 10.0
    assert abs(value - 10.0) <= residual * abs(value) + 1e-9  # the residual holds the true error
    # a negative curvature of larger magnitude is the one found (largest |λ|)
    value, _ = top_curvature(Quadratic(q @ np.diag(-2 * spectrum) @ q.T), np.zeros(60), n_products=8)
    assert value == pytest.approx(-20.0, rel=0.01)


@pytest.mark.parametrize("seed", range(8))
def test_top_curvature_of_a_clustered_spectrum_keeps_its_documented_promises(seed):
    # the top eigenvalue 10 just above a cluster up to 9.5: 6 steps may settle below the top, with a small residual
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((80, 80)))
    spectrum = np.concatenate([[10.0], rng.uniform(-1.0, 9.5, 79)])
    value, residual = top_curvature(Quadratic(q @ np.diag(spectrum) @ q.T), np.zeros(80), n_products=6, seed=seed)
    assert abs(value) <= 10.0 + 1e-9  # a Ritz value never exceeds the largest |λ|: an underestimate
    nearest = np.abs(spectrum - value).min()
    assert nearest <= residual * abs(value) + 1e-9  # some eigenvalue lies within the residual, maybe not the top


def test_roughness_of_a_slice_cut_to_its_center_row_is_that_row_s():
    a = np.linspace(-1, 1, 9)
    bowl = a[:, None] ** 2 + a[None, :] ** 2
    cut = np.full_like(bowl, np.nan)
    cut[4] = bowl[4]  # a time budget keeps the batch of the center (one grid row)
    assert roughness(_grid(cut)) == pytest.approx(2.0)  # down and up along the row, over its own range
    off_center = (a[:, None] - 0.5) ** 2 + 0 * a[None, :]
    assert 1.0 < roughness(_grid(off_center)) < 2.0


def test_probe_arguments_are_checked_and_failed_evaluations_give_nan():
    f = Cliff()
    with pytest.raises(ValueError, match="`drop_fraction`"):
        probe_health(f, probes="gradient_line", drop_fraction=2)
    with pytest.raises(ValueError, match="`step`"):
        probe_health(f, probes="curvature", step=-1.0)

    class Broken(Objective):
        def __init__(self) -> None:
            super().__init__(dim=3, center=np.zeros(3), sense="min", name="broken")

        def _evaluate(self, X: np.ndarray) -> np.ndarray:
            return np.full(len(X), np.nan)

    health = probe_health(Broken())
    assert all(np.isnan(v) for v in health.values()) and len(health) == 4


def test_top_curvature_by_autograd_equals_finite_differences():
    f = IllConditionedQuadratic(dim=30, k=3, eps=0.01)
    auto, auto_residual = top_curvature(f, np.ones(30), method="autograd")
    fd, _ = top_curvature(f, np.ones(30), method="fd")
    assert auto == pytest.approx(2.0, rel=1e-9) and auto_residual < 1e-9 and fd == pytest.approx(2.0, rel=1e-6)


def test_the_gradient_line_finds_the_one_cliff():
    health = probe_health(Cliff(), probes="gradient_line", line_extent=1.0, line_points=21)
    assert set(health) == set(PROBE_HEALTH["gradient_line"])
    assert health["gradient_cliffs"] == 1.0 and health["gradient_norm"] == pytest.approx(1.0, rel=1e-6)
    smooth = probe_health(Cliff(), probes="gradient_line", line_extent=0.4)  # stops short of the cliff
    assert smooth["gradient_cliffs"] == 0.0


def test_probes_together_and_a_zero_gradient():
    f = Quadratic(np.diag([4.0, 1.0, 0.5]))  # at its minimum: no gradient to walk along
    health = landscape_health(evaluate(f, Plane(center=np.zeros(3), u=np.eye(3)[0], v=np.eye(3)[1], kind="custom"),
                                       resolution=5), f, probes=True)
    assert np.isnan(health["gradient_cliffs"]) and health["top_curvature"] == pytest.approx(4.0, rel=1e-4)
    assert set(health) == set(GRID_HEALTH) | {n for names in PROBE_HEALTH.values() for n in names}


def test_bad_input_names_the_argument():
    f = Cliff()
    with pytest.raises(ValueError, match="`probes`"):
        probe_health(f, probes=["gradient", "curvature"])
    with pytest.raises(ValueError, match="`objective`"):
        landscape_health(evaluate(f, Plane(center=np.zeros(4), u=np.eye(4)[0], v=np.eye(4)[1], kind="custom"),
                                  resolution=3), probes=("curvature",))
    with pytest.raises(TypeError, match="`landscape` should be a landscape_gym Landscape"):
        roughness(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="`n_products`"):
        top_curvature(f, n_products=0)
    with pytest.raises(ValueError, match="`probes`"):
        probe_health(f, probes=3)


def test_hessian_health_reads_the_plane_of_a_black_box():
    from landscape_gym.analysis.curvature import hessian_plane
    from landscape_gym.analysis.health import hessian_health

    plane = hessian_plane(Quadratic(np.diag([5.0, 2.0, 1.0, 0.25])), method="fd")
    health = hessian_health(plane)
    assert health["hessian_eigenvalue_u"] == pytest.approx(5.0, rel=1e-6)
    assert health["hessian_eigenvalue_v"] == pytest.approx(0.25, rel=1e-6)
    assert health["hessian_kappa"] == pytest.approx(20.0, rel=1e-5)
    assert np.isnan(hessian_health(AXES)["hessian_kappa"])
