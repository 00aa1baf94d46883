"""The plotting API's options on small data: colour scales, shared limits, markers, labels, resolution.

Numbers are checked against what the options promise (levels, limits, labels), never against stored images.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import LogNorm, SymLogNorm
from PIL import Image

from landscape_gym.grid.landscape import Landscape
from landscape_gym.grid.planes import plane_from_directions
from landscape_gym.plotting import (
    Band,
    ColorMapping,
    band_figure,
    choose_scale,
    curve_figure,
    draw_contour,
    draw_hessian,
    hessian_figure,
    landscape_figure,
    landscape_grid_figure,
    new_figure,
    save_figure,
    style_context,
)
from landscape_gym.plotting.hessian import default_linthresh
from landscape_gym.plotting.style import extent_text, fold_offset, value_label


def make(values: np.ndarray, extent: float = 1.0, sense: str = "min", label: str = "cost",
         center: str | None = None) -> Landscape:
    n = values.shape[0]
    ab = np.linspace(-extent, extent, n)
    plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    meta = {} if center is None else {"center": center}
    return Landscape(values, ab, ab, plane, sense=sense, label=label, metadata=meta)


def quadratic(n: int = 9, scale: float = 1.0, extent: float = 1.0) -> Landscape:
    ab = np.linspace(-extent, extent, n)
    a, b = np.meshgrid(ab, ab, indexing="ij")
    return make(scale * (a**2 + 4 * b**2), extent)


def contour_levels(fig) -> list[np.ndarray]:
    """The levels of every filled contour set of ``fig``, panel by panel."""
    out = []
    for ax in fig.axes:
        for coll in ax.collections:
            if hasattr(coll, "levels") and getattr(coll, "filled", False):
                out.append(np.asarray(coll.levels))
    return out


def colorbar_labels(fig) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_label() == "<colorbar>"]


# -- colour scales ------------------------------------------------------------------------------------------------
def test_linear_mapping_spans_the_values():
    ls = quadratic()
    m = ColorMapping.over([ls], "linear", levels=10)
    assert m.scale == "linear"
    assert m.levels[0] == pytest.approx(0.0) and m.levels[-1] == pytest.approx(5.0)
    assert len(m.levels) == 11
    np.testing.assert_array_equal(m.shown(ls), ls.values)


def test_log_mapping_shows_the_gap_to_the_best_with_a_percentile_floor():
    ls = make(np.array([[1.0, 2.0, 11.0], [101.0, 1001.0, 10001.0], [3.0, 5.0, 9.0]]))
    m = ColorMapping.over([ls], "log", levels=8)
    gaps = np.abs(ls.values - 1.0)
    positive = gaps[gaps > 0]
    assert isinstance(m.norm, LogNorm)
    assert m.levels[-1] == pytest.approx(10000.0)
    assert m.levels[0] == pytest.approx(np.percentile(positive, 2))
    np.testing.assert_allclose(np.diff(np.log10(m.levels)), np.diff(np.log10(m.levels))[0])  # geometric
    shown = m.shown(ls)
    assert shown[0, 0] == pytest.approx(m.levels[0])  # the best point: the floor's colour
    assert shown[1, 2] == pytest.approx(10000.0)


def test_log_mapping_of_a_reward_measures_the_gap_below_the_best():
    ls = make(np.array([[-1000.0, -10.0], [-1.0, 0.0]]), sense="max", label="return")
    m = ColorMapping.over([ls], "log")
    assert m.best == 0.0
    assert m.shown(ls)[0, 0] == pytest.approx(1000.0)


def test_symlog_mapping_handles_both_signs():
    ls = make(np.array([[-1e4, -1.0], [1.0, 1e4]]), sense="max", label="return")
    m = ColorMapping.over([ls], "symlog", linthresh=1.0)
    assert isinstance(m.norm, SymLogNorm)
    assert m.levels[0] == pytest.approx(-1e4) and m.levels[-1] == pytest.approx(1e4)
    assert np.all(np.diff(m.levels) > 0)
    assert 0.0 in np.round(m.levels, 9) or np.any(np.abs(m.levels) <= 1.0)


def test_auto_picks_log_only_when_gaps_span_more_than_two_decades():
    assert choose_scale([quadratic()]) == "linear"
    ab = np.linspace(-1, 1, 15)
    a, b = np.meshgrid(ab, ab, indexing="ij")
    steep = make(np.exp(12 * np.abs(a)) + b**2)  # gaps from ~1e-2 to ~1.6e5
    assert choose_scale([steep]) == "log"
    assert ColorMapping.over([steep], "auto").scale == "log"


def test_color_limits_clip_and_extend():
    ls = quadratic()
    m = ColorMapping.over([ls], "linear", color_limits=(1.0, 2.0))
    assert (m.levels[0], m.levels[-1]) == (1.0, 2.0)
    assert m.extend == "both"


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"scale": "loglog"}, "`scale`"),
    ({"levels": 1}, "`levels`"),
    ({"color_limits": (2.0, 1.0)}, "`color_limits`"),
    ({"linthresh": -1.0}, "`linthresh`"),
])
def test_bad_mapping_arguments_name_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ColorMapping.over([quadratic()], **kwargs)


# -- shared colour limits -------------------------------------------------------------------------------------------
def test_share_color_true_gives_every_panel_the_same_levels():
    small, large = quadratic(scale=1.0), quadratic(scale=100.0)
    fig = landscape_grid_figure([[small, large]], share_color=True)
    levels = contour_levels(fig)
    assert len(levels) == 2
    np.testing.assert_array_equal(levels[0], levels[1])
    assert levels[0][-1] == pytest.approx(500.0)


def test_without_sharing_each_panel_has_its_own_levels():
    fig = landscape_grid_figure([[quadratic(scale=1.0), quadratic(scale=100.0)]])
    a, b = contour_levels(fig)
    assert a[-1] == pytest.approx(5.0) and b[-1] == pytest.approx(500.0)


def test_share_color_row_shares_within_rows_only():
    rows = [[quadratic(scale=1.0), quadratic(scale=2.0)], [quadratic(scale=10.0), quadratic(scale=30.0)]]
    fig = landscape_grid_figure(rows, share_color="row")
    l00, l01, l10, l11 = contour_levels(fig)
    np.testing.assert_array_equal(l00, l01)
    np.testing.assert_array_equal(l10, l11)
    assert l00[-1] == pytest.approx(10.0) and l10[-1] == pytest.approx(150.0)


def test_share_color_column_shares_within_columns():
    rows = [[quadratic(scale=1.0), quadratic(scale=2.0)], [quadratic(scale=10.0), quadratic(scale=30.0)]]
    l00, l01, l10, l11 = contour_levels(landscape_grid_figure(rows, share_color="column"))
    np.testing.assert_array_equal(l00, l10)
    np.testing.assert_array_equal(l01, l11)
    assert l00[-1] == pytest.approx(50.0) and l01[-1] == pytest.approx(150.0)  # the max of both rows


def test_scale_per_row_and_panels_of_different_scales_never_share():
    rows = [[quadratic(scale=1.0), quadratic(scale=2.0)], [quadratic(scale=10.0), quadratic(scale=30.0)]]
    l00, l01, l10, l11 = contour_levels(landscape_grid_figure(rows, share_color="column", scale=["linear", "log"]))
    assert l00[-1] == pytest.approx(5.0) and l01[-1] == pytest.approx(10.0)  # linear row: its own column group
    assert l10[0] > 0 and np.allclose(np.diff(np.log10(l10)), np.diff(np.log10(l10))[0])  # row 2: log levels
    assert l11[-1] == pytest.approx(150.0)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"share_color": "rows"}, "`share_color`"),
    ({"scale": ["linear", "log"]}, "`scale`"),
])
def test_bad_grid_arguments_name_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        landscape_grid_figure([[quadratic()]], **kwargs)


# -- markers, labels, titles -----------------------------------------------------------------------------------------
def test_grid_has_one_marker_legend_naming_the_center():
    fig = landscape_grid_figure([[quadratic(), quadratic()]], center="optimum")
    assert len(fig.legends) == 1
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts == ["optimum found", "best on slice"]


@pytest.mark.parametrize(("center", "shown"), [
    ("policy", "current policy"), ("cmaes_mean", "CMA-ES mean"), ("optimum", "optimum found"),
    ("a checkpoint", "a checkpoint"), (None, "slice center"),
])
def test_center_marker_is_named_from_the_slice_metadata(center, shown):
    ls = make(quadratic().values, center=center)
    fig = landscape_figure(ls)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts[0] == shown


def test_every_panel_is_labelled_and_titled_with_its_extent():
    fig = landscape_grid_figure([[quadratic(extent=0.5), quadratic(extent=2.0)]], col_labels=["zoom", "wide"],
                                row_labels=["T = 10"])
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert [ax.get_title() for ax in panels] == ["zoom, ±0.5", "wide, ±2"]
    assert all(r"$\alpha$" in ax.get_xlabel() and r"$\beta$" in ax.get_ylabel() for ax in panels)
    assert panels[0].get_ylabel().startswith("T = 10")


def test_colorbar_label_names_quantity_sense_and_scale():
    fig = new_figure(4, 3)
    with style_context():
        draw_contour(fig.add_subplot(1, 1, 1), quadratic(), scale="log")
    (label,) = colorbar_labels(fig)
    assert "cost − best" in label and "log scale" in label and "lower is better" in label
    assert value_label("mean return", "max") == "mean return (higher is better)"


def test_tiny_values_fold_their_power_of_ten_into_the_colorbar_label():
    ls = make(quadratic().values * 1e-22)
    fig = new_figure(4, 3)
    with style_context():
        draw_contour(fig.add_subplot(1, 1, 1), ls)
    cbar_ax = next(ax for ax in fig.axes if ax.get_label() == "<colorbar>")
    assert not cbar_ax.yaxis.offsetText.get_visible()
    assert "10^{−22}" in cbar_ax.get_ylabel() or "10^{-22}" in cbar_ax.get_ylabel()


def test_fold_offset_leaves_plain_labels_alone():
    fig = new_figure(3, 3)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot([0, 1], [0, 1])
    assert fold_offset(ax.xaxis, "step") == "step"


def test_extent_text():
    ab = np.linspace(-0.5, 0.5, 3)
    assert extent_text(ab, ab) == "±0.5"
    assert extent_text(np.linspace(0, 1, 3), ab) == "[0, 1] × [-0.5, 0.5]"


def test_curve_figure_marks_the_best_in_its_legend():
    x = np.linspace(-1, 1, 21)
    fig = curve_figure(x, {"a": x**2, "b": (x - 0.5) ** 2}, xlabel=r"$\theta$", ylabel="cost", mark_best="min")
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "optimum on the plotted range" in texts


# -- Hessians --------------------------------------------------------------------------------------------------------
def test_hessian_symlog_keeps_the_smallest_diagonal_decade_linear():
    h = np.diag([2.0, 2.0, 2.0]) + 1e5 * np.outer([1, 0, 0], [1, 0, 0])
    assert default_linthresh(h) == pytest.approx(1.0)
    fig = new_figure(3, 3)
    im = draw_hessian(fig.add_subplot(1, 1, 1), h)
    assert isinstance(im.norm, SymLogNorm)
    assert im.norm.linthresh == pytest.approx(1.0)
    # Every entry >= 0: a sequential map over [0, max], the whole colour range for magnitudes.
    assert im.norm.vmin == 0.0 and im.norm.vmax == pytest.approx(1e5 + 2) and im.get_cmap().name == "magma"
    (label,) = colorbar_labels(fig)
    assert "symlog" in label and r"\partial^2" in label and "every entry ≥ 0" in label
    ticks = fig.axes[1].get_yticks()  # 5 decades: 0, then decades, no ±linthresh crowding 0's label
    assert 0.0 in ticks and 1.0 not in ticks and max(ticks) <= 1e5 + 2


def test_hessian_colours_follow_the_signs_of_the_entries():
    fig = new_figure(3, 3)
    negative = draw_hessian(fig.add_subplot(1, 2, 1), -np.diag([2.0, 50.0]))
    assert (negative.norm.vmin, negative.norm.vmax) == (-50.0, 0.0) and negative.get_cmap().name == "magma_r"
    mixed = draw_hessian(fig.add_subplot(1, 2, 2), np.array([[2.0, -0.2], [-0.2, 2.0]]))
    assert (mixed.norm.vmin, mixed.norm.vmax) == (-2.0, 2.0) and mixed.get_cmap().name == "RdBu_r"
    # brighter is larger |H_ij| on both sequential maps: the largest entry's colour is the light end
    light = [np.mean(im.cmap(im.norm(v))[:3]) for im, v in ((negative, -50.0), (negative, -2.0))]
    assert light[0] > light[1]


def test_hessian_rejects_a_non_square_matrix():
    fig = new_figure(3, 3)
    with pytest.raises(ValueError, match="`h`"):
        draw_hessian(fig.add_subplot(1, 1, 1), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="`scale`"):
        hessian_figure(np.eye(2), scale="cubic")


# -- bands -----------------------------------------------------------------------------------------------------------
def test_band_mean_std_ignores_missing_runs_and_keeps_empty_columns_nan():
    runs = np.array([[np.nan, 1.0, 3.0], [np.nan, 3.0, np.nan]])
    band = Band.mean_std(np.arange(3), runs)
    assert np.isnan(band.center[0])
    assert band.center[1] == pytest.approx(2.0) and band.high[1] == pytest.approx(3.0)
    assert band.center[2] == pytest.approx(3.0) and band.low[2] == pytest.approx(3.0)
    assert band.n == 2
    mm = Band.min_max(np.arange(2), np.array([[0.0, 1.0], [2.0, 5.0]]))
    np.testing.assert_array_equal(mm.low, [0.0, 1.0])
    np.testing.assert_array_equal(mm.high, [2.0, 5.0])


def test_band_figure_names_methods_with_their_run_count():
    x = np.linspace(0, 1e5, 5)
    bands = {"1 s": {"PPO": Band.mean_std(x, np.ones((2, 5))), "CMA-ES": Band.mean_std(x, np.zeros((3, 5)))},
             "5 s": {"PPO": Band.mean_std(x, np.ones((2, 5)))}}
    fig = band_figure(bands, xlabel="simulated steps", ylabel="normalized best return")
    first = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert first == ["PPO (n = 2)", "CMA-ES (n = 3)"]
    assert [ax.get_title() for ax in fig.axes] == ["1 s", "5 s"]
    assert not fig.axes[0].xaxis.offsetText.get_visible()


# -- files -----------------------------------------------------------------------------------------------------------
def test_saved_figures_are_200_dpi(tmp_path):
    path = tmp_path / "fig.png"
    save_figure(landscape_figure(quadratic(), title="q"), path)
    with Image.open(path) as im:
        assert im.info["dpi"][0] == pytest.approx(200, abs=1)
        assert im.size == (2000, 880)  # 10 x 4.4 in at 200 dpi
    with pytest.raises(ValueError, match="`dpi`"):
        save_figure(landscape_figure(quadratic()), tmp_path / "x.png", dpi=0)


def test_grid_figure_mapping_grid_is_read_for_drawn_panels_only():
    """A `share_color` grid may leave out the cells of empty panels (None), as `mappings` could."""
    import numpy as np

    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    from landscape_gym.plotting import landscape_grid_figure
    from landscape_gym.plotting.scales import ColorMapping

    f = IllConditionedQuadratic(dim=3, k=1, eps=0.1)
    ls = evaluate(f, random_plane(f.center, seed=0), extent=1.0, resolution=5)
    mapping = ColorMapping.over([ls], "linear")
    fig = landscape_grid_figure([[ls, None]], share_color=[[mapping]], marks=[[iter([(0.1, 0.2)]), ()]])
    assert len(fig.axes) >= 2 and np.isfinite(mapping.levels).all()


def test_share_color_grid_draws_each_panel_with_its_mapping():
    """A grid of ColorMapping: panels of one mapping share its levels, a None panel has its own scale."""
    small, large = quadratic(scale=1.0), quadratic(scale=100.0)
    both = ColorMapping.over([small, large], "linear")
    fig = landscape_grid_figure([[small, large, small]], share_color=[[both, both, None]])
    l0, l1, l2 = contour_levels(fig)
    np.testing.assert_array_equal(l0, both.levels)
    np.testing.assert_array_equal(l1, both.levels)
    assert l2[-1] == pytest.approx(5.0)  # its own range
    logged = ColorMapping.over([large], "log")
    (only,) = contour_levels(landscape_grid_figure([[large]], share_color=[[logged]]))
    np.testing.assert_array_equal(only, logged.levels)  # the mapping's scale, whatever `scale` says


@pytest.mark.parametrize(("share_color", "match"), [
    ([[None], [None]], "one row per row of `landscapes`"),
    ([[None, None, None]], "row 0 should hold one entry per panel"),
    ([[None]], r"no entry for panel \(0, 1\)"),
    ([["row", None]], "a grid of ColorMapping"),
    ([None], "row 0"),
    (None, r"one of \[False, True, 'row', 'column'\] or a grid of ColorMapping"),
])
def test_bad_share_color_grids_name_the_argument(share_color, match):
    with pytest.raises(ValueError, match=match):
        landscape_grid_figure([[quadratic(), quadratic()]], share_color=share_color)
