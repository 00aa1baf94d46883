"""Figures out of the process: PNG files, RGB arrays for TensorBoard, and mesh data for its 3D viewer.

Holds :func:`save_figure` (a PNG written atomically, at :data:`~landscape_gym.plotting.style.SAVE_DPI` by
default), :func:`figure_to_array` (an RGB ``uint8`` image, at the figure's own dpi) and :func:`mesh_data`
(vertices, faces and colours for TensorBoard's mesh plugin).
"""

from __future__ import annotations

import io
import os

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from landscape_gym.common.atomic_files import atomic_write_bytes
from landscape_gym.common.validation import check_int, check_number, check_path
from landscape_gym.grid.landscape import Landscape
from landscape_gym.plotting.color_scale import check_color_limits, value_range
from landscape_gym.plotting.style import SAVE_DPI, cmap_name

__all__ = ["figure_to_array", "mesh_data", "save_figure"]


def figure_to_array(fig: Figure) -> np.ndarray:
    """Render ``fig`` to an RGB ``uint8`` array of shape (H, W, 3)."""
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = SAVE_DPI) -> None:
    """Write ``fig`` as a PNG atomically (never a half-written file), at ``dpi`` (default 200: print quality).

    The dpi is stored in the PNG (its ``pHYs`` chunk), so viewers and LaTeX size it right.
    """
    if not callable(getattr(fig, "savefig", None)):
        raise TypeError(f"`fig` should be a matplotlib Figure (e.g. from landscape_figure). "
                        f"Received {type(fig).__name__}")
    path = check_path(path, "path", what="file path (.png)")
    if path.suffix.lower() != ".png":
        raise ValueError(f"`path` should end in .png (save_figure writes PNG). Received {str(path)!r}")
    dpi = check_int(dpi, "dpi", low=1)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(path, buf.getvalue())


def mesh_data(landscape: Landscape, z_scale: float | None = None,
              color_limits: tuple[float, float] | None = None,
              height_limits: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """Vertices (1, N, 3), faces (1, F, 3) and colours (1, N, 3) of the slice's surface.

    A vertex is (a, height, b): the height is the y axis, the up axis of three.js, which TensorBoard's mesh
    viewer draws with.

    Heights are the values rescaled so that the surface is about as tall as the grid is wide
    (``z_scale`` overrides); NaN points are drawn at the worst finite height. ``color_limits=(lo, hi)`` maps
    colours over that range (clipped) instead of the slice's own
    (:func:`~landscape_gym.plotting.color_scale.value_range`, as the contour figures').
    ``height_limits=(lo, hi)`` fixes the height scale: ``lo`` is height 0 and ``hi`` the grid's width (or
    ``z_scale`` per unit of value), whatever the slice's own range, so meshes drawn with the same limits and scale
    compare height for height (values outside go below 0 or above). This
    is the layout of TensorBoard's mesh plugin (``SummaryWriter.add_mesh``).

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> from landscape_gym.grid.landscape import evaluate
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> ls = evaluate(f, random_plane(f.center, seed=0), resolution=3)
        >>> heights = mesh_data(ls, height_limits=(0.0, 4.0))["vertices"][0, :, 1]  # 4 is the grid's width, 2
        >>> bool(np.allclose(heights, ls.values.ravel() * 2 / 4))
        True
    """
    z_scale = check_number(z_scale, "z_scale", low=0, low_open=True, optional=True)
    if color_limits is not None:
        color_limits = check_color_limits(color_limits)
    vals = landscape.values
    n, m = vals.shape
    finite = np.isfinite(vals)
    if finite.any():
        worst = np.nanmax(vals) if landscape.sense == "min" else np.nanmin(vals)
        z = np.where(finite, vals, worst)
        span = float(z.max() - z.min()) or 1.0
    else:
        z = np.zeros_like(vals)
        span = 1.0
    width = float(max(np.ptp(landscape.alpha), np.ptp(landscape.beta)))
    base = float(z.min())
    if height_limits is not None:
        lo, hi = check_color_limits(height_limits, "height_limits")
        base, span = lo, (hi - lo) or 1.0
    scale = z_scale if z_scale is not None else width / span
    a, b = np.meshgrid(landscape.alpha, landscape.beta, indexing="ij")
    # y up (three.js, TensorBoard's mesh viewer): x = a, y = height, z = b.
    verts = np.stack([a.ravel(), (z - base).ravel() * scale, b.ravel()], axis=1)
    idx = np.arange(n * m).reshape(n, m)
    tl, tr, bl, br = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([tl, bl, tr], 1), np.stack([tr, bl, br], 1)], axis=0)
    lo, hi = color_limits if color_limits is not None else (value_range(landscape) or (0.0, 1.0))
    colors = colormaps[cmap_name(landscape.sense)](Normalize(lo, hi, clip=True)(z.ravel()))[:, :3] * 255
    return {"vertices": verts[None].astype(np.float32), "faces": faces[None].astype(np.int32),
            "colors": colors[None].astype(np.uint8)}
