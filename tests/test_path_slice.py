"""The slice of an optimizer's path plane and the end-of-run path analysis, on paths whose geometry is known."""

from __future__ import annotations

import numpy as np
import pytest

from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.runs.path_slice import PATH_FILES, analyze_path, load_path, save_path, slice_path


def _spiral(d: int = 6, n: int = 9) -> np.ndarray:
    """A path in the plane of e_0 and e_1 (a spiral into the origin): its PCA plane holds it exactly."""
    t = np.linspace(0.0, 3.0, n)
    path = np.zeros((n, d))
    path[:, 0], path[:, 1] = np.exp(-t) * np.cos(2 * t), np.exp(-t) * np.sin(2 * t)
    return path


class Sink:
    def __init__(self) -> None:
        self.items: list[tuple[str, str, int]] = []

    def log_path(self, path_slice, step, *, name="path", title=None):
        self.items.append(("path", name, step))

    def log_line(self, line, step, *, name="path_line", title=None):
        self.items.append(("line", name, step))


def test_a_path_in_its_pca_plane_lies_on_the_slice():
    f = IllConditionedQuadratic(dim=6, k=2, eps=0.1)
    path = _spiral()
    ps = slice_path(f, path, steps=np.arange(9) * 10, resolution=7)
    assert np.abs(ps.projection.distance).max() < 1e-12  # off-plane distance 0
    np.testing.assert_allclose(ps.plane.center, path[-1])
    # the slice holds the whole projected path, the center is the final snapshot
    assert np.abs(ps.projection.alpha).max() <= ps.landscape.alpha.max()
    assert np.abs(ps.projection.beta).max() <= ps.landscape.beta.max()
    assert ps.landscape.center_value == pytest.approx(f(path[-1:])[0])
    assert ps.landscape.metadata["path_plane"] == "pca" and ps.landscape.metadata["path_snapshots"] == 9
    assert ps.landscape.metadata["center"] == "final snapshot"


def test_a_random_plane_shows_how_far_off_the_path_lies():
    f = IllConditionedQuadratic(dim=40, k=2, eps=0.1)
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.standard_normal((12, 40)), axis=0)
    ps = slice_path(f, path, kind="random", resolution=5, seed=3)
    moved = np.linalg.norm(path - path[-1], axis=1)
    in_plane = np.hypot(ps.projection.alpha * np.linalg.norm(ps.plane.u),
                        ps.projection.beta * np.linalg.norm(ps.plane.v))
    # distances add up as Pythagoras says (u and v are orthogonal): nothing is hidden
    np.testing.assert_allclose(ps.projection.distance**2 + in_plane**2, moved**2, rtol=1e-6, atol=1e-9)
    assert ps.projection.distance[:-1].min() > 0.5 * moved[:-1].min()  # most of the path lies off the plane
    given = random_plane(np.zeros(40), seed=5)
    ps2 = slice_path(f, path, plane=given, resolution=5)
    np.testing.assert_allclose(ps2.plane.u, given.u)
    np.testing.assert_allclose(ps2.plane.center, path[-1])


class Counting(IllConditionedQuadratic):
    """A quadratic that counts the points it evaluates, as the step budget of an episode objective does."""

    simulated_steps = 0

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        self.simulated_steps += len(X)
        return super()._evaluate(X)


def test_analyze_path_writes_every_file_and_hands_every_image(tmp_path):
    f = Counting(dim=6, k=2, eps=0.1)
    path, steps = _spiral(), np.arange(9.0)
    sink = Sink()
    f(np.zeros((3, 6)))
    steps_before = f.simulated_steps
    report = analyze_path(f, path, steps, tmp_path, resolution=5, line_points=11, sink=sink, step=90, title="run")
    assert steps_before == 3 and f.simulated_steps == steps_before  # the analysis spends no step budget
    assert set(report.slices) == {"pca", "random"} and report.skipped == {}
    for stem in ("pca", "random", "line"):
        assert (tmp_path / f"{PATH_FILES[stem]}.png").stat().st_size > 0
    assert (tmp_path / "path_pca.npz").exists() and (tmp_path / "path_line.npz").exists()
    import json

    saved = json.loads((tmp_path / "path_line.json").read_text())
    assert saved["metadata"]["cliffs"] == [] and saved["metadata"]["cliff_criteria"] == {}  # a smooth bowl: none
    snapshots, saved_steps = load_path(tmp_path / PATH_FILES["path"])
    np.testing.assert_array_equal(snapshots, path)
    np.testing.assert_array_equal(saved_steps, steps)
    assert sink.items == [("path", "path", 90), ("path", "path_random", 90), ("line", "path_line", 90)]
    # the line runs from the first snapshot (t = 0) to the final one (t = 1)
    line = report.line
    assert line.value_at(0.0) == pytest.approx(f(path[:1])[0]) and line.value_at(1.0) == pytest.approx(f(path[-1:])[0])


def test_too_short_a_path_skips_the_pca_plane_with_its_reason(tmp_path):
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.1)
    report = analyze_path(f, np.array([[1.0, 0, 0, 0], [0.5, 0.2, 0, 0]]), [0, 1], tmp_path, resolution=3,
                          line_points=5)
    assert set(report.slices) == {"random"} and "at least 3 snapshots" in report.skipped["pca"]
    still = analyze_path(f, np.ones((3, 4)), [0, 1, 2], tmp_path / "still", resolution=3)
    assert still.line is None and "same point" in still.skipped["line"]


def test_bad_input_names_the_argument(tmp_path):
    f = IllConditionedQuadratic(dim=4, k=1, eps=0.1)
    with pytest.raises(ValueError, match=r"`path` should have shape \(n, 4\)"):
        slice_path(f, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="`kind`"):
        slice_path(f, _spiral(4), kind="hessian")
    with pytest.raises(ValueError, match="`kinds`"):
        analyze_path(f, _spiral(4), None, tmp_path, kinds=("pca", "sideways"))
    save_path(tmp_path / "p.npz", _spiral(4), np.arange(9))
    assert load_path(tmp_path / "p.npz")[0].shape == (9, 4)
