"""A run's slices as one animation on one colour scale: how the landscape around the parameters changes in training.

Holds:

- :func:`write_animation`: landscapes -> an animated GIF (or APNG for a ``.png`` path), one frame per slice, each
  drawn by :func:`~landscape_gym.plotting.slice_figure` (the project's style, the center named from the
  slice's metadata) with the same colour scale, limits and height axis (by default the range of all the slices
  together, :func:`~landscape_gym.plotting.color_scale.value_range`), so a colour means the same value in every frame;
  written atomically. The scale is ``"auto"`` by default (:func:`~landscape_gym.plotting.scales.choose_shared_scale`):
  linear unless a frame would look flat on the shared range (a run whose values grow by decades, where the first
  frames would be one colour), then symlog (or the log of the gap to the best value), with one linear range for
  every frame.
- :func:`animation_bytes`: the same, encoded in memory (the report embeds it).
- :func:`animate_run`: the slices of a run folder (:func:`landscape_gym.runs.data.load_run`) -> its animation,
  by default ``landscapes.gif`` beside the slices (what the SB3 callback and the CMA-ES hook call at the end).
- :func:`run_titles`: the frame titles of a run's snapshots (label and step, or CMA-ES generation).
- :data:`ANIMATION_NAME`, :data:`FORMATS`: the default file name, the formats by suffix.

The frames are encoded with imageio (Pillow's GIF and APNG writers), which gymnasium's MuJoCo extra already
installs: a maintained library for the one thing matplotlib's own animation writers would need ffmpeg or an
external ImageMagick for. imageio is imported when an animation is written.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from landscape_gym.common.validation import check_choice, check_int, check_number
from landscape_gym.grid.landscape import Landscape, atomic_write_bytes
from landscape_gym.plotting.color_scale import ColorLimits, check_color_limits, value_range

if TYPE_CHECKING:
    pass

__all__ = ["ANIMATION_NAME", "FORMATS", "animate_run", "animation_bytes", "run_titles",
           "write_animation"]

ANIMATION_NAME = "landscapes.gif"
"""File name of a run's animation, beside its slices."""
FORMATS: tuple[str, ...] = (".gif", ".png")
"""Animation formats by file suffix: GIF (256 colours a frame) or APNG (exact colours, larger)."""


def write_animation(
    landscapes: Sequence[Landscape],
    path: str | os.PathLike,
    *,
    titles: Sequence[str] | None = None,
    color_limits: tuple[float, float] | None = None,
    fps: float = 2.0,
    size: tuple[float, float] = (8.0, 3.6),
    dpi: int = 100,
    scale: str = "auto",
) -> Path:
    """Write ``landscapes`` as an animation at ``path`` (``.gif`` or ``.png``), one frame each; returns the path.

    ``color_limits`` default to the range of all the slices (one colour scale, one height axis); ``scale`` is
    ``"linear"``, ``"log"`` (the gap to the best value; limits in gaps), ``"symlog"`` or ``"auto"`` (the
    default: decided once over all the slices by :func:`~landscape_gym.plotting.scales.choose_shared_scale`, so
    that no frame is flat where another scale shows it; with ``color_limits``, which are values, linear or
    symlog); ``titles`` label the frames (default ``"slice i of n"``); ``fps`` frames per
    second; ``size`` (inches) and ``dpi`` set the frame's pixels (800 x 360 by default); the animation loops.

    Example:
        >>> import tempfile
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> from landscape_gym.grid.landscape import evaluate
        >>> import imageio.v3 as iio
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> p = random_plane(f.center, seed=0)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     out = write_animation([evaluate(f, p, extent=e, resolution=5) for e in (1.0, 2.0)], f"{d}/a.gif",
        ...                           size=(4, 2), dpi=40)
        ...     iio.imread(out, index=None).shape[0]  # frames
        2
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"`path` should end in one of {list(FORMATS)}. Received {str(path)!r}")
    data = animation_bytes(landscapes, fmt=path.suffix.lower(), titles=titles, color_limits=color_limits, fps=fps,
                           size=size, dpi=dpi, scale=scale)
    atomic_write_bytes(path, data)
    return path


def animation_bytes(
    landscapes: Sequence[Landscape],
    *,
    fmt: str = ".gif",
    titles: Sequence[str] | None = None,
    color_limits: tuple[float, float] | None = None,
    fps: float = 2.0,
    size: tuple[float, float] = (8.0, 3.6),
    dpi: int = 100,
    scale: str = "auto",
) -> bytes:
    """The encoded animation of :func:`write_animation` (``fmt`` one of :data:`FORMATS`), for embedding."""
    items = list(landscapes)
    if not items or not all(isinstance(ls, Landscape) for ls in items):
        raise ValueError(f"`landscapes` should be a non-empty sequence of Landscape. Received {len(items)} items")
    if fmt not in FORMATS:
        raise ValueError(f"`fmt` should be one of {list(FORMATS)}. Received {fmt!r}")
    if titles is not None and len(titles) != len(items):
        raise ValueError(f"`titles` should have one entry per landscape ({len(items)}). Received {len(titles)}")
    fps = check_number(fps, "fps", low=0, low_open=True, high=100)  # GIF delays are in 1/100 s
    dpi = check_int(dpi, "dpi", low=10)
    scale, limits = _scale_and_limits(items, scale, color_limits)
    frames = _frames(items, titles, limits, size, dpi, scale)
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", np.stack(frames), extension=fmt, duration=1000.0 / fps, loop=0)


def _scale_and_limits(items: list[Landscape], scale: str,
                      color_limits: tuple[float, float] | None) -> tuple[str, tuple[float, float] | None]:
    """The one scale of every frame (``"auto"`` decided over all the slices) and its limits in the units drawn
    (on a symlog scale a :class:`~landscape_gym.plotting.color_scale.ColorLimits` with the frames' one linear range)."""
    from matplotlib.colors import SymLogNorm

    from landscape_gym.plotting import SCALES, ColorMapping
    from landscape_gym.plotting.scales import choose_shared_scale

    scale = check_choice(scale, "scale", SCALES)
    given_linthresh = getattr(color_limits, "linthresh", None)  # ColorLimits of the caller's own
    if color_limits is not None:
        color_limits = check_color_limits(color_limits)
    if scale == "auto":
        scale = choose_shared_scale(items, values_only=color_limits is not None)
    if scale == "symlog":
        limits = color_limits or value_range(items)
        if limits is None:
            return scale, None
        # one linear range for every frame (that of all the slices together, unless the caller gave one)
        norm = ColorMapping.over(items, "symlog").norm
        assert isinstance(norm, SymLogNorm)  # what a symlog mapping is made with
        linthresh = given_linthresh or float(norm.linthresh)
        return scale, ColorLimits(*limits, linthresh=linthresh)
    if color_limits is not None:
        return scale, color_limits
    if scale != "log":
        return scale, value_range(items)
    if not any(np.isfinite(ls.values).any() for ls in items):
        return scale, None
    mapping = ColorMapping.over(items, "log")  # the gaps of every slice: one floor and one top for all frames
    return scale, (float(mapping.levels[0]), float(mapping.levels[-1]))


def _frames(items: list[Landscape], titles: Sequence[str] | None, limits: tuple[float, float] | None,
            size: tuple[float, float], dpi: int, scale: str) -> list[np.ndarray]:
    from landscape_gym.plotting import figure_to_array

    frames = []
    for i, ls in enumerate(items):
        title = titles[i] if titles is not None else f"slice {i + 1} of {len(items)}"
        from landscape_gym.plotting import slice_figure

        fig = slice_figure(ls, title, size=size, dpi=dpi, scale=scale, color_limits=limits)
        frames.append(figure_to_array(fig))
        fig.clear()
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:  # same figure size and dpi give the same pixels; crop to be safe
        h, w = min(s[0] for s in shapes), min(s[1] for s in shapes)
        frames = [f[:h, :w] for f in frames]
    return frames


def run_titles(snapshots: Sequence) -> list[str]:
    """Frame titles of a run's :class:`~landscape_gym.runs.data.Snapshot` list: label and step or generation."""
    return [f"{s.landscape.label}, generation {s.generation}" if s.generation is not None
            else f"{s.landscape.label}, step {s.step:,}" for s in snapshots]


def animate_run(path: str | os.PathLike, out: str | os.PathLike | None = None, **kwargs: Any) -> Path | None:
    """Write the animation of the run (or slice folder) at ``path``; returns its path, or None without slices.

    ``out`` defaults to :data:`ANIMATION_NAME` in the run's slice folder (``<save_dir>/landscapes.gif``). The
    frames are titled with the step (SB3 timesteps or CMA-ES generation); ``kwargs`` go to
    :func:`write_animation`.
    """
    from landscape_gym.runs.data import load_run

    run = load_run(path)
    if not run.snapshots:
        return None
    target = Path(out) if out is not None else run.snapshots[0].path.parent / ANIMATION_NAME
    return write_animation(run.slices, target, titles=run_titles(run.snapshots), **kwargs)
