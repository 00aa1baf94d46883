"""Slices of one run are comparable by default: the SB3 callback's images share a running colour scale, and the
run's animation keeps its first frames readable when the values grow by decades (symlog, one linear range)."""

from __future__ import annotations

import pickle
import warnings

import imageio.v3 as iio
import numpy as np
import pytest

import landscape_gym.plotting
from landscape_gym.grid.landscape import Landscape, load_landscape
from landscape_gym.grid.planes import plane_from_directions
from landscape_gym.plotting import ColorMapping, slice_figure
from landscape_gym.plotting.color_scale import DEFAULT_COLOR_LIMITS, ColorLimits, RunColorLimits
from landscape_gym.plotting.scales import FLAT_FRACTION, choose_scale, choose_shared_scale, color_coverage
from landscape_gym.runs.animation import _scale_and_limits, write_animation

PLANE = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
AB = np.linspace(-1.0, 1.0, 9)
BOWL = 1.0 - np.add.outer(AB**2, AB**2) / 2  # a hill: 1 at the center, 0 at the corners


def _return_slice(values: np.ndarray) -> Landscape:
    return Landscape(np.asarray(values, dtype=np.float64), AB, AB, PLANE, sense="max", label="mean return")


# A run whose return grows by decades: the hill's height is 1, 10, 100 and 1000 at its four slices.
GROWING = [_return_slice(c * BOWL) for c in (1.0, 10.0, 100.0, 1000.0)]


def _record_limits(monkeypatch) -> list:
    """The ``color_limits`` of every slice image drawn from now on (the writer draws through slice_figure)."""
    calls = []
    real = landscape_gym.plotting.slice_figure

    def recording(landscape, title=None, **kwargs):
        calls.append(kwargs.get("color_limits"))
        return real(landscape, title, **kwargs)

    monkeypatch.setattr(landscape_gym.plotting, "slice_figure", recording)
    return calls


def test_the_callbacks_default_is_the_running_scale():
    from landscape_gym.callbacks import LandscapeCallback

    assert DEFAULT_COLOR_LIMITS == "running"
    assert LandscapeCallback("Pendulum-v1").color_scale.mode == "running"
    assert LandscapeCallback("Pendulum-v1", color_limits=None).color_scale.mode is None  # each image its own


def test_successive_images_of_a_run_share_their_colour_limits(tmp_path, monkeypatch):
    from landscape_gym.callbacks import LandscapeTensorBoardWriter

    calls = _record_limits(monkeypatch)
    writer = LandscapeTensorBoardWriter(tmp_path, color_limits=RunColorLimits(DEFAULT_COLOR_LIMITS), log_mesh=False)
    first = _return_slice(-10.0 + 15.0 * BOWL)  # -10 .. 5
    inside = _return_slice(-4.0 + 6.0 * BOWL)  # -4 .. 2: within the range so far
    beyond = _return_slice(-20.0 + 21.0 * BOWL)  # -20 .. 1: below it
    for step, ls in enumerate((first, inside, beyond)):
        writer.log(ls, step)
    writer.close()
    assert calls[0] == (-10.0, 5.0)  # the first slice on its own range: not flat
    assert calls[1] == calls[0]  # the next one on the same colour bar
    assert calls[2] == (-20.0, 5.0)  # the union: a colour still means the value it meant before


def test_the_callbacks_images_are_on_the_union_of_the_ranges_so_far(tmp_path, monkeypatch):
    from stable_baselines3 import PPO

    from landscape_gym.callbacks import LandscapeCallback

    calls = _record_limits(monkeypatch)
    model = PPO("MlpPolicy", "Pendulum-v1", n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8]))
    cb = LandscapeCallback("Pendulum-v1", every_timesteps=32, resolution=3, max_steps=20, log_dir=tmp_path,
                           save_model=False, mode="sync")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.learn(96, callback=cb)
    values = [load_landscape(p / "landscape").values for p in cb.snapshots]
    assert len(values) >= 3 and len(calls) == 2 * len(values)  # the images, then the animation's frames
    images = calls[:len(values)]
    for k, limits in enumerate(images):  # the running union, from the slices' own files
        lo = min(float(np.nanmin(v)) for v in values[:k + 1])
        hi = max(float(np.nanmax(v)) for v in values[:k + 1])
        assert limits == pytest.approx((lo, hi))
    for before, after in zip(images[:-1], images[1:], strict=True):  # the scale only widens
        assert after[0] <= before[0] and after[1] >= before[1]


def _colours(frame: np.ndarray, landscape: Landscape, limits, scale: str) -> int:
    """The colours that each fill at least 1 % of a frame's contour panel (below its legend, top right): 1 for
    a flat square."""
    fig = slice_figure(landscape, "t", size=(8.0, 3.6), dpi=100, scale=scale, color_limits=limits)
    fig.canvas.draw()
    box = fig.axes[0].get_window_extent()  # the frame's layout: same figure, size and dpi
    height = frame.shape[0]
    x0, x1 = int(box.x0 + 0.03 * box.width), int(box.x0 + 0.97 * box.width)
    y0, y1 = int(height - (box.y0 + 0.75 * box.height)), int(height - (box.y0 + 0.03 * box.height))
    patch = frame[y0:y1, x0:x1, :3].reshape(-1, 3) // 8  # GIF palettes move colours by a few units
    _, counts = np.unique(patch, axis=0, return_counts=True)
    return int((counts >= 0.01 * counts.sum()).sum())


def test_the_animations_first_frame_is_not_flat_when_values_grow_by_decades(tmp_path):
    scale, limits = _scale_and_limits(GROWING, "auto", None)
    assert scale == "symlog" and tuple(limits) == (0.0, 1000.0)
    # one linear range for every frame: each slice drawn alone with these limits gets the same mapping
    norms = [ColorMapping.over([ls], "symlog", color_limits=limits).norm for ls in GROWING]
    assert len({n.linthresh for n in norms}) == 1 and norms[0].linthresh == limits.linthresh
    frames = iio.imread(write_animation(GROWING, tmp_path / "run.gif"), index=None)
    linear = iio.imread(write_animation(GROWING, tmp_path / "linear.gif", scale="linear"), index=None)
    assert frames.shape[0] == 4
    # On the linear scale the first slice spans 1/1000 of the colours: one flat colour. Symlog shows its hill.
    assert _colours(linear[0], GROWING[0], (0.0, 1000.0), "linear") == 1
    assert _colours(linear[1], GROWING[1], (0.0, 1000.0), "linear") == 1
    assert min(_colours(frame, ls, limits, "symlog") for frame, ls in zip(frames, GROWING, strict=True)) >= 3


def test_color_coverage_is_the_share_of_the_colour_range():
    linear = ColorMapping.over(GROWING, "linear")
    assert [color_coverage(linear, ls) for ls in GROWING] == pytest.approx([0.001, 0.01, 0.1, 1.0])
    symlog = ColorMapping.over(GROWING, "symlog")
    t = symlog.norm  # the first slice's span on matplotlib's own symlog transform
    assert color_coverage(symlog, GROWING[0]) == pytest.approx(float(t(1.0) - t(0.0)))
    assert color_coverage(symlog, GROWING[0]) > FLAT_FRACTION


def test_choose_shared_scale_keeps_the_single_slice_pick_unless_a_slice_is_flat():
    assert choose_shared_scale(GROWING[-1:]) == choose_scale(GROWING[-1:]) == "linear"
    assert choose_shared_scale(GROWING[2:]) == "linear"  # 0..100 beside 0..1000 spans a tenth: not flat
    assert choose_shared_scale(GROWING) == "symlog"
    # a cost valley whose walls climb by decades: log of the gap, except where the limits are values
    valley = Landscape(10.0 ** (4 * np.add.outer(AB**2, AB**2)) - 1.0, AB, AB, PLANE)
    assert choose_shared_scale([valley]) == "log"
    assert choose_shared_scale([valley], values_only=True) in ("linear", "symlog")


def test_color_limits_carry_their_linear_range():
    limits = ColorLimits(-3.0, 1000.0, linthresh=0.25)
    assert limits == (-3.0, 1000.0) and pickle.loads(pickle.dumps(limits)).linthresh == 0.25
    assert ColorMapping.over([GROWING[0]], "symlog", color_limits=limits).norm.linthresh == 0.25
    with pytest.raises(ValueError, match="linthresh"):
        ColorLimits(0.0, 1.0, linthresh=-1.0)
    with pytest.raises(ValueError, match="color_limits"):
        ColorLimits(1.0, 0.0)
