"""The colour limits of many slices, so that images of a run show change rather than each slice's own range.

How values become colours (the scale, its norm and levels) is :class:`~landscape_gym.plotting.scales.ColorMapping`;
this module gives the ``(lo, hi)`` limits that mappings are built with. Holds:

- :class:`RunColorLimits`: a run's colour limits over time, fed slice by slice: it gives the ``(lo, hi)`` to draw
  each with: ``"first"`` (the first slice's range kept), ``"running"`` (the union of the ranges so far), a fixed
  pair, or ``None`` (each slice its own range, no limits). ``ColorScale``, its earlier name, is a deprecated
  alias (since 0.3, goes in 0.4).
- :data:`COLOR_LIMIT_MODES`: the named modes (``"first"``, ``"running"``).
- :func:`value_range`: (min, max) of the finite values of one or many slices (the shared scale of an
  animation or a side-by-side report).
- :func:`check_color_limits`: the check of a ``(lo, hi)`` pair.
- :class:`ColorLimits`: a ``(lo, hi)`` pair that also carries a symlog scale's linear range, so that every slice
  drawn with it gets the same mapping (an animation's frames).
- :data:`DEFAULT_COLOR_LIMITS`: the mode of a run's colour limits by default (``"running"``).

The figures of :mod:`landscape_gym.plotting` take the limits as ``color_limits=(lo, hi)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from landscape_gym.common.deprecation import renamed_attributes
from landscape_gym.common.validation import check_choice, check_number
from landscape_gym.grid.landscape import Landscape

__all__ = ["COLOR_LIMIT_MODES", "DEFAULT_COLOR_LIMITS", "ColorLimits", "RunColorLimits", "check_color_limits",
           "value_range"]

COLOR_LIMIT_MODES: tuple[str, ...] = ("first", "running")
"""The modes of :class:`RunColorLimits` besides a fixed ``(lo, hi)`` pair and ``None``."""
DEFAULT_COLOR_LIMITS = "running"
"""The colour limits of a run's images by default. ``"running"`` is the one mode that is shared, never clips and
needs nothing in advance: every image is drawn on the union of the ranges so far, so a colour means one value in
every image, and the first slices, drawn on their own range, are not flat (with ``"first"`` the later slices of a
run whose return grows clip at the first's maximum; with ``None`` no two images share their colours)."""


def check_color_limits(limits: Any, name: str = "color_limits") -> tuple[float, float]:
    """A ``(lo, hi)`` pair of finite numbers with ``lo < hi`` (``ValueError`` otherwise)."""
    if isinstance(limits, str) or not isinstance(limits, Sequence | np.ndarray) or len(limits) != 2:
        raise ValueError(f"`{name}` should be a pair (lo, hi) of finite numbers. Received {limits!r}")
    lo, hi = check_number(limits[0], name), check_number(limits[1], name)
    if not lo < hi:  # an empty range would map every value to one colour
        raise ValueError(f"`{name}` should be a pair (lo, hi) with lo < hi. Received {limits!r}")
    return lo, hi


class ColorLimits(tuple):
    """``(lo, hi)`` colour limits that may carry the linear range of a symlog scale (``linthresh``).

    It is a plain pair wherever limits are taken; :meth:`landscape_gym.plotting.ColorMapping.over` also reads
    its ``linthresh``, so slices drawn one by one with the same ``ColorLimits`` share one symlog mapping (a
    symlog scale's linear range otherwise comes from each slice's own values).

    Example:
        >>> limits = ColorLimits(-3.0, 1000.0, linthresh=0.5)
        >>> tuple(limits), limits.linthresh, limits == (-3.0, 1000.0)
        ((-3.0, 1000.0), 0.5, True)
    """

    linthresh: float | None

    def __new__(cls, lo: float, hi: float, linthresh: float | None = None) -> ColorLimits:
        pair = check_color_limits((lo, hi))
        self = super().__new__(cls, pair)
        self.linthresh = check_number(linthresh, "linthresh", low=0, low_open=True, optional=True)
        return self

    def __getnewargs__(self) -> tuple[float, float, float | None]:  # pickled with its linthresh
        return (self[0], self[1], self.linthresh)

    def __repr__(self) -> str:
        return f"ColorLimits({self[0]!r}, {self[1]!r}, linthresh={self.linthresh!r})"


def value_range(landscapes: Landscape | Sequence[Landscape]) -> tuple[float, float] | None:
    """(min, max) of the finite values of one or many slices, widened when flat; None when none is finite.

    A flat range (every value equal) is widened by 0.5 on each side, or by 1e-6 of the value, whichever is
    larger, so that it can be a colour scale.

    Example:
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        >>> ab = np.linspace(-1, 1, 2)
        >>> one = Landscape(np.array([[0.0, 1.0], [np.nan, 3.0]]), ab, ab, plane)
        >>> two = Landscape(np.array([[-2.0, 1.0], [1.0, 1.0]]), ab, ab, plane)
        >>> value_range(one), value_range([one, two]), value_range(Landscape(np.ones((2, 2)), ab, ab, plane))
        ((0.0, 3.0), (-2.0, 3.0), (0.5, 1.5))
    """
    items = [landscapes] if isinstance(landscapes, Landscape) else list(landscapes)
    finite = [v[np.isfinite(v)] for v in (np.asarray(ls.values, dtype=np.float64) for ls in items)]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo = float(min(v.min() for v in finite))
    hi = float(max(v.max() for v in finite))
    if hi <= lo:
        pad = max(0.5, abs(lo) * 1e-6)
        lo, hi = lo - pad, hi + pad
    return lo, hi


class RunColorLimits:
    """A run's colour limits over time: fed slice by slice, :meth:`update` gives the ``(lo, hi)`` to draw each
    slice with, so that the slices of a run share their colours.

    Args:
        mode: ``None`` (each slice on its own scale: :meth:`update` returns None), ``"first"`` (the range of
            the first slice with a finite value, kept for every later one), ``"running"`` (the union of the
            ranges seen so far, this slice included), or a fixed ``(lo, hi)``.

    A value outside the limits is drawn in the colour of the nearest limit. With ``"running"`` two successive
    slices get the same limits whenever the later one's values lie within the range so far; otherwise the scale
    widens to take them in (an image already written keeps its limits). ``color_limits=`` of the TensorBoard
    writer, the SB3 callback and the CMA-ES hook is its ``mode``; the writer and the callback also take an
    instance, to share one run's limits. The SB3 callback's default is ``"running"`` (:data:`DEFAULT_COLOR_LIMITS`,
    why there). ``ColorScale`` is the deprecated alias of this class (since 0.3, goes in 0.4).

    Example:
        >>> from landscape_gym.grid.landscape import Landscape
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        >>> def flat(v): return Landscape(np.full((3, 3), v), np.linspace(-1, 1, 3), np.linspace(-1, 1, 3), plane)
        >>> first, running = RunColorLimits("first"), RunColorLimits("running")
        >>> [first.update(flat(v)) for v in (0.0, 4.0)], [running.update(flat(v)) for v in (0.0, 4.0)]
        ([(-0.5, 0.5), (-0.5, 0.5)], [(-0.5, 0.5), (-0.5, 4.5)])
    """

    def __init__(self, mode: str | tuple[float, float] | None = None) -> None:
        if mode is None or isinstance(mode, str):
            self.mode = None if mode is None else check_choice(mode, "color_limits", COLOR_LIMIT_MODES)
            self.limits: tuple[float, float] | None = None
        else:
            self.mode = "fixed"
            self.limits = check_color_limits(mode)
        """The limits so far (None before the first finite slice, and always with mode None)."""

    def update(self, landscape: Landscape) -> tuple[float, float] | None:
        """The limits to draw ``landscape`` with (and, for ``"first"``/``"running"``, take it into account)."""
        if self.mode is None or self.mode == "fixed":
            return self.limits
        rng = value_range(landscape)
        if rng is not None:
            if self.limits is None:
                self.limits = rng
            elif self.mode == "running":
                self.limits = (min(self.limits[0], rng[0]), max(self.limits[1], rng[1]))
        return self.limits


__getattr__ = renamed_attributes(
    __name__, {"ColorScale": (RunColorLimits, "landscape_gym.plotting.RunColorLimits (the same class)")}, since="0.3")
