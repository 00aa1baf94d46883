"""Gradients, Hessian-vector products and Lanczos eigenpairs against closed forms, known spectra and dense Hessians.

Every reference is independent of the code under test: closed-form quadratics with a chosen spectrum, the §10
quadratic (Hessian ``diag(2, …, 2ε)``), and ``analysis.hessian`` (torch's dense autograd Hessian) for the pendulum.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from landscape_gym.analysis import condition_number, hessian, kappa_2d
from landscape_gym.analysis.curvature import (
    CurvatureWarning,
    Eigenpairs,
    default_step,
    gradient,
    hessian_plane,
    hvp,
    top_eigenpairs,
)
from landscape_gym.grid.planes import eigenvector_plane, random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.pendulum import PendulumTrajectory
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.objectives.torch_objective import TorchObjective


class BlackBox(Objective):
    """Any objective seen through values only (no torch_forward), counting calls and evaluated points."""

    def __init__(self, inner: Objective) -> None:
        super().__init__(dim=inner.dim, center=inner.center, sense=inner.sense, name=f"blackbox:{inner.name}")
        self.inner, self.calls, self.points = inner, 0, 0

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        self.calls += 1
        self.points += len(X)
        return self.inner(X)


class RotatedQuadratic(TorchObjective):
    """``½ xᵀ A x + 3`` with ``A = Q diag(spectrum) Qᵀ`` for a random rotation Q: the Hessian is A everywhere."""

    def __init__(self, spectrum: np.ndarray, seed: int = 0) -> None:
        d = len(spectrum)
        super().__init__(dim=d, center=np.zeros(d), sense="min", name="rotated_quadratic")
        self.q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((d, d)))
        self.spectrum = np.asarray(spectrum, dtype=float)
        self.a = (self.q * self.spectrum) @ self.q.T

    def torch_forward(self, X):
        import torch

        return 0.5 * ((X @ torch.as_tensor(self.a)) * X).sum(dim=1) + 3.0


class EpisodeQuadratic(Objective):
    """Mean over 4 "episodes" of ``Σ w_i (x_i − ξ_ei)²``: random targets ξ, Hessian ``2 diag(w)`` for fixed ξ.

    ``fresh=False``: ξ from ``default_rng(seed)`` at every call, the same for every point (common random numbers,
    as the project's objectives do). ``fresh=True``: new ξ for every point and call.
    """

    def __init__(self, weights: np.ndarray, fresh: bool, seed: int = 0) -> None:
        super().__init__(dim=len(weights), center=np.zeros(len(weights)), sense="min", name="episode_quadratic")
        self.w, self.fresh, self.seed = np.asarray(weights, float), fresh, seed
        self.rng = np.random.default_rng(seed + 1)

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        if self.fresh:
            xi = self.rng.standard_normal((len(X), 4, self.dim))
        else:
            xi = np.broadcast_to(np.random.default_rng(self.seed).standard_normal((4, self.dim)), (len(X), 4, self.dim))
        return (self.w * (X[:, None, :] - xi) ** 2).sum(axis=2).mean(axis=1)


def _quiet(fn, *args, **kwargs):
    """Call ``fn`` and return (result, the CurvatureWarnings it raised)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, [w for w in caught if issubclass(w.category, CurvatureWarning)]


# -- gradients and products ------------------------------------------------------------------------------------
def test_default_steps_balance_truncation_and_rounding():
    eps = np.finfo(float).eps
    assert default_step(np.zeros(4), 1) == pytest.approx(eps ** (1 / 3))
    assert default_step(np.full(4, 5.0), 2) == pytest.approx(eps**0.25 * 10.0)  # ||x|| = 10


def test_gradient_closed_form_and_one_call():
    f = IllConditionedQuadratic(dim=8, k=3, eps=0.1)
    x = np.random.default_rng(0).standard_normal(8)
    np.testing.assert_allclose(gradient(f, x), 2 * f.weights * x, rtol=1e-12)
    box = BlackBox(f)
    np.testing.assert_allclose(gradient(box, x), 2 * f.weights * x, rtol=1e-8)
    assert (box.calls, box.points) == (1, 2 * 8 + 2)  # 2d perturbations and x twice, in one call


def test_gradient_fd_matches_autograd_on_the_pendulum():
    f = PendulumTrajectory(horizon=20)
    x = 0.05 * np.random.default_rng(1).standard_normal(20)
    np.testing.assert_allclose(gradient(f, x, method="fd"), gradient(f, x), rtol=1e-6, atol=1e-9)


def test_hvp_closed_form_one_batched_call():
    f = RotatedQuadratic(np.linspace(0.5, 4.0, 12))
    x = np.random.default_rng(2).standard_normal(12)
    V = np.random.default_rng(3).standard_normal((5, 12))
    np.testing.assert_allclose(hvp(f, x, V), V @ f.a, rtol=1e-10, atol=1e-12)
    box = BlackBox(f)
    np.testing.assert_allclose(hvp(box, x, V), V @ f.a, rtol=1e-6, atol=1e-6)
    assert (box.calls, box.points) == (1, 4 * 12 * 5 + 2)
    assert hvp(box, x, V[0]).shape == (12,)
    np.testing.assert_array_equal(hvp(box, x, np.zeros((2, 12))), np.zeros((2, 12)))


def test_hvp_matches_the_dense_pendulum_hessian():
    f = PendulumTrajectory(horizon=30)
    x = 0.02 * np.random.default_rng(4).standard_normal(30)
    V = np.random.default_rng(5).standard_normal((3, 30))
    expected = V @ hessian(f, x)
    np.testing.assert_allclose(hvp(f, x, V, method="autograd"), expected, rtol=1e-10, atol=1e-10)
    fd = hvp(f, x, V, method="fd")
    assert np.abs(fd - expected).max() <= 1e-6 * np.abs(expected).max()


def test_common_random_numbers_give_the_exact_hessian_fresh_noise_warns():
    w = np.array([1.0, 0.5, 2.0, 0.1])
    V = np.eye(4)
    crn, caught = _quiet(hvp, EpisodeQuadratic(w, fresh=False), np.ones(4), V)
    np.testing.assert_allclose(crn, 2 * np.diag(w), atol=1e-6)
    assert not caught
    fresh, caught = _quiet(hvp, EpisodeQuadratic(w, fresh=True), np.ones(4), V)
    assert caught and "not repeatable" in str(caught[0].message)
    assert np.abs(fresh - 2 * np.diag(w)).max() > 1.0  # the differences measure noise


# -- Lanczos against dense Hessians ------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["autograd", "fd"])
@pytest.mark.parametrize("horizon", [10, 20, 50, 100, 200])
def test_lanczos_extremes_match_the_dense_pendulum_hessian(horizon, method):
    f = PendulumTrajectory(horizon=horizon)
    lam = np.linalg.eigvalsh(hessian(f))
    r, caught = _quiet(top_eigenpairs, f, method=method, solver="lanczos")
    assert r.solver == "lanczos" and r.converged and r.resolvable and not caught
    np.testing.assert_allclose(r.eigenvalues, lam[[0, -1]], rtol=0.01)
    assert r.kappa == pytest.approx(condition_number(hessian(f)), rel=0.02)
    assert r.kappa_kind == "condition_number"
    assert r.n_calls == r.n_products - 1  # one product per Lanczos call, two eigenvectors in the check call
    per_call = 4 * horizon + 2 if method == "fd" else 1
    assert r.n_evaluations == per_call * (r.n_calls - 1) + (4 * horizon * 2 + 2 if method == "fd" else 2)


@pytest.mark.parametrize("method", ["autograd", "fd"])
@pytest.mark.parametrize("eps", [1e-2, 1e-4, 1e-6])
def test_lanczos_on_the_section_10_quadratic(eps, method):
    f = IllConditionedQuadratic(dim=100, k=10, eps=eps)  # spectrum {2 (×10), 2ε (×90)}, κ = 1/ε
    r, caught = _quiet(top_eigenpairs, f, np.ones(100), method=method)
    np.testing.assert_allclose(r.eigenvalues, [2 * eps, 2.0], rtol=0.01)
    assert r.kappa == pytest.approx(1 / eps, rel=0.01) and r.resolvable and not caught


def test_fd_resolvability_flag_agrees_with_the_true_error():
    """Off the optimum (f ≈ 10) FD noise is ≈ 1e-8: λ_min = 2ε resolves for κ ≤ 1e6, not beyond; autograd always."""
    outcomes = {}
    for eps in [1e-5, 1e-6, 1e-7, 1e-8, 1e-10]:
        f = IllConditionedQuadratic(dim=100, k=10, eps=eps)
        r, caught = _quiet(top_eigenpairs, f, np.ones(100), method="fd")
        error = abs(r.eigenvalues[0] - 2 * eps) / (2 * eps)
        assert r.resolvable == (error < 0.01), (eps, error, r.relative_errors)
        assert bool(caught) == (not r.resolvable)
        outcomes[eps] = r.resolvable
        if caught:
            text = str(caught[0].message)
            assert "is not resolved" in text and "finite-difference noise" in text and "κ ≈" in text
            assert r.resolvable_kappa < 1 / eps and r.reasons
        exact, caught = _quiet(top_eigenpairs, f, np.ones(100), method="autograd")
        assert exact.resolvable and not caught and exact.eigenvalues[0] == pytest.approx(2 * eps, rel=0.01)
    assert outcomes == {1e-5: True, 1e-6: True, 1e-7: False, 1e-8: False, 1e-10: False}
    # At the optimum the values vanish with the perturbations, so rounding is relative to λ_max: κ = 1e10 resolves.
    r, caught = _quiet(top_eigenpairs, IllConditionedQuadratic(dim=100, k=10, eps=1e-10), np.zeros(100), method="fd")
    assert r.resolvable and not caught and r.kappa == pytest.approx(1e10, rel=0.01)


# -- known spectra: which, signs, eigenvectors --------------------------------------------------------------------
def _aligned(a: np.ndarray, b: np.ndarray) -> float:
    return abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))


@pytest.mark.parametrize("method", ["autograd", "fd"])
def test_known_spectrum_signs_and_eigenvectors(method):
    spectrum = np.linspace(0.1, 10.0, 60)
    f = RotatedQuadratic(spectrum)
    f_used = f if method == "autograd" else BlackBox(f)
    r = top_eigenpairs(f_used, method=method)
    np.testing.assert_allclose(r.eigenvalues, [0.1, 10.0], rtol=1e-6)
    assert _aligned(r.eigenvectors[:, 0], f.q[:, 0]) > 0.999 and _aligned(r.eigenvectors[:, 1], f.q[:, -1]) > 0.999
    assert (r.kappa, r.kappa_kind) == (pytest.approx(100.0, rel=1e-6), "condition_number")

    negative = top_eigenpairs(RotatedQuadratic(-spectrum), method="autograd")  # a reward at its maximum
    assert (negative.kappa, negative.kappa_kind) == (pytest.approx(100.0, rel=1e-6), "condition_number")
    mixed = np.concatenate([[-3.0], np.linspace(0.05, 6.0, 59)])
    indefinite = top_eigenpairs(RotatedQuadratic(mixed), method="autograd")
    assert indefinite.kappa_kind == "lower_bound" and indefinite.kappa == pytest.approx(2.0, rel=1e-6)
    assert indefinite.kappa <= condition_number(np.diag(mixed))  # 6 / 0.05 = 120

    strong_negative = np.concatenate([[-20.0], spectrum[1:]])  # the largest |λ|: −20, then 10 and 9.83
    for which, expected in [("largest", spectrum[-3:]), ("smallest", spectrum[:3]),
                            ("magnitude", [-20.0, spectrum[-2], spectrum[-1]])]:
        spec = strong_negative if which == "magnitude" else spectrum
        got = top_eigenpairs(RotatedQuadratic(spec), k=3, which=which, method="autograd")
        np.testing.assert_allclose(got.eigenvalues, expected, rtol=1e-4, atol=1e-6)
        assert np.isnan(got.kappa) and got.kappa_kind == "unavailable"


def test_dense_solver_for_small_dimensions():
    f = RotatedQuadratic(np.array([0.5, 1.0, 2.0, 3.0, 7.0, 9.0]))
    r = top_eigenpairs(BlackBox(f), k=3)
    assert r.solver == "dense" and r.n_calls == 2 and r.n_products == 6 + 3
    np.testing.assert_allclose(r.eigenvalues, [0.5, 7.0, 9.0], rtol=1e-6)
    two = top_eigenpairs(IllConditionedQuadratic(dim=2, k=1, eps=0.5), k=2)  # k = d: the dense solver only
    np.testing.assert_allclose(two.eigenvalues, [1.0, 2.0], rtol=1e-12)


def test_no_convergence_is_reported():
    f = RotatedQuadratic(np.geomspace(1e-3, 1.0, 200))
    r, caught = _quiet(top_eigenpairs, f, maxiter=1, tol=1e-14)
    assert not r.converged and not r.resolvable and np.isnan(r.kappa)
    assert caught and "did not converge" in str(caught[0].message)


def test_result_is_plain_data():
    r = top_eigenpairs(RotatedQuadratic(np.linspace(1.0, 2.0, 50)))
    assert isinstance(r, Eigenpairs)
    summary = json.loads(json.dumps(r.to_dict()))
    assert summary["resolvable"] and summary["kappa"] == pytest.approx(2.0) and "eigenvectors" not in summary


# -- planes --------------------------------------------------------------------------------------------------------
def test_eigenvector_plane_from_eigenpairs_equals_the_one_from_the_matrix():
    f = RotatedQuadratic(np.array([0.2, 1.0, 3.0, 5.0]))
    lam, vec = np.linalg.eigh(f.a)
    a = eigenvector_plane(np.zeros(4), f.a)
    b = eigenvector_plane(np.zeros(4), eigenvalues=lam, eigenvectors=vec)
    assert _aligned(a.u, b.u) == pytest.approx(1.0) and _aligned(a.v, b.v) == pytest.approx(1.0)
    for info in (a.info, b.info):
        assert info == {"eigenvalue_u": pytest.approx(5.0), "eigenvalue_v": pytest.approx(0.2)}
    top = eigenvector_plane(np.zeros(4), f.a, pair="top")
    assert (top.info["eigenvalue_u"], top.info["eigenvalue_v"]) == (pytest.approx(5.0), pytest.approx(3.0))


@pytest.mark.parametrize("kwargs,match", [
    ({}, "either `hessian` or both"),
    ({"hessian": np.eye(3), "eigenvalues": [1.0, 2.0]}, "either `hessian` or both"),
    ({"eigenvalues": [1.0, 2.0]}, "given together"),
    ({"eigenvalues": [1.0, 2.0], "eigenvectors": np.eye(3)}, "`eigenvectors` should have shape"),
    ({"hessian": np.eye(3), "pair": "bottom"}, "`pair` should be one of"),
])
def test_eigenvector_plane_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        eigenvector_plane(np.zeros(3), **kwargs)


def test_hessian_plane_of_a_black_box_shows_the_full_kappa():
    spectrum = np.geomspace(0.01, 10.0, 80)
    f = RotatedQuadratic(spectrum)
    plane = hessian_plane(BlackBox(f), np.ones(80))
    assert plane.kind == "eigenvector" and plane.info["eigenpairs"]["resolvable"]
    assert _aligned(plane.u, f.q[:, -1]) > 0.999 and _aligned(plane.v, f.q[:, 0]) > 0.999
    assert kappa_2d(f.a, plane) == pytest.approx(1000.0, rel=1e-4)  # κ_2D = κ along this plane
    assert kappa_2d(f.a, random_plane(np.ones(80), seed=0)) < 100.0  # a random plane is optimistic (§10.1)
    json.dumps(plane.to_dict())
    top = hessian_plane(f, pair="top")
    assert (top.info["eigenvalue_u"], top.info["eigenvalue_v"]) == (pytest.approx(10.0), pytest.approx(spectrum[-2]))


# -- bad input -----------------------------------------------------------------------------------------------------
def _nan_objective() -> Objective:
    class Nan(Objective):
        def __init__(self):
            super().__init__(dim=3, center=np.zeros(3), sense="min", name="nan")

        def _evaluate(self, X):
            return np.where(X[:, 0] > 0, np.nan, 0.0)

    return Nan()


@pytest.mark.parametrize("call,error,match", [
    (lambda: hvp(BlackBox(IllConditionedQuadratic(3)), np.zeros(3), np.eye(3), method="autograd"), ValueError,
     "`method`='autograd' needs a TorchObjective"),
    (lambda: hvp(IllConditionedQuadratic(3), np.zeros(3), np.eye(3), method="newton"), ValueError, "`method`"),
    (lambda: hvp(IllConditionedQuadratic(3), np.zeros(3), np.eye(4)), ValueError, "`vectors` should have shape"),
    (lambda: hvp(IllConditionedQuadratic(3), np.zeros(2), np.eye(3)), ValueError, "`x` should have shape"),
    (lambda: gradient(IllConditionedQuadratic(3), np.zeros(3), step=0.0, method="fd"), ValueError, "`step`"),
    (lambda: gradient(lambda X: X.sum(1), np.zeros(3)), TypeError, "`objective` should be a landscape_gym"),
    (lambda: hvp(_nan_objective(), np.zeros(3), np.eye(3)), ValueError, "NaN or inf"),
    (lambda: top_eigenpairs(IllConditionedQuadratic(50), which="middle"), ValueError, "`which` should be one of"),
    (lambda: top_eigenpairs(IllConditionedQuadratic(50), k=1), ValueError, "`k` should be an int >= 2"),
    (lambda: top_eigenpairs(IllConditionedQuadratic(50), solver="qr"), ValueError, "`solver` should be one of"),
    (lambda: top_eigenpairs(IllConditionedQuadratic(50), rtol=0), ValueError, "`rtol`"),
    (lambda: hessian_plane(IllConditionedQuadratic(50), k=3), ValueError, "`k` is set by `pair`"),
])
def test_bad_input_is_refused(call, error, match):
    with pytest.raises(error, match=match):
        call()


# -- black boxes: a MuJoCo trajectory and an SB3 policy --------------------------------------------------------------
@pytest.mark.slow
def test_hessian_planes_of_a_mujoco_trajectory_and_an_sb3_policy():
    """Lanczos extremes equal those of the dense matrix of the same products; contacts are reported unresolved."""
    import torch
    from stable_baselines3 import PPO

    from landscape_gym.objectives.policy import SB3PolicyObjective
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    hopper = TrajectoryObjective("Hopper-v5", horizon_steps=6, control_hz=20, threads=1)  # d = 18
    plane, caught = _quiet(hessian_plane, hopper, solver="lanczos")
    info = plane.info["eigenpairs"]
    assert plane.kind == "eigenvector" and abs(plane.u @ plane.v) < 1e-8
    assert info["n_calls"] >= 2 and info["n_evaluations"] == info["n_calls"] * (4 * 18 + 2) + 4 * 18  # + 2 checked
    # Contacts make the return non-smooth: second differences grow as the step shrinks, and the check says so.
    assert not info["resolvable"] and caught and "is not resolved" in str(caught[0].message)

    torch.manual_seed(0)
    model = PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[8]), device="cpu", seed=0)
    policy = SB3PolicyObjective(model, "Pendulum-v1", n_episodes=1, max_steps=40)  # d = 41: Lanczos
    result, _ = _quiet(top_eigenpairs, policy)
    dense = hvp(policy, policy.center, np.eye(policy.dim))
    lam = np.linalg.eigvalsh(0.5 * (dense + dense.T))
    assert result.solver == "lanczos" and result.resolvable
    np.testing.assert_allclose(result.eigenvalues, lam[[0, -1]], rtol=0.01)
    plane = hessian_plane(policy)
    assert plane.info["eigenvalue_u"] == pytest.approx(result.eigenvalues[np.argmax(np.abs(result.eigenvalues))])
