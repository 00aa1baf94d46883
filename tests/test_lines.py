"""1D lines (landscape_gym.analysis.lines) and their figure (landscape_gym.plotting.lines), checked on constructed
cases.

Cliffs on step functions with a known step (position and size exact), none on smooth quadratics, thresholds that
move the verdict the way they should; interpolation against the closed-form parabola of a quadratic along a
line; gradient lines against the analytic gradient of §10's quadratic; the number of objective calls counted.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from landscape_gym.analysis import lines as lines_module
from landscape_gym.analysis.lines import Cliff, Line, find_cliffs, gradient_line, interpolation_line
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic


class Step(Objective):
    """``high`` where ``x_0 < at``, else ``low``: one cliff of known size at a known place."""

    def __init__(self, dim: int = 2, at: float = 0.35, high: float = 10.0, low: float = 2.0, sense: str = "max"):
        super().__init__(dim=dim, center=np.zeros(dim), sense=sense, name="step")
        self.at, self.high, self.low = at, high, low

    def _evaluate(self, X):
        return np.where(X[:, 0] < self.at, self.high, self.low)


class Counting(Objective):
    """Wraps an objective and counts its calls and the points it was given."""

    def __init__(self, inner: Objective):
        super().__init__(dim=inner.dim, center=inner.center, sense=inner.sense, name="counting", label=inner.label)
        self.inner, self.calls, self.rows = inner, 0, 0

    def _evaluate(self, X):
        self.calls += 1
        self.rows += X.shape[0]
        return self.inner(X)


def quadratic_gradient(objective, x, step=None):
    """The analytic gradient ``2 w ⊙ x`` of IllConditionedQuadratic (a stand-in for curvature.gradient)."""
    return 2.0 * objective.weights * x


def hand_line(values, sense="max", t=None):
    values = np.asarray(values, dtype=float)
    t = np.arange(values.size, dtype=float) if t is None else np.asarray(t, dtype=float)
    return Line(t=t, values=values, origin=np.zeros(1), direction=np.ones(1), sense=sense)


# -- cliffs --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("sense, high, low", [("max", 10.0, 2.0), ("min", 2.0, 10.0)])
def test_step_function_has_one_cliff_at_the_step(sense, high, low):
    # A reward falling from 10 to 2, or a cost rising from 2 to 10, between x_0 = 0.3 and 0.4.
    f = Step(at=0.35, high=high, low=low, sense=sense)
    line = interpolation_line(f, [0.0, 0.0], [1.0, 0.0], n=11)
    (cliff,) = find_cliffs(line)
    assert (cliff.t_before, cliff.t_after) == (pytest.approx(0.3), pytest.approx(0.4))
    assert cliff.t_before < 0.35 < cliff.t_after and cliff.t == pytest.approx(0.35)
    assert (cliff.value_before, cliff.value_after) == (high, low)
    assert cliff.drop == 8.0 and cliff.range_share == 1.0 and cliff.ratio == pytest.approx(0.2)
    assert cliff.index == 4 and cliff.baseline == "zero"


def test_a_step_for_the_better_is_no_cliff():
    # Walking toward increasing t the reward rises 2 -> 10: no drop; the same line read as a cost is a cliff.
    up = hand_line([2, 2, 10, 10])
    assert find_cliffs(up) == []
    assert [c.t_after for c in find_cliffs(hand_line([2, 2, 10, 10], sense="min"))] == [2.0]


def test_smooth_quadratic_has_no_cliff():
    f = IllConditionedQuadratic(dim=4, k=2, eps=0.1)
    line = interpolation_line(f, -np.ones(4), np.ones(4), n=101, extend=0.5)
    assert np.nanmin(line.values) == pytest.approx(0.0, abs=1e-12)  # passes the minimum, costs >= 0: baseline "zero"
    assert find_cliffs(line) == []
    assert find_cliffs(hand_line(-line.values)) == []  # the same parabola as a reward (all values <= 0)


def test_drop_fraction_moves_the_verdict():
    line = hand_line([10, 10, 6, 6])  # falls to 60 % of its value: not a halving
    assert find_cliffs(line) == []
    assert find_cliffs(line, drop_fraction=0.59) == []
    (cliff,) = find_cliffs(line, drop_fraction=0.6)  # <= is inclusive
    assert cliff.ratio == pytest.approx(0.6)


def test_range_fraction_moves_the_verdict():
    # A halving 8 -> 4 on a line whose range is 40 (a slope to 44 before it): a drop of 10 % of the range.
    line = hand_line([44, 30, 8, 4, 4])
    cliffs = find_cliffs(line, drop_fraction=0.5)
    assert [c.t_after for c in cliffs] == [2.0]  # 30 -> 8 (ratio 0.27, 55 % of the range) only
    assert [c.t_after for c in find_cliffs(line, range_fraction=0.05)] == [2.0, 3.0]
    assert find_cliffs(line, range_fraction=0.6) == []


def test_values_of_any_sign_are_measured_from_the_worst_value():
    # Returns below zero: ratios of raw values mean nothing, heights above the line's worst value do.
    line = hand_line([-1, -1, -9, -9, -10])
    (cliff,) = find_cliffs(line)  # "auto" -> "worst": heights 9, 9, 1, 1, 0
    assert cliff.baseline == "worst" and cliff.t_after == 2.0 and cliff.ratio == pytest.approx(1 / 9)
    shifted = find_cliffs(hand_line(np.array([-1, -1, -9, -9, -10]) + 123.0), baseline="worst")
    assert [(c.t_after, c.drop) for c in shifted] == [(2.0, 8.0)]  # shift-invariant
    with pytest.raises(ValueError, match="`baseline` 'zero' needs values >= 0"):
        find_cliffs(line, baseline="zero")


def test_outward_walk_finds_the_cliffs_on_both_sides_of_the_start():
    # A peak at t = 0 with a step down at t = ±2.5: walking forward only the right-hand one is a drop.
    t = np.arange(-5.0, 6.0)
    line = hand_line(np.where(np.abs(t) < 2.5, 10.0, 2.0), t=t)
    assert [(c.t_before, c.t_after) for c in find_cliffs(line, walk="forward")] == [(2.0, 3.0)]
    left, right = find_cliffs(line)  # walk="outward": away from t = 0 on both sides
    assert (left.t_before, left.t_after, left.index, left.value_before, left.drop) == (-2.0, -3.0, 2, 10.0, 8.0)
    assert (right.t_before, right.t_after) == (2.0, 3.0)


def test_failed_points_are_skipped_not_hiding_a_cliff():
    (cliff,) = find_cliffs(hand_line([10, 10, np.nan, 2, 2]))
    assert (cliff.t_before, cliff.t_after, cliff.index) == (1.0, 3.0, 3)
    assert find_cliffs(hand_line([np.nan, 5, np.nan])) == [] and find_cliffs(hand_line([3, 3, 3])) == []


# -- interpolation -------------------------------------------------------------------------------------------------

def test_interpolation_of_a_quadratic_is_the_closed_form_parabola():
    f = IllConditionedQuadratic(dim=3, k=1, eps=0.5)  # f(x) = Σ w_i x_i², w = (1, 0.5, 0.5)
    a, b = np.array([1.0, -2.0, 0.5]), np.array([-0.5, 1.0, 3.0])
    line = interpolation_line(f, a, b, n=41, extend=(0.5, 0.25))
    w, d = f.weights, b - a
    parabola = (w * d**2).sum() * line.t**2 + 2 * (w * a * d).sum() * line.t + (w * a**2).sum()
    np.testing.assert_allclose(line.values, parabola, rtol=1e-12, atol=1e-12)
    assert line.t[0] == -0.5 and line.t[-1] == 1.25 and {0.0, 1.0} <= set(line.t.tolist())
    np.testing.assert_array_equal(line.points([0.0, 1.0]), np.stack([a, b]))  # the checkpoints exactly
    assert line.kind == "interpolation" and line.sense == "min" and line.label == "cost"
    assert [m[0] for m in line.landmarks] == [0.0, 1.0]
    assert line.value_at(0.0) == f(a[None])[0] and line.value_at(1.0) == f(b[None])[0]


def test_interpolation_is_one_batched_call():
    f = Counting(IllConditionedQuadratic(dim=5, k=2, eps=0.1))
    line = interpolation_line(f, np.zeros(5), np.ones(5), n=101)
    assert (f.calls, f.rows, line.t.size) == (1, 101, 101)
    f.calls = f.rows = 0
    line = interpolation_line(f, np.zeros(5), np.ones(5), n=40, batch_size=16)
    assert (f.calls, f.rows) == (3, 40)  # 16 + 16 + 8


# -- gradient lines ------------------------------------------------------------------------------------------------

def test_gradient_line_descends_a_cost_along_the_unit_gradient(monkeypatch):
    monkeypatch.setattr(lines_module, "gradient", quadratic_gradient)
    f = IllConditionedQuadratic(dim=3, k=1, eps=0.5)
    x = np.array([1.0, 1.0, 1.0])
    g = 2 * f.weights * x  # (2, 1, 1)
    line = gradient_line(f, x, extent=2.0, n=21)
    np.testing.assert_allclose(line.direction, -g / np.linalg.norm(g), rtol=1e-12)
    assert line.metadata["gradient_norm"] == pytest.approx(np.sqrt(6.0)) and line.kind == "gradient"
    # f(x + t d) = f(x) − ‖g‖ t + (dᵀ diag(2w) d / 2) t²
    d = line.direction
    expected = f(x[None])[0] - np.sqrt(6.0) * line.t + (f.weights * d**2).sum() * line.t**2
    np.testing.assert_allclose(line.values, expected, rtol=1e-12)
    assert line.t[0] == 0.0 and line.values[1] < line.values[0]


def test_gradient_line_ascends_a_reward_and_takes_step_sizes_or_a_direction(monkeypatch):
    monkeypatch.setattr(lines_module, "gradient", lambda obj, x, step=None: np.array([3.0, 4.0]))
    f = Bimodal(dim=2)
    line = gradient_line(f, np.zeros(2), step_sizes=np.geomspace(1e-3, 1.0, 7))
    np.testing.assert_allclose(line.direction, [0.6, 0.8])  # +g/‖g‖ for "max"
    assert line.t.size == 7 and line.t[0] == 1e-3
    along = gradient_line(f, np.zeros(2), direction=[0.0, -2.0], extent=(-1.0, 1.0), n=4)
    np.testing.assert_allclose(along.direction, [0.0, -1.0])
    assert along.kind == "direction" and 0.0 in along.t.tolist() and along.t.size == 5


def test_gradient_line_with_the_real_gradient():
    # A black box: the finite-difference gradient is one batched call and the line one more.
    f = Counting(IllConditionedQuadratic(dim=4, k=2, eps=0.25))
    x = np.array([1.0, -1.0, 2.0, 0.5])
    g = 2 * f.inner.weights * x
    line = gradient_line(f, x, extent=1.0, n=11)
    np.testing.assert_allclose(line.direction, -g / np.linalg.norm(g), rtol=1e-6, atol=1e-8)
    assert f.calls == 2
    # A torch objective: autograd, exact.
    line = gradient_line(f.inner, x, extent=1.0, n=11)
    np.testing.assert_allclose(line.direction, -g / np.linalg.norm(g), rtol=1e-14)


# -- plain data, bad input -----------------------------------------------------------------------------------------

def test_line_round_trips_through_json():
    line = interpolation_line(Step(), [0.0, 0.0], [1.0, 1.0], n=6, metadata={"name": "ckpt 1 → 2"})
    line = Line(**{**line.__dict__, "values": np.where(line.t > 0.5, np.nan, line.values)})
    back = Line.from_dict(json.loads(json.dumps(line.to_dict())))
    np.testing.assert_array_equal(back.values, line.values)
    np.testing.assert_array_equal(back.end, line.end)
    assert back.landmarks == line.landmarks and back.metadata["name"] == "ckpt 1 → 2"


@pytest.mark.parametrize("call, name", [
    (lambda f: interpolation_line(f, [0, 0], [1, 1], n=1), "`n`"),
    (lambda f: interpolation_line(f, [0, 0], [1, 1], n=2.5), "`n`"),
    (lambda f: interpolation_line(f, [0, 0], [1, 1], extend=-0.1), "`extend`"),
    (lambda f: interpolation_line(f, [0, 0], [1, 1], extend=(0.1, 0.2, 0.3)), "`extend`"),
    (lambda f: interpolation_line(f, [0, 0, 0], [1, 1], n=3), "`theta_a`"),
    (lambda f: interpolation_line(f, [0, 0], [0, 0]), "`theta_b`"),
    (lambda f: interpolation_line(f, [0, 0], [1, np.nan]), "`theta_b`"),
    (lambda f: interpolation_line(f, [0, 0], [1, 1], batch_size=0), "`batch_size`"),
    (lambda f: interpolation_line(lambda X: X.sum(1), [0, 0], [1, 1]), "`objective`"),
    (lambda f: gradient_line(f, [0, 0], step_sizes=[0.1, 0.2], extent=1.0), "`step_sizes` or `extent`"),
    (lambda f: gradient_line(f, [0, 0], step_sizes=[0.2, 0.1]), "`step_sizes`"),
    (lambda f: gradient_line(f, [0, 0], extent=(1.0, -1.0)), "`extent`"),
    (lambda f: gradient_line(f, [0, 0], extent=0.0), "`extent`"),
    (lambda f: gradient_line(f, [0, 0], direction=[0.0, 0.0]), "`direction`"),
    (lambda f: gradient_line(f, [0], direction=[1.0]), "`x`"),
    (lambda f: find_cliffs(hand_line([1, 0]), drop_fraction=1.5), "`drop_fraction`"),
    (lambda f: find_cliffs(hand_line([1, 0]), range_fraction=1.0), "`range_fraction`"),
    (lambda f: find_cliffs(hand_line([1, 0]), baseline="mean"), "`baseline`"),
    (lambda f: find_cliffs(hand_line([1, 0]), walk="backward"), "`walk`"),
    (lambda f: find_cliffs([1, 0]), "`line`"),
    (lambda f: hand_line([1, 2, 3], t=[0, 2, 1]), "`t`"),
    (lambda f: hand_line([1, 2, 3], t=[0, 1]), "`values`"),
    (lambda f: Line(t=[0, 1], values=[0, 1], origin=[0], direction=[1], sense="best"), "`sense`"),
])
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call(Step())


def test_zero_gradient_is_refused(monkeypatch):
    monkeypatch.setattr(lines_module, "gradient", quadratic_gradient)
    with pytest.raises(ValueError, match="gradient at `x` is zero"):
        gradient_line(IllConditionedQuadratic(dim=2), np.zeros(2))


# -- the figure ----------------------------------------------------------------------------------------------------

def legend_texts(fig):
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_line_figure_marks_cliffs_and_checkpoints(tmp_path):
    from PIL import Image

    from landscape_gym.plotting import line_figure, save_figure

    line = interpolation_line(Step(), [0.0, 0.0], [1.0, 0.0], n=21, extend=0.25)
    fig = line_figure(line)
    texts = legend_texts(fig)
    assert "cliff (1 found)" in texts
    assert r"checkpoint $\theta_a$" in texts and r"checkpoint $\theta_b$" in texts
    ax = fig.axes[0]
    assert ax.get_ylabel() == "reward (higher is better)" and "interpolation coefficient" in ax.get_xlabel()
    path = tmp_path / "line.png"
    save_figure(fig, path)
    with Image.open(path) as im:
        assert im.info["dpi"][0] == pytest.approx(200, abs=1)


def test_line_figure_takes_several_lines_and_given_cliffs():
    from landscape_gym.plotting import line_figure

    smooth = interpolation_line(IllConditionedQuadratic(dim=2, k=2), [-1.0, 0.0], [1.0, 0.0], n=11)
    step = interpolation_line(Step(sense="min", high=2.0, low=10.0), [0.0, 0.0], [1.0, 0.0], n=11)
    fig = line_figure([smooth, step], names=["quadratic", "step"])
    texts = legend_texts(fig)
    assert texts.count(r"checkpoint $\theta_a$") == 1 and "cliff (1 found)" in texts
    assert fig.axes[0].get_ylabel() == "cost (lower is better)"
    assert "no cliff found" in legend_texts(line_figure(smooth, cliffs=[]))
    assert not any("cliff" in t for t in legend_texts(line_figure(smooth, cliffs=False)))
    fake = Cliff(index=1, t_before=0.0, t_after=0.1, value_before=1.0, value_after=0.2, drop=0.8, ratio=0.2,
                 range_share=0.8, baseline="zero")
    assert "cliff (1 found)" in legend_texts(line_figure([smooth, step], cliffs=[[fake], []], names=["a", "b"]))
    with pytest.raises(ValueError, match="`lines`"):
        line_figure([smooth, interpolation_line(Step(), [0.0, 0.0], [1.0, 0.0], n=5)])
    with pytest.raises(ValueError, match="`cliffs`"):
        line_figure(smooth, cliffs="yes")
    with pytest.raises(ValueError, match="`names`"):
        line_figure(smooth, names=["a", "b"])
