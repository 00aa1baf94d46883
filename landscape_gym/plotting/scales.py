"""How slice values become colours: linear, log (of the gap to the best value) or symlog, shared or not.

Holds:

- :data:`SCALES`: ``"linear"``, ``"log"``, ``"symlog"`` and ``"auto"``.
- :class:`ColorMapping`: the resolved scale, its ``Normalize`` and contour levels, built over one or many slices
  by :meth:`ColorMapping.over`, so that panels drawn with one mapping share their colours.
- :func:`choose_scale`: what ``"auto"`` picks (log where the gaps to the best value span more than
  :data:`AUTO_LOG_DECADES` decades).
- :func:`choose_shared_scale`: what ``"auto"`` picks for several slices drawn on one mapping (an animation's
  frames): :func:`choose_scale`'s pick, unless a slice would look flat on it (:func:`color_coverage` below
  :data:`FLAT_FRACTION`), then the scale that gives the flattest slice the most colours (symlog for a run whose
  values grow by decades).
- :func:`color_coverage`: the fraction of a mapping's colour range that one slice's values span.

The scales:

- ``"linear"``: the values as they are.
- ``"log"``: the gap to the best value, ``|value − best|`` (best over every slice of the mapping), on a log
  scale: the shape of a valley whose walls climb by decades. The scale starts at the 2nd percentile of the
  gaps; smaller gaps (the best point's is 0) take the colour of that floor.
- ``"symlog"``: the values on matplotlib's symmetric log scale (linear within ``±linthresh``), for values
  that change sign and span decades (rewards, Hessian entries).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.colors import LogNorm, Normalize, SymLogNorm

from landscape_gym.common.validation import check_choice, check_int, check_number
from landscape_gym.plotting.color_scale import check_color_limits, value_range

__all__ = ["AUTO_LOG_DECADES", "FLAT_FRACTION", "SCALES", "ColorMapping", "choose_scale", "choose_shared_scale",
           "color_coverage"]

SCALES: tuple[str, ...] = ("linear", "log", "symlog", "auto")
"""Colour scales of slice figures."""
AUTO_LOG_DECADES = 2.0
"""``"auto"`` draws on a log scale where the gap to the best spans more than this many decades (between its
10th percentile and its maximum)."""
FLAT_FRACTION = 0.1
"""A slice drawn on a shared mapping looks flat when its values span less than this fraction of the colour range
(two of the default 20 contour levels)."""


def _finite(landscapes: Sequence[Any]) -> np.ndarray:
    vals = [np.asarray(ls.values, dtype=np.float64).ravel() for ls in landscapes]
    flat = np.concatenate(vals) if vals else np.zeros(0)
    return flat[np.isfinite(flat)]


def _best(landscapes: Sequence[Any]) -> float:
    finite = _finite(landscapes)
    if not finite.size:
        return 0.0
    return float(finite.min() if landscapes[0].sense == "min" else finite.max())


def choose_scale(landscapes: Sequence[Any]) -> str:
    """``"log"`` where the gaps to the best value span more than :data:`AUTO_LOG_DECADES` decades, else linear."""
    finite = _finite(landscapes)
    gap = np.abs(finite - _best(landscapes))
    positive = gap[gap > 0]
    if positive.size < 2:
        return "linear"
    return "log" if np.log10(positive.max() / np.percentile(positive, 10)) > AUTO_LOG_DECADES else "linear"


def color_coverage(mapping: ColorMapping, landscape: Any) -> float:
    """The fraction of ``mapping``'s colour range (0 to 1) that the finite values of ``landscape`` span, in the
    units drawn: 0 when the slice takes one colour (or has no finite value), 1 when it spans every colour."""
    shown = mapping.shown(landscape)
    finite = shown[np.isfinite(shown)]
    if not finite.size:
        return 0.0
    ends = np.clip(np.ma.getdata(mapping.norm(np.array([finite.min(), finite.max()]))), 0.0, 1.0)
    return float(abs(ends[1] - ends[0]))


def choose_shared_scale(landscapes: Sequence[Any], *, values_only: bool = False) -> str:
    """The scale of several slices drawn on one mapping (an animation's frames, the slices of a run).

    :func:`choose_scale`'s pick over all of them, unless on it some slice would look flat (its values spanning
    less than :data:`FLAT_FRACTION` of the colours: early slices of a run whose values grow by decades); then,
    of ``"linear"``, ``"symlog"`` and ``"log"``, the one on which the flattest slice spans the most colours
    (the first pick when none does better). ``values_only``: the limits are values, so the log scale of gaps
    is not a candidate.

    Example:
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> from landscape_gym.grid.landscape import Landscape
        >>> plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        >>> ab = np.linspace(-1, 1, 5)
        >>> bowl = 1.0 - np.add.outer(ab**2, ab**2) / 2  # 0 at the corners, 1 at the center
        >>> run = [Landscape(c * bowl, ab, ab, plane, sense="max") for c in (1.0, 10.0, 100.0, 1000.0)]
        >>> choose_scale(run[-1:]), choose_shared_scale(run[-1:]), choose_shared_scale(run)
        ('linear', 'linear', 'symlog')
    """
    items = list(landscapes)
    first = choose_scale(items)
    if values_only and first == "log":
        first = "linear"

    def flattest(scale: str) -> float:
        mapping = ColorMapping.over(items, scale)
        return min(color_coverage(mapping, ls) for ls in items)

    if not _finite(items).size or flattest(first) >= FLAT_FRACTION:
        return first
    candidates = [first] + [s for s in ("linear", "symlog", "log") if s != first and not (values_only and s == "log")]
    scores = {s: flattest(s) for s in candidates}
    best = max(candidates, key=lambda s: scores[s])  # ties: the earlier candidate, the first pick first
    return best if scores[best] > scores[first] else first


@dataclass(frozen=True)
class ColorMapping:
    """Values to colours: the scale, the norm and the contour levels of one or many slices."""

    scale: str
    """``"linear"``, ``"log"`` or ``"symlog"`` (``"auto"`` resolved)."""
    norm: Normalize
    """The colour normalization, in the units of :meth:`shown`."""
    levels: np.ndarray
    """Contour levels, in the units of :meth:`shown`."""
    best: float
    """The best finite value of the slices (the reference of the log scale's gap)."""
    clipped: bool
    """Whether some values lie outside the limits (drawn in the colour of the nearest limit)."""

    @classmethod
    def over(cls, landscapes: Sequence[Any], scale: str = "linear", *, levels: int = 20,
             color_limits: tuple[float, float] | None = None, linthresh: float | None = None) -> ColorMapping:
        """The mapping of ``landscapes`` (one or many slices, one sense) on ``scale``.

        ``color_limits=(lo, hi)`` are in the units shown (gaps for ``"log"``); default: the range of the slices.
        ``linthresh``: the linear range of ``"symlog"``; default the ``linthresh`` that ``color_limits`` carries
        (a :class:`~landscape_gym.plotting.color_scale.ColorLimits`), else the 10th percentile of the nonzero
        ``|values|``.
        """
        if linthresh is None:
            linthresh = getattr(color_limits, "linthresh", None)
        scale = check_choice(scale, "scale", SCALES)
        levels = check_int(levels, "levels", low=2)
        linthresh = check_number(linthresh, "linthresh", low=0, low_open=True, optional=True)
        if color_limits is not None:
            color_limits = check_color_limits(color_limits)
        landscapes = list(landscapes)
        if scale == "auto":
            scale = choose_scale(landscapes)
        best = _best(landscapes)
        finite = _finite(landscapes)
        shown = np.abs(finite - best) if scale == "log" else finite
        if scale == "log":
            positive = shown[shown > 0]
            hi = float(positive.max()) if positive.size else 1.0
            # The floor: the 2nd percentile of the gaps, so that a valley floor between grid points does not
            # drag the scale down by decades (and at most 8 decades below the top).
            lo = float(max(np.percentile(positive, 2), hi * 1e-8)) if positive.size else hi * 1e-3
            lo, hi = color_limits if color_limits is not None else (lo, hi if hi > lo else lo * 10)
            if lo <= 0:
                raise ValueError(f"`color_limits` of a log scale should be positive gaps. Received {color_limits!r}")
            norm: Normalize = LogNorm(lo, hi, clip=False)
            lv = np.geomspace(lo, hi, levels + 1)
        else:
            lo, hi = value_range(landscapes) or (0.0, 1.0)  # a flat range widened, as every colour scale's
            if color_limits is not None:
                lo, hi = color_limits
            if scale == "symlog":
                nonzero = np.abs(shown[shown != 0])
                lt = linthresh or (float(np.percentile(nonzero, 10)) if nonzero.size else 1.0)
                norm = SymLogNorm(lt, vmin=lo, vmax=hi, base=10)
                lv = np.asarray(norm.inverse(np.linspace(0.0, 1.0, levels + 1)), dtype=np.float64)
                lv[0], lv[-1] = lo, hi
            else:
                norm = Normalize(lo, hi)
                lv = np.linspace(lo, hi, levels + 1)
        clipped = bool(shown.size and (shown.min() < lv[0] or shown.max() > lv[-1]))
        return cls(scale, norm, np.unique(lv), best, clipped)

    def shown(self, landscape: Any) -> np.ndarray:
        """The values of ``landscape`` in the mapping's units: the gap to :attr:`best` on a log scale (the best
        point at the smallest level), else the values; NaN stays NaN."""
        vals = np.asarray(landscape.values, dtype=np.float64)
        if self.scale != "log":
            return vals
        return np.maximum(np.abs(vals - self.best), self.levels[0])

    @property
    def extend(self) -> str:
        """``contourf``'s ``extend``: colour values beyond the limits with the end colours."""
        return "both" if self.clipped else "neither"
