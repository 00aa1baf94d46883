"""make_plane: each kind is the plane its constructor gives, and a missing input is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.analysis.curvature import hessian_plane
from landscape_gym.analysis.plane_kinds import PLANE_KINDS, make_plane
from landscape_gym.grid.planes import normalization_shapes, pca_plane, random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic


class Shaped(IllConditionedQuadratic):
    """A quadratic whose 6 parameters are a 2×2 weight and a bias of 2 (a layer's tensors)."""

    shapes = [(2, 2), (2,)]


def test_random_is_random_plane_with_the_objectives_shapes():
    f = Shaped(dim=6, k=1, eps=0.1)
    c = np.arange(6.0) + 1.0
    for normalization in ("unit", "filter", "layer"):
        got = make_plane("random", c, objective=f, seed=7, normalization=normalization)
        want = random_plane(c, seed=7, normalization=normalization, shapes=normalization_shapes(f, normalization))
        np.testing.assert_array_equal(got.u, want.u)
        np.testing.assert_array_equal(got.v, want.v)
    assert normalization_shapes(f, "unit") is None and normalization_shapes(f, "filter") == f.shapes


def test_hessian_is_hessian_plane_along_the_extreme_curvatures():
    f = IllConditionedQuadratic(dim=5, k=2, eps=0.01)  # diagonal Hessian: the extremes are axis directions
    got = make_plane("hessian", f.center, objective=f, hessian_options={"seed": 3})
    want = hessian_plane(f, f.center, seed=3)
    np.testing.assert_array_equal(got.u, want.u)
    assert abs(got.info["eigenvalue_u"]) > abs(got.info["eigenvalue_v"])


def test_covariance_axes_are_orthonormalized():
    axes = np.array([[2.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    p = make_plane("covariance", np.zeros(3), axes=axes, info={"generation": 4})
    np.testing.assert_allclose([p.u @ p.u, p.v @ p.v, p.u @ p.v], [1.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.v, [0.0, 1.0, 0.0])
    assert p.kind == "covariance" and p.info["generation"] == 4


def test_pca_is_the_paths_principal_components():
    t = np.linspace(0.0, 1.0, 6)
    path = np.stack([t, t**2, np.zeros(6)], axis=1)
    got, want = make_plane("pca", path[-1], path=path), pca_plane(path[-1], path)
    np.testing.assert_array_equal(got.u, want.u)


@pytest.mark.parametrize("kind, missing", [("hessian", "objective"), ("covariance", "axes"), ("pca", "path")])
def test_a_kinds_missing_input_is_named(kind, missing):
    with pytest.raises(ValueError, match=f"`{missing}` is needed for a '{kind}' plane"):
        make_plane(kind, np.zeros(3))


def test_an_unknown_kind_lists_the_kinds():
    with pytest.raises(ValueError, match="`kind` should be one of") as err:
        make_plane("eigen", np.zeros(3))
    assert all(k in str(err.value) for k in PLANE_KINDS)
