"""An optimizer's path on a slice plane: exact coordinates, off-plane distances, captured variance, figures.

Every number is checked against a constructed case: a path built inside a known plane, points built as
``c + a·u + b·v + n`` with ``n`` orthogonal to the plane, residuals computed independently with a QR basis.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from landscape_gym.analysis.optimizer_path import PathProjection, path_extent, path_plane, project_path
from landscape_gym.grid.landscape import Landscape, grid_coordinates
from landscape_gym.grid.planes import Plane, plane_from_directions, random_plane
from landscape_gym.plotting import path_figure, path_image, save_figure


def ellipse_path(d: int = 20, n: int = 40, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Snapshots on an ellipse ``c0 + 3 cos t · q0 + sin t · q1`` in a random 2D affine subspace of R^d.

    Over a full period the coordinates are uncorrelated with variances 9/2 and 1/2: the principal components are
    exactly q0 and q1, with shares 0.9 and 0.1 of the variance.
    """
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((d, 2)))
    t = 2 * np.pi * np.arange(n) / n
    a, b = 3 * np.cos(t), np.sin(t)
    c0 = rng.standard_normal(d)
    return c0 + np.outer(a, q[:, 0]) + np.outer(b, q[:, 1]), a, b, q


def quadratic_slice(plane: Plane, extent: tuple[float, float], resolution: int = 21) -> Landscape:
    alpha, beta = grid_coordinates(extent, resolution)
    values = alpha[:, None] ** 2 + 4 * beta[None, :] ** 2
    return Landscape(values, alpha, beta, plane, metadata={"center": "cmaes_mean"})


def test_a_path_in_its_pca_plane_lies_on_it_at_its_constructed_coordinates():
    path, a, b, q = ellipse_path()
    plane = path_plane(path, "pca")
    pr = project_path(path, plane)
    np.testing.assert_allclose(plane.center, path[-1])
    assert np.max(pr.distance) < 1e-12
    # u = ±q0, v = ±q1, signed so that the first snapshot has α, β >= 0.
    su = np.sign(plane.u @ q[:, 0])
    sv = np.sign(plane.v @ q[:, 1])
    np.testing.assert_allclose(np.abs(plane.u @ q[:, 0]), 1.0, atol=1e-12)
    np.testing.assert_allclose(pr.alpha, su * (a - a[-1]), atol=1e-12)
    np.testing.assert_allclose(pr.beta, sv * (b - b[-1]), atol=1e-12)
    assert pr.alpha[0] >= 0 and pr.beta[0] >= 0
    assert pr.explained_variance == pytest.approx((0.9, 0.1), abs=1e-12)
    assert pr.captured_variance == pytest.approx(1.0, abs=1e-12)
    assert pr.off_plane_ratio < 1e-12


def test_captured_variance_of_a_pca_plane_is_the_sum_of_its_two_shares():
    path = np.cumsum(np.random.default_rng(1).standard_normal((30, 12)) * np.linspace(3, 0.1, 12), axis=0)
    pr = project_path(path, path_plane(path, "pca"))
    assert pr.captured_variance == pytest.approx(sum(pr.explained_variance), rel=1e-10)
    # Independently: the share of the centered path's squared norm in the top two singular values.
    s = np.linalg.svd(path - path.mean(axis=0), compute_uv=False)
    assert pr.captured_variance == pytest.approx((s[0] ** 2 + s[1] ** 2) / np.sum(s**2), rel=1e-10)


def test_random_plane_distances_are_the_orthogonal_residuals():
    path = np.cumsum(np.random.default_rng(2).standard_normal((25, 60)), axis=0)
    plane = path_plane(path, "random", seed=3)
    assert plane.kind == "random"
    pr = project_path(path, plane)
    q, _ = np.linalg.qr(plane.basis)
    rel = path - plane.center
    residual = rel - (rel @ q) @ q.T
    np.testing.assert_allclose(pr.distance, np.linalg.norm(residual, axis=1), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(pr.displacement, np.linalg.norm(rel, axis=1), rtol=1e-12)
    centered = rel - rel.mean(axis=0)
    inside = centered @ q
    assert pr.captured_variance == pytest.approx(np.sum(inside**2) / np.sum(centered**2), rel=1e-10)
    # A random plane in 60 dimensions holds little of a random walk: most of every snapshot lies beside it.
    assert pr.explained_variance is None
    assert pr.captured_variance < 0.2
    assert pr.off_plane_ratio > 0.9


def test_projection_is_exact_for_non_orthogonal_directions_of_any_length():
    rng = np.random.default_rng(4)
    d = 8
    c = rng.standard_normal(d)
    u = 2.5 * rng.standard_normal(d)
    v = 0.8 * u + 0.3 * rng.standard_normal(d)  # 0.3 of v is orthogonal-ish: far from orthogonal to u
    assert abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v)) > 0.9
    q, _ = np.linalg.qr(np.stack([u, v], axis=1))
    noise = rng.standard_normal((10, d))
    noise -= (noise @ q) @ q.T  # orthogonal to the plane
    a, b = rng.uniform(-2, 2, 10), rng.uniform(-2, 2, 10)
    path = c + np.outer(a, u) + np.outer(b, v) + noise
    pr = project_path(path, plane_from_directions(c, u, v))
    np.testing.assert_allclose(pr.alpha, a, atol=1e-10)
    np.testing.assert_allclose(pr.beta, b, atol=1e-10)
    np.testing.assert_allclose(pr.distance, np.linalg.norm(noise, axis=1), atol=1e-10)


def test_plane_center_choices():
    path, _, _, _ = ellipse_path(d=6, n=12)
    np.testing.assert_allclose(path_plane(path, center="first").center, path[0])
    np.testing.assert_allclose(path_plane(path, center="mean").center, path.mean(axis=0))
    pr = project_path(path, path_plane(path))
    assert (pr.alpha[-1], pr.beta[-1], pr.distance[-1]) == (0.0, 0.0, 0.0)


def test_path_extent_holds_the_projected_path():
    path = np.cumsum(np.random.default_rng(5).standard_normal((20, 10)), axis=0)
    pr = project_path(path, path_plane(path))
    ea, eb = path_extent(pr, margin=0.1, square=False)
    assert ea == pytest.approx(1.1 * np.max(np.abs(pr.alpha)))
    assert eb == pytest.approx(1.1 * np.max(np.abs(pr.beta)))
    sa, sb = path_extent(pr, margin=0.1)
    assert sa == sb == pytest.approx(max(ea, eb))
    alpha, beta = grid_coordinates((sa, sb), 11)
    assert alpha[0] <= pr.alpha.min() and pr.alpha.max() <= alpha[-1]
    assert beta[0] <= pr.beta.min() and pr.beta.max() <= beta[-1]


def test_steps_label_the_snapshots():
    path, _, _, _ = ellipse_path(d=5, n=8)
    pr = project_path(path, path_plane(path), steps=np.arange(8) * 100)
    assert pr.index.tolist() == [0, 100, 200, 300, 400, 500, 600, 700]
    assert project_path(path, path_plane(path)).index.tolist() == list(range(8))
    assert pr.to_dict()["steps"][1] == 100.0


@pytest.mark.parametrize("call, match", [
    (lambda p, pl: project_path(p[:1], pl), "`path`"),          # one snapshot
    (lambda p, pl: project_path(p[:, :4], pl), "`path`"),       # wrong dimension
    (lambda p, pl: project_path(p[0], pl), "`path`"),           # not 2-D
    (lambda p, pl: project_path(np.where(p > 0, np.nan, p), pl), "`path`"),
    (lambda p, pl: project_path(p, "plane"), "`plane`"),
    (lambda p, pl: project_path(p, pl, steps=[1, 2]), "`steps`"),
    (lambda p, pl: path_plane(p[:1]), "`path`"),
    (lambda p, pl: path_plane(p[:2], "pca"), "`path`"),         # a PCA plane needs 3 snapshots
    (lambda p, pl: path_plane(p, "eigen"), "`kind`"),
    (lambda p, pl: path_plane(p, center="best"), "`center`"),
    (lambda p, pl: path_plane(p, "random", normalization="filter"), "`normalization`"),
    (lambda p, pl: path_plane(p, "random", seed=-1), "`seed`"),
    (lambda p, pl: path_extent(project_path(p, pl), margin=-0.1), "`margin`"),
    (lambda p, pl: path_extent(p), "`projection`"),
    (lambda p, pl: path_extent(project_path(np.repeat(pl.center[None], 3, 0), pl)), "`projection`"),
])
def test_bad_inputs_name_the_argument(call, match):
    path, _, _, _ = ellipse_path(d=6, n=10)
    plane = path_plane(path)
    with pytest.raises(ValueError, match=match):
        call(path, plane)


def test_a_path_on_a_line_has_no_pca_plane():
    line = np.outer(np.arange(5.0), np.ones(4))
    with pytest.raises(ValueError, match="`path`"):
        path_plane(line)


def test_path_figure_is_200_dpi_with_legend_and_variance(tmp_path):
    path, _, _, _ = ellipse_path(d=10, n=30)
    path = path + 0.05 * np.random.default_rng(6).standard_normal(path.shape)
    pr = project_path(path, path_plane(path), steps=np.arange(30))
    ls = quadratic_slice(pr.plane, path_extent(pr))
    fig = path_figure(ls, pr, "test path", step_label="generation")
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert {"CMA-ES mean", "start (first snapshot)", "end (last snapshot)"} <= set(texts)
    title = fig.axes[0].get_title()
    assert "PCA plane" in title and "PC1" in title and "of the path's reach" in title
    labels = [a.get_xlabel() + a.get_ylabel() for a in fig.axes]
    assert any("off-plane distance" in t for t in labels)  # the distance colour bar
    assert fig.axes[-1].get_xlabel() == "generation" or any(a.get_xlabel() == "generation" for a in fig.axes)
    save_figure(fig, tmp_path / "path.png")
    with Image.open(tmp_path / "path.png") as im:
        assert im.info["dpi"][0] == pytest.approx(200, abs=1)
        assert im.size == (2000, 1000)
    image = path_image(ls, pr)
    assert image.dtype == np.uint8 and image.shape == (440, 440, 3)


def test_figure_refuses_a_projection_onto_another_plane():
    path, _, _, _ = ellipse_path(d=6, n=10)
    pr = project_path(path, path_plane(path))
    other = random_plane(path[-1], seed=7)
    ls = quadratic_slice(other, (1.0, 1.0))
    with pytest.raises(ValueError, match="`projection`"):
        path_figure(ls, pr)
    with pytest.raises(ValueError, match="`projection`"):
        path_image(ls, pr)
    with pytest.raises(ValueError, match="`projection`"):
        path_figure(ls, path)
    with pytest.raises(ValueError, match="`landscape`"):
        path_figure(path, pr)


def test_projection_is_plain_data():
    path, _, _, _ = ellipse_path(d=6, n=10)
    d = project_path(path, path_plane(path)).to_dict()
    assert set(d) >= {"alpha", "beta", "distance", "displacement", "captured_variance", "explained_variance"}
    assert isinstance(d["alpha"][0], float) and d["plane"]["kind"] == "pca"
    assert isinstance(project_path(path, path_plane(path)), PathProjection)
