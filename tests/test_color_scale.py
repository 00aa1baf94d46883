"""One colour scale over many slices: the modes of RunColorLimits, the figures' ``color_limits`` and the animation."""

from __future__ import annotations

import math

import imageio.v3 as iio
import numpy as np
import pytest
from matplotlib import colormaps
from matplotlib.figure import Figure

import landscape_gym.plotting as plotting
from landscape_gym.grid.landscape import Landscape
from landscape_gym.grid.planes import plane_from_directions
from landscape_gym.plotting.color_scale import RunColorLimits, check_color_limits, value_range
from landscape_gym.runs.animation import ANIMATION_NAME, animate_run, animation_bytes, write_animation

AB = np.linspace(-1.0, 1.0, 3)
PLANE = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))


def grid(values, sense="max") -> Landscape:
    return Landscape(np.asarray(values, dtype=float), AB, AB, PLANE, sense=sense, label="return")


LOW = grid(np.arange(9.0).reshape(3, 3))  # 0 .. 8
HIGH = grid(np.arange(9.0).reshape(3, 3) + 10)  # 10 .. 18


def test_modes():
    first = RunColorLimits("first")
    assert [first.update(ls) for ls in (LOW, HIGH)] == [(0.0, 8.0), (0.0, 8.0)]
    running = RunColorLimits("running")
    assert [running.update(ls) for ls in (HIGH, LOW)] == [(10.0, 18.0), (0.0, 18.0)]
    fixed, own = RunColorLimits((1, 2)), RunColorLimits(None)
    assert [fixed.update(ls) for ls in (LOW, HIGH)] == [(1.0, 2.0), (1.0, 2.0)]
    assert [own.update(ls) for ls in (LOW, HIGH)] == [None, None]


def test_a_slice_without_finite_values_does_not_set_the_scale():
    scale = RunColorLimits("first")
    assert scale.update(grid(np.full((3, 3), np.nan))) is None
    assert scale.update(LOW) == (0.0, 8.0)
    assert value_range([grid(np.full((3, 3), np.nan)), HIGH]) == (10.0, 18.0)


@pytest.mark.parametrize("bad", [(1, 1), (2, 1), (0, math.nan), (0, math.inf), "first", (1, 2, 3), 5])
def test_bad_limits_are_refused(bad):
    with pytest.raises(ValueError, match="color_limits"):
        check_color_limits(bad)


@pytest.mark.parametrize("bad", ["firts", "", "Running"])
def test_bad_modes_are_refused(bad):
    with pytest.raises(ValueError, match="color_limits"):
        RunColorLimits(bad)


def test_mesh_colours_follow_the_limits():
    mesh = plotting.mesh_data(LOW, color_limits=(0.0, 16.0))
    # Value v on limits (0, 16) is viridis((v - 0) / 16); a return (sense max) uses viridis itself.
    expected = (colormaps["viridis"](LOW.values.ravel() / 16.0)[:, :3] * 255).astype(np.uint8)
    np.testing.assert_array_equal(mesh["colors"][0], expected)
    own = plotting.mesh_data(LOW)  # its own range, 0..8: the top value gets the top colour
    top = (np.array(colormaps["viridis"](1.0)[:3]) * 255).astype(np.uint8)
    np.testing.assert_array_equal(own["colors"][0, -1], top)


def test_a_flat_mesh_takes_the_colour_of_a_flat_contour():
    """The mesh's own colour range is the contours' (value_range): a flat slice is the middle colour in both."""
    flat = grid(np.full((3, 3), 4.0))
    middle = (np.array(colormaps["viridis"](0.5)[:3]) * 255).astype(np.uint8)
    np.testing.assert_array_equal(plotting.mesh_data(flat)["colors"][0], np.tile(middle, (9, 1)))
    assert plotting.ColorMapping.over([flat]).norm(4.0) == pytest.approx(0.5)


def test_contour_levels_span_the_limits():
    fig = Figure()
    cs = plotting.draw_contour(fig.add_subplot(1, 1, 1), HIGH, levels=10, color_limits=(0.0, 20.0))
    np.testing.assert_allclose(cs.levels, np.linspace(0.0, 20.0, 11))
    own = plotting.draw_contour(Figure().add_subplot(1, 1, 1), HIGH, levels=10)
    assert own.levels[0] >= 9.0 and own.levels[-1] <= 19.0


def test_the_animation_draws_every_frame_on_the_range_of_all_slices(monkeypatch, tmp_path):
    import landscape_gym.plotting.contour as contour

    seen = []
    real = contour.landscape_figure

    def spy(ls, *args, **kwargs):
        seen.append(kwargs["color_limits"])
        return real(ls, *args, **kwargs)

    monkeypatch.setattr(contour, "landscape_figure", spy)  # slice_figure, which draws every frame, calls it there
    out = write_animation([LOW, HIGH, LOW], tmp_path / "a.gif", fps=4, size=(4, 2), dpi=40)
    assert seen == [(0.0, 18.0)] * 3
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 3
    meta = iio.immeta(out)
    assert meta["loop"] == 0 and meta["duration"] == 250  # 1000 ms / 4 fps
    apng = animation_bytes([LOW, HIGH], fmt=".png", size=(4, 2), dpi=40, color_limits=(5, 6))
    assert apng[:8] == b"\x89PNG\r\n\x1a\n" and iio.imread(apng, index=None).shape[0] == 2
    assert seen[-2:] == [(5.0, 6.0)] * 2


def test_animate_run_writes_beside_the_slices(tmp_path):
    folder = tmp_path / "landscapes"
    for g, ls in ((1, LOW), (5, HIGH)):
        Landscape(ls.values, AB, AB, PLANE, sense="max", label="return", metadata={"generation": g}).save(
            folder / f"generation-{g:06d}")
    out = animate_run(tmp_path, size=(4, 2), dpi=40)
    assert out == folder / ANIMATION_NAME
    assert iio.imread(out, index=None).shape[0] == 2
    assert animate_run(tmp_path / "landscapes", out=tmp_path / "b.png", size=(4, 2), dpi=40) == tmp_path / "b.png"


@pytest.mark.parametrize("kwargs, match", [({"fps": 0}, "fps"), ({"titles": ["one"]}, "titles"),
                                           ({"color_limits": (1, 0)}, "color_limits")])
def test_animation_arguments_are_checked(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        write_animation([LOW, HIGH], tmp_path / "a.gif", **kwargs)
    with pytest.raises(ValueError, match="path"):
        write_animation([LOW], tmp_path / "a.mp4")
    with pytest.raises(ValueError, match="landscapes"):
        write_animation([], tmp_path / "a.gif")


def test_a_grid_figure_can_share_one_colour_scale():
    from matplotlib.contour import ContourSet

    def levels(fig):
        return [[c for c in ax.collections if isinstance(c, ContourSet)][0].levels for ax in fig.axes
                if any(isinstance(c, ContourSet) for c in ax.collections)]

    shared = levels(plotting.landscape_grid_figure([[LOW, HIGH]], share_color=True))
    assert len(shared) == 2  # the filled contours of both panels
    for lv in shared:
        np.testing.assert_allclose(lv, np.linspace(0.0, 18.0, 21))
    own = levels(plotting.landscape_grid_figure([[LOW, HIGH]]))
    assert own[0][-1] <= 8.0 + 1e-9 and own[-1][0] >= 10.0 - 1e-9
