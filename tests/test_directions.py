"""Random planes: orthonormality, normalizations, seeding."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.grid.planes import eigenvector_plane, pca_plane, random_plane


@pytest.mark.parametrize("d", [2, 3, 50, 1000])
@pytest.mark.parametrize("seed", [0, 1, 7])
def test_unit_planes_are_orthonormal(d, seed):
    p = random_plane(np.ones(d), seed=seed)
    np.testing.assert_allclose(p.basis.T @ p.basis, np.eye(2), atol=1e-12)


def test_mean_length_planes_are_orthogonal_with_mean_sampled_length():
    d = 400
    p = random_plane(np.zeros(d), seed=3, normalization="mean_length")
    rng = np.random.default_rng(3)
    u0, v0 = rng.uniform(-1, 1, d), rng.uniform(-1, 1, d)
    expected = 0.5 * (np.linalg.norm(u0) + np.linalg.norm(v0))
    assert abs(p.u @ p.v) < 1e-9 * expected**2
    assert np.linalg.norm(p.u) == pytest.approx(expected)
    assert np.linalg.norm(p.v) == pytest.approx(expected)
    # uniform elements in [-1, 1] have E[x^2] = 1/3
    assert expected == pytest.approx(np.sqrt(d / 3), rel=0.05)


def test_filter_normalization_matches_filter_norms_and_zeroes_biases():
    rng = np.random.default_rng(0)
    shapes = [(4, 3), (4,), (2, 4), (2,)]
    center = rng.normal(size=sum(int(np.prod(s)) for s in shapes))
    p = random_plane(center, seed=1, normalization="filter", shapes=shapes)
    w1 = center[:12].reshape(4, 3)
    for vec in (p.u, p.v):
        np.testing.assert_allclose(np.linalg.norm(vec[:12].reshape(4, 3), axis=1), np.linalg.norm(w1, axis=1))
        np.testing.assert_allclose(np.linalg.norm(vec[16:24].reshape(2, 4), axis=1),
                                   np.linalg.norm(center[16:24].reshape(2, 4), axis=1))
        assert not vec[12:16].any() and not vec[24:].any()
    assert abs(p.u @ p.v) < 1e-10


def test_layer_normalization_and_bias_copy():
    shapes = [(3, 3), (3,)]
    center = np.arange(1.0, 13.0)
    p = random_plane(center, seed=2, normalization="layer", shapes=shapes, bias="copy")
    assert np.linalg.norm(p.u[:9]) == pytest.approx(np.linalg.norm(center[:9]))
    np.testing.assert_array_equal(p.u[9:], center[9:])


def test_same_seed_same_plane_different_seed_different_plane():
    a, b, c = (random_plane(np.zeros(20), seed=s) for s in (5, 5, 6))
    np.testing.assert_array_equal(a.u, b.u)
    assert not np.allclose(a.u, c.u)


def test_eigenvector_and_pca_planes():
    h = np.diag([1.0, 5.0, 0.1])
    p = eigenvector_plane(np.zeros(3), h)
    assert abs(p.u[1]) == pytest.approx(1.0) and abs(p.v[2]) == pytest.approx(1.0)
    path = np.outer(np.linspace(0, 1, 10), [1.0, 0, 0]) + np.outer(np.sin(np.linspace(0, 3, 10)), [0, 0.1, 0])
    q = pca_plane(np.zeros(3), path)
    assert abs(q.u[0]) > 0.99


@pytest.mark.parametrize("kwargs,match", [
    ({"normalization": "l2"}, "`normalization` should be one of"),
    ({"normalization": "filter"}, "`shapes`"),
    ({"bias": "keep"}, "`bias` should be one of"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        random_plane(np.ones(4), **kwargs)


def test_bad_center():
    with pytest.raises(ValueError, match="`center`"):
        random_plane(np.array([1.0, np.inf]))
    with pytest.raises(ValueError, match="`shapes` should cover"):
        random_plane(np.ones(5), normalization="filter", shapes=[(2, 2)])
