"""1D lines through parameter space: checkpoint interpolation, line searches along the gradient, and cliffs.

Holds:

- :class:`Line`: plain data, the objective's values at ``t`` along ``θ(t)``, the line's origin and direction
  (and, for an interpolation, its second endpoint), the objective's ``sense`` and ``label``, the named points
  of the line (``landmarks``: the checkpoints at ``t = 0`` and ``t = 1``, a line search's start) and metadata.
- :func:`interpolation_line`: the linear interpolation ``θ(t) = (1 − t) θa + t θb`` between two checkpoints
  (Goodfellow, Vinyals and Saxe, "Qualitatively characterizing neural network optimization problems",
  arXiv:1412.6544; the paper's reference [30], §2), optionally extended beyond both checkpoints.
- :func:`gradient_line`: the objective along the normalized gradient from a point, ascent for a reward
  (``sense="max"``), descent for a cost (``"min"``), or along any given direction.
- :class:`Cliff` and :func:`find_cliffs`: sudden large drops of the value between consecutive points of a
  line, after the criteria of Sullivan, Terry, Black and Dickerson, "Cliff Diving: Exploring Reward Surfaces
  in Reinforcement Learning Environments" (ICML 2022, arXiv:2205.07015); see :func:`find_cliffs`.

Every point of a line goes to the objective in one batched call (``batch_size`` points at a time for long
lines). Failed points (non-finite values) are stored as NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from landscape_gym.analysis.curvature import gradient
from landscape_gym.common.validation import (
    check_array,
    check_choice,
    check_int,
    check_mapping,
    check_number,
    check_pair,
)
from landscape_gym.objectives.base import Objective, check_sense

__all__ = ["BASELINES", "LINE_KINDS", "WALKS", "Cliff", "Line", "find_cliffs", "gradient_line", "interpolation_line"]

LINE_KINDS: tuple[str, ...] = ("interpolation", "gradient", "direction")
"""What a :class:`Line` follows: two checkpoints, the normalized gradient, or a given direction."""
BASELINES: tuple[str, ...] = ("auto", "zero", "worst")
"""What :func:`find_cliffs` measures its ratios from (see there)."""
WALKS: tuple[str, ...] = ("outward", "forward")
"""Which way :func:`find_cliffs` walks a line: away from ``t = 0`` on both sides, or toward increasing ``t``."""

INTERPOLATION_LABEL = r"interpolation coefficient $t$   ($\theta = (1-t)\,\theta_a + t\,\theta_b$)"


@dataclass(frozen=True, eq=False)
class Line:
    """An objective's values along a straight line ``θ(t)`` through parameter space (plain data).

    ``θ(t) = origin + t · direction``; an interpolation line also keeps its second checkpoint ``end`` and is
    evaluated as ``(1 − t) · origin + t · end``, so that ``θ(0)`` and ``θ(1)`` are the checkpoints exactly.

    Example:
        >>> import numpy as np
        >>> line = Line(t=np.array([0.0, 1.0]), values=np.array([1.0, 3.0]), origin=np.zeros(2),
        ...             direction=np.array([1.0, 0.0]), sense="max")
        >>> line.points().tolist()
        [[0.0, 0.0], [1.0, 0.0]]
        >>> line.value_at(0.5)
        2.0
    """

    t: np.ndarray
    """Line coordinates, strictly increasing, shape (n,)."""
    values: np.ndarray
    """Objective values at ``t``, shape (n,); NaN where a point failed."""
    origin: np.ndarray
    """``θ(0)``, shape (d,)."""
    direction: np.ndarray
    """``θ(1) − θ(0)`` (unit length for a gradient line), shape (d,)."""
    sense: str
    """``"min"`` (a cost) or ``"max"`` (a reward)."""
    label: str = "value"
    """The quantity (the objective's ``label``: "cost", "mean return")."""
    kind: str = "direction"
    """One of :data:`LINE_KINDS`."""
    end: np.ndarray | None = None
    """The second checkpoint ``θ(1)`` of an interpolation line, else None."""
    t_label: str = "$t$"
    """What ``t`` is, for axis labels."""
    landmarks: tuple[tuple[float, str], ...] = ()
    """Named points of the line as ``(t, name)``: the checkpoints, a line search's start."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """Plain data about how the line was made (objective metadata, gradient norm, ...)."""

    def __post_init__(self) -> None:
        t = check_array(self.t, "t", ndim=1)
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise ValueError(f"`t` should hold at least 2 strictly increasing values. Received {t.tolist()!r}")
        values = check_array(self.values, "values", ndim=1, finite=False)
        if values.shape != t.shape:
            raise ValueError(f"`values` should have the shape of `t` {t.shape}. Received {values.shape}")
        origin = check_array(self.origin, "origin", ndim=1)
        direction = check_array(self.direction, "direction", ndim=1)
        end = None if self.end is None else check_array(self.end, "end", ndim=1)
        for name, vec in (("direction", direction), ("end", end)):
            if vec is not None and vec.shape != origin.shape:
                raise ValueError(f"`{name}` should have the shape of `origin` {origin.shape}. Received {vec.shape}")
        marks = tuple((check_number(m[0], "landmarks"), str(m[1])) for m in self.landmarks)
        for name, value in (("t", t), ("values", np.where(np.isfinite(values), values, np.nan)),
                            ("origin", origin), ("direction", direction), ("end", end),
                            ("sense", check_sense(self.sense)), ("kind", check_choice(self.kind, "kind", LINE_KINDS)),
                            ("landmarks", marks), ("metadata", check_mapping(self.metadata, "metadata"))):
            object.__setattr__(self, name, value)

    def points(self, t: Any = None) -> np.ndarray:
        """The (k, d) parameter vectors ``θ(t)`` at ``t`` (default: the line's own ``t``)."""
        tt = self.t if t is None else check_array(t, "t", ndim=1)
        if self.end is not None:
            return (1.0 - tt)[:, None] * self.origin + tt[:, None] * self.end
        return self.origin + tt[:, None] * self.direction

    def value_at(self, t: float) -> float:
        """The value at ``t``: the sample there, else linear interpolation of the finite samples (NaN outside)."""
        t = check_number(t, "t")
        hit = np.flatnonzero(self.t == t)
        if hit.size:
            return float(self.values[hit[0]])
        ok = np.isfinite(self.values)
        if ok.sum() < 2 or not self.t[ok][0] <= t <= self.t[ok][-1]:
            return math.nan
        return float(np.interp(t, self.t[ok], self.values[ok]))

    def cliffs(self, **options: Any) -> list[Cliff]:
        """:func:`find_cliffs` of this line (``options``: its keyword arguments)."""
        return find_cliffs(self, **options)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready plain data (NaN values as None); :meth:`from_dict` reads it back."""
        return {"t": self.t.tolist(), "values": [None if math.isnan(v) else v for v in self.values.tolist()],
                "origin": self.origin.tolist(), "direction": self.direction.tolist(), "sense": self.sense,
                "label": self.label, "kind": self.kind, "end": None if self.end is None else self.end.tolist(),
                "t_label": self.t_label, "landmarks": [list(m) for m in self.landmarks],
                "metadata": dict(self.metadata)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Line:
        """The line of a :meth:`to_dict` dictionary."""
        data = check_mapping(data, "data", optional=False)
        values = [math.nan if v is None else v for v in data.get("values", [])]
        return cls(**{**data, "values": np.asarray(values, dtype=np.float64),
                      "landmarks": tuple(tuple(m) for m in data.get("landmarks", ()))})


def _check_objective(objective: Any) -> Objective:
    if not isinstance(objective, Objective):
        raise ValueError(f"`objective` should be a landscape_gym Objective. Received {type(objective).__name__}")
    return objective


def _check_point(value: Any, name: str, dim: int) -> np.ndarray:
    arr = check_array(value, name, ndim=1)
    if arr.shape != (dim,):
        raise ValueError(f"`{name}` should have shape ({dim},) (the objective's dimension). Received {arr.shape}")
    return arr


def _with_points(t: np.ndarray, marks: tuple[float, ...]) -> np.ndarray:
    """``t`` with every mark inside its range added (so that the named points are sampled exactly)."""
    inside = [m for m in marks if t[0] <= m <= t[-1]]
    return np.unique(np.concatenate([t, np.asarray(inside, dtype=np.float64)]))


def _evaluate(objective: Objective, points: Callable[[np.ndarray], np.ndarray], t: np.ndarray,
              batch_size: int, progress: bool = False, desc: str = "line") -> np.ndarray:
    """The objective at ``points(t)``, ``batch_size`` points per call (one call when they fit), a bar counting the
    points with ``progress``; NaN for failures."""
    from tqdm.auto import tqdm

    values = np.full(t.size, np.nan)
    for start in tqdm(range(0, t.size, batch_size), desc=desc, unit="batch", disable=not progress, leave=False):
        stop = min(start + batch_size, t.size)
        vals = np.asarray(objective(points(t[start:stop])), dtype=np.float64)
        if vals.shape != (stop - start,):
            raise RuntimeError(f"the objective returned shape {vals.shape} for {stop - start} points")
        values[start:stop] = np.where(np.isfinite(vals), vals, np.nan)
    return values


def interpolation_line(objective: Objective, theta_a: Any, theta_b: Any, *, n: int = 51,
                       extend: float | tuple[float, float] = (0.0, 0.0), batch_size: int = 1024, progress: bool = False,
                       names: tuple[str, str] = (r"checkpoint $\theta_a$", r"checkpoint $\theta_b$"),
                       metadata: dict[str, Any] | None = None) -> Line:
    """The objective on the straight line between two checkpoints, ``θ(t) = (1 − t) θa + t θb``.

    Args:
        objective: a batched :class:`~landscape_gym.objectives.base.Objective` of dimension ``d``.
        theta_a, theta_b: the checkpoints, shape (d,), distinct (``t = 0`` and ``t = 1``).
        n: points of ``linspace(−extend[0], 1 + extend[1], n)``, int >= 2; ``t = 0`` and ``t = 1`` are added
            where the grid misses them, so the line may hold up to ``n + 2`` points.
        extend: how far the line goes beyond the checkpoints, in units of ``θb − θa``: one number >= 0 for
            both sides or a pair ``(before θa, after θb)``.
        batch_size: points per objective call, int >= 1; a line of at most ``batch_size`` points is one call.
        progress: a bar counting the batches.
        names: the landmark names of the two checkpoints (figure legends).
        metadata: plain data stored with the line (merged over the objective's metadata).

    Returns:
        A :class:`Line` of kind ``"interpolation"``.

    Example:
        >>> import numpy as np
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> line = interpolation_line(IllConditionedQuadratic(dim=2, k=2), [-1.0, 0.0], [1.0, 0.0], n=5)
        >>> line.t.tolist(), line.values.tolist()
        ([0.0, 0.25, 0.5, 0.75, 1.0], [1.0, 0.25, 0.0, 0.25, 1.0])
    """
    objective = _check_objective(objective)
    a = _check_point(theta_a, "theta_a", objective.dim)
    b = _check_point(theta_b, "theta_b", objective.dim)
    if np.array_equal(a, b):
        raise ValueError("`theta_b` should differ from `theta_a` (the line between equal points is one point)")
    n = check_int(n, "n", low=2)
    e0, e1 = check_pair(extend, "extend", lambda v, name: check_number(v, name, low=0))
    batch_size = check_int(batch_size, "batch_size", low=1)
    if not (isinstance(names, tuple | list) and len(names) == 2):
        raise ValueError(f"`names` should be a pair of texts (the checkpoints' names). Received {names!r}")
    meta = {"objective": objective.metadata(), "extend": [e0, e1], **check_mapping(metadata, "metadata")}
    t = _with_points(np.linspace(-e0, 1.0 + e1, n), (0.0, 1.0))
    values = _evaluate(objective, lambda tt: (1.0 - tt)[:, None] * a + tt[:, None] * b, t, batch_size, progress,
                       "interpolation")
    return Line(t=t, values=values, origin=a, direction=b - a, end=b, sense=objective.sense,
                label=objective.label, kind="interpolation", t_label=INTERPOLATION_LABEL,
                landmarks=((0.0, str(names[0])), (1.0, str(names[1]))), metadata=meta)


def _line_coordinates(step_sizes: Any, extent: Any, n: int) -> np.ndarray:
    if step_sizes is not None and extent is not None:
        raise ValueError("pass `step_sizes` or `extent`, not both")
    if step_sizes is not None:
        t = check_array(step_sizes, "step_sizes", ndim=1)
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise ValueError(f"`step_sizes` should hold at least 2 strictly increasing numbers. Received {t.tolist()}")
        return t
    if extent is None:
        extent = 1.0
    if isinstance(extent, tuple | list):
        lo, hi = check_pair(extent, "extent", check_number)
    else:
        lo, hi = 0.0, check_number(extent, "extent", low=0, low_open=True)
    if not lo < hi:
        raise ValueError(f"`extent` should be a number > 0 or a pair (low, high) with low < high. Received {extent!r}")
    return _with_points(np.linspace(lo, hi, n), (0.0,))


def gradient_line(objective: Objective, x: Any, *, step_sizes: Any = None,
                  extent: float | tuple[float, float] | None = None, n: int = 51, direction: Any = None,
                  step: float | None = None, batch_size: int = 1024, progress: bool = False, name: str = r"start $x$",
                  metadata: dict[str, Any] | None = None) -> Line:
    """A line search from ``x`` along the normalized gradient: ascent for a reward, descent for a cost.

    The direction is ``±g / ‖g‖`` with ``g`` the gradient at ``x``
    (:func:`landscape_gym.analysis.curvature.gradient`), ``+`` for ``sense="max"`` and ``−`` for ``"min"``, so that
    ``t`` is the distance walked from ``x`` and the value improves at first for small ``t > 0``. A given
    ``direction`` is normalized the same way and used as it is (no gradient is computed).

    Args:
        objective: a batched :class:`~landscape_gym.objectives.base.Objective`.
        x: the start point, shape (d,).
        step_sizes: the distances ``t`` to evaluate, strictly increasing (e.g. ``np.geomspace``); or
        extent: a number ``e > 0`` for ``t`` in ``[0, e]``, or a pair ``(low, high)``; ``n`` points, ``t = 0``
            added when inside. Neither given: ``extent=1.0``.
        n: points for ``extent``, int >= 2.
        direction: a direction of shape (d,) to use instead of the gradient, not zero.
        step: the finite-difference step of the gradient (None: the gradient's default).
        batch_size: points per objective call, int >= 1. ``progress``: a bar counting the batches.
        name: the landmark name of ``x`` (``t = 0``).
        metadata: plain data stored with the line.

    Returns:
        A :class:`Line` of kind ``"gradient"`` (metadata ``gradient_norm``) or ``"direction"``.
    """
    objective = _check_objective(objective)
    x = _check_point(x, "x", objective.dim)
    n = check_int(n, "n", low=2)
    batch_size = check_int(batch_size, "batch_size", low=1)
    step = check_number(step, "step", low=0, low_open=True, optional=True)
    t = _line_coordinates(step_sizes, extent, n)
    meta = {"objective": objective.metadata(), **check_mapping(metadata, "metadata")}
    if direction is None:
        g = gradient(objective, x, step=step)  # autograd, or central differences in one batched call
        norm = float(np.linalg.norm(g))
        if not (math.isfinite(norm) and norm > 0):
            raise ValueError(f"the gradient at `x` is {'zero' if norm == 0 else 'not finite'}: no direction to "
                             "search along; pass `direction`")
        d = (g if objective.sense == "max" else -g) / norm
        kind, meta["gradient_norm"] = "gradient", norm
        way = "ascent" if objective.sense == "max" else "descent"
        t_label = rf"step $t$ along the normalized gradient ({way})"
    else:
        d = _check_point(direction, "direction", objective.dim)
        norm = float(np.linalg.norm(d))
        if not (math.isfinite(norm) and norm > 0):
            raise ValueError("`direction` should be a non-zero vector of finite length")
        d, kind, t_label = d / norm, "direction", "step $t$ along the direction"
    values = _evaluate(objective, lambda tt: x + tt[:, None] * d, t, batch_size, progress, "gradient line")
    return Line(t=t, values=values, origin=x, direction=d, sense=objective.sense, label=objective.label,
                kind=kind, t_label=t_label, landmarks=((0.0, str(name)),), metadata=meta)


@dataclass(frozen=True)
class Cliff:
    """A sudden large drop between two consecutive (finite) points of a :class:`Line`."""

    index: int
    """Index in ``line.t`` of the point after the drop."""
    t_before: float
    """``t`` of the last point before the drop (in walking order: see :func:`find_cliffs`' ``walk``)."""
    t_after: float
    """``t`` of the first point after it (the cliff lies between the two)."""
    value_before: float
    value_after: float
    drop: float
    """How much worse the value got, > 0 in the objective's units (a decrease of a reward, an increase of a cost)."""
    ratio: float
    """The worse value's share of the better one, measured from the baseline (<= ``drop_fraction``)."""
    range_share: float
    """``drop`` over the line's range of values (> ``range_fraction``)."""
    baseline: str
    """``"zero"`` or ``"worst"``: what ``ratio`` was measured from."""

    @property
    def t(self) -> float:
        """The cliff's position: midway between ``t_before`` and ``t_after``."""
        return 0.5 * (self.t_before + self.t_after)


def find_cliffs(line: Line, *, drop_fraction: float = 0.5, range_fraction: float = 0.25,
                baseline: str = "auto", walk: str = "outward") -> list[Cliff]:
    """The cliffs of a line: steps where the value drops to ``drop_fraction`` of the previous one or less AND the
    drop exceeds ``range_fraction`` of the line's range (max − min of its finite values).

    Consecutive finite points are compared walking away from ``t = 0`` on both sides (``walk="outward"``:
    from a line search's start, from the checkpoint ``θa``; for ``t >= 0`` the same as ``"forward"``) or toward
    increasing ``t`` (``"forward"``); NaN points are skipped, so a failed point hides no cliff. A drop is a
    change for the worse: a decrease of a reward (``sense="max"``), an increase of a cost (``"min"``). The
    ratio test needs a zero to measure from (``baseline``):

    - ``"zero"``: the raw values, which must all be >= 0 (as in the paper's rewards, or a cost whose ideal
      is 0): a reward falls to ``<= drop_fraction`` times its previous value; a cost grows to
      ``>= 1 / drop_fraction`` times it (the previous cost is ``<= drop_fraction`` times the new one);
    - ``"worst"``: heights above the worst value on the line (``v − min v`` for a reward, ``max v − v`` for a
      cost): the height falls to ``<= drop_fraction`` of the previous height. Shift-invariant, for values of any
      sign (returns are often negative). Next to the worst value every ratio is small, so there the range
      test alone decides: sample the line finely;
    - ``"auto"``: ``"zero"`` when every finite value is >= 0, else ``"worst"``.

    Args:
        line: the :class:`Line` to scan.
        drop_fraction: number in [0, 1] (0.5: the value at least halves).
        range_fraction: number in [0, 1) (0.25: the drop is more than a quarter of the line's range).
        baseline: one of :data:`BASELINES`.
        walk: one of :data:`WALKS`.

    Returns:
        The :class:`Cliff` objects in order of ``t`` (empty for a line with fewer than 2 finite values or none
        that differ).

    Example:
        >>> import numpy as np
        >>> line = Line(t=np.arange(5.0), values=np.array([10.0, 10, 2, 2, 1]), origin=np.zeros(1),
        ...             direction=np.ones(1), sense="max")
        >>> [(c.t_before, c.t_after, c.drop) for c in find_cliffs(line)]
        [(1.0, 2.0, 8.0)]
    """
    if not isinstance(line, Line):
        raise ValueError(f"`line` should be a Line. Received {type(line).__name__}")
    drop_fraction = check_number(drop_fraction, "drop_fraction", low=0, high=1)
    range_fraction = check_number(range_fraction, "range_fraction", low=0, high=1, high_open=True)
    baseline = check_choice(baseline, "baseline", BASELINES)
    walk = check_choice(walk, "walk", WALKS)
    idx = np.flatnonzero(np.isfinite(line.values))
    v = line.values[idx]
    if v.size < 2 or v.max() == v.min():
        return []
    if baseline == "auto":
        baseline = "zero" if np.all(v >= 0) else "worst"
    if baseline == "zero" and not np.all(v >= 0):
        raise ValueError(f"`baseline` 'zero' needs values >= 0 (ratios of raw values); this line's smallest value is "
                         f"{v.min():.6g}. Use baseline='worst' or 'auto'")
    good, t = (v if line.sense == "max" else -v), line.t[idx]  # good: higher is better
    back = (t[1:] <= 0) & (walk == "outward")  # pairs walked toward decreasing t
    first = np.where(back, np.arange(1, v.size), np.arange(v.size - 1))  # each pair in walking order
    then = np.where(back, np.arange(v.size - 1), np.arange(1, v.size))
    drops = good[first] - good[then]
    with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 only where nothing dropped
        if baseline == "zero":  # the smaller value over the larger one, both >= 0
            ratios = np.minimum(v[first], v[then]) / np.maximum(v[first], v[then])
        else:  # heights above the worst value
            height = good - good.min()
            ratios = height[then] / height[first]
    span = float(v.max() - v.min())
    hits = np.flatnonzero((drops > 0) & (ratios <= drop_fraction) & (drops > range_fraction * span))
    return [Cliff(index=int(idx[then[k]]), t_before=float(t[first[k]]), t_after=float(t[then[k]]),
                  value_before=float(v[first[k]]), value_after=float(v[then[k]]), drop=float(drops[k]),
                  ratio=float(ratios[k]), range_share=float(drops[k] / span), baseline=baseline) for k in hits]
