"""Landscape health: a few numbers per slice that say how hard the optimization around the current point is.

The paper reads difficulty off its pictures: a narrow valley (ill-conditioning, §4.1), many basins (local optima,
§4.3), cliffs (§4.2's falls at early termination), noise. These functions put a number on each, so that they can be
logged at every slice of a training run and followed over time (docs/analysis.md says what each means for training).

Holds:

- :data:`HEALTH_DESCRIPTIONS`: every health number's name and its one-line meaning (the TensorBoard descriptions).
- :func:`roughness`: the total variation of a slice along its grid lines over its range.
- :func:`grid_health`: the numbers read off a slice's grid alone (no evaluation): κ_2D, the local optima left after
  a blur, the roughness.
- :data:`PROBES`, :func:`probe_health`: the numbers that evaluate the objective again around the slice's center:
  the cliffs along the gradient line (:func:`~landscape_gym.analysis.lines.gradient_line`,
  :func:`~landscape_gym.analysis.lines.find_cliffs`) and the top curvature (:func:`top_curvature`: a few Lanczos steps
  on :func:`~landscape_gym.analysis.curvature.hvp`). They cost objective calls (see :func:`probe_health`), so they
  are opt-in.
- :func:`hessian_summary`, :func:`hessian_health`: what a Hessian plane was found with (eigenvalues, κ, how), as
  plain data and as scalars.
- :func:`landscape_health`: the grid's and the probes' numbers, as one dict of plain floats.

Example:
    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> from landscape_gym.grid.planes import Plane
    >>> from landscape_gym.grid.landscape import evaluate
    >>> f = IllConditionedQuadratic(dim=2, k=1, eps=0.01)
    >>> plane = Plane(center=np.zeros(2), u=np.array([1.0, 0.0]), v=np.array([0.0, 1.0]), kind="custom")
    >>> health = grid_health(evaluate(f, plane, resolution=9))
    >>> round(health["kappa_2d"]), health["local_optima_blurred"], round(health["roughness"], 6)
    (100, 1.0, 2.0)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from landscape_gym.analysis import count_local_optima, kappa_2d_from_slice
from landscape_gym.analysis.curvature import hvp
from landscape_gym.analysis.lines import find_cliffs, gradient_line
from landscape_gym.common.validation import check_choice, check_int, check_number
from landscape_gym.grid.landscape import Landscape, check_landscape
from landscape_gym.objectives.base import Objective

__all__ = ["GRID_HEALTH", "HEALTH_DESCRIPTIONS", "PROBES", "PROBE_HEALTH", "check_probes", "grid_health",
           "hessian_health", "hessian_summary", "landscape_health", "probe_health", "roughness", "top_curvature"]

GRID_HEALTH: tuple[str, ...] = ("kappa_2d", "local_optima_blurred", "roughness")
"""The numbers :func:`grid_health` reads off a slice's grid."""
PROBES: tuple[str, ...] = ("gradient_line", "curvature")
"""The probes of :func:`probe_health`: the cliffs along the gradient line, the top curvature by Lanczos."""
PROBE_HEALTH: dict[str, tuple[str, ...]] = {
    "gradient_line": ("gradient_cliffs", "gradient_norm"),
    "curvature": ("top_curvature", "top_curvature_residual"),
}
"""The numbers each probe gives."""

HEALTH_DESCRIPTIONS: dict[str, str] = {
    "kappa_2d": ("κ_2D: condition number of a quadratic fitted to the slice around its center (largest over smallest "
                 "curvature; large: a narrow valley that slows gradient steps, §4.1; NaN if the fit fails)."),
    "local_optima_blurred": ("Local optima on the slice after a Gaussian blur of one grid cell: basins that outlast "
                             "grid noise (1: one basin; more: a rugged landscape where a local method can get stuck)."),
    "roughness": ("Total variation of the slice along its grid lines over its range: 1 for a tilted plane, up to 2 "
                  "for one basin inside the slice (2 when centred), much more for ripples, noise or cliffs."),
    "gradient_cliffs": ("Cliffs along the gradient line from the center (drops to ≤ 50 % that exceed 25 % of the "
                        "line's range): a step of that length may fall off (e.g. into early termination)."),
    "gradient_norm": "Length of the (finite-difference) gradient at the center.",
    "top_curvature": ("Largest-magnitude Hessian eigenvalue at the center from a few Lanczos products: the curvature "
                      "that limits a stable step size (about 2 / |λ| for gradient descent)."),
    "top_curvature_residual": ("Residual of top_curvature's Ritz vector over |top_curvature|: some Hessian "
                               "eigenvalue lies that close to it; near 0 the estimate has converged to an eigenvalue "
                               "(|θ| never exceeds the largest |λ|, so a few steps can only underestimate it)."),
}
"""One line per health number (what TensorBoard shows beside its chart)."""


def roughness(landscape: Landscape) -> float:
    """Total variation of the slice along its rows plus along its columns, each averaged over its lines and divided
    by the slice's range (max − min of its finite values).

    Any plane has roughness 1 (each line's variation adds up to the range across the two axes); a single basin
    whose minimum lies inside the slice has between 1 and 2 (every line goes down and up again; 2 when the minimum
    is at the center of a symmetric bowl, less the nearer it lies to an edge); ripples, noise and cliffs add their
    full height every time a line crosses them. Pairs of neighbours with a NaN are left out, and each axis is
    averaged over its lines that have a pair left (a slice cut by a time budget to its center row is measured along
    that row); 0 for a flat slice or one with fewer than two finite values.

    Example:
        >>> from landscape_gym.grid.planes import Plane
        >>> plane = Plane(center=np.zeros(2), u=np.array([1.0, 0.0]), v=np.array([0.0, 1.0]), kind="custom")
        >>> a = np.linspace(-1, 1, 9)
        >>> tilted = Landscape(alpha=a, beta=a, values=a[:, None] + 2 * a[None, :], plane=plane)
        >>> ripples = Landscape(alpha=a, beta=a, values=np.cos(2 * np.pi * a)[:, None] + 0 * a, plane=plane)
        >>> float(roughness(tilted)), float(roughness(ripples))
        (1.0, 4.0)
    """
    v = check_landscape(landscape).values
    finite = v[np.isfinite(v)]
    span = float(finite.max() - finite.min()) if finite.size > 1 else 0.0
    if not span > 0:
        return 0.0
    total = 0.0
    for axis in (0, 1):
        steps = np.abs(np.diff(v, axis=axis))  # NaN where either neighbour is NaN
        lines = int(np.isfinite(steps).any(axis=axis).sum())  # lines with at least one finite pair
        total += float(np.nansum(steps)) / lines if lines else 0.0
    return total / span


def grid_health(landscape: Landscape, *, blur_sigma: float = 1.0) -> dict[str, float]:
    """:data:`GRID_HEALTH` of a slice, from its values alone: κ_2D (:func:`~landscape_gym.analysis.kappa_2d_from_slice`,
    NaN where the fit fails), the local optima after a blur of ``blur_sigma`` grid cells and :func:`roughness`."""
    landscape = check_landscape(landscape)
    blur_sigma = check_number(blur_sigma, "blur_sigma", low=0, low_open=True)
    finite = np.isfinite(landscape.values)
    try:
        kappa = float(kappa_2d_from_slice(landscape))
    except (ValueError, np.linalg.LinAlgError):
        kappa = math.nan
    optima = float(count_local_optima(landscape, blur_sigma)) if finite.any() else math.nan
    return {"kappa_2d": kappa, "local_optima_blurred": optima, "roughness": float(roughness(landscape))}


def check_probes(probes: Any, name: str = "probes") -> tuple[str, ...]:
    """``probes`` as a tuple of :data:`PROBES`: a name, a sequence of names, True (all) or None/False/() (none);
    ``ValueError`` naming ``name`` otherwise.

    >>> check_probes("curvature"), check_probes(True), check_probes(None)
    (('curvature',), ('gradient_line', 'curvature'), ())
    """
    if isinstance(probes, str):
        probes = (probes,)
    if probes is None or probes is False:
        return ()
    if probes is True:
        return PROBES
    if not isinstance(probes, list | tuple | set | frozenset):
        raise ValueError(f"`{name}` should be a probe name, a sequence of them ({list(PROBES)}), True (all) or "
                         f"None/() (none). Received {probes!r}")
    return tuple(dict.fromkeys(check_choice(p, name, PROBES) for p in probes))


def probe_health(objective: Objective, x: Any = None, *, probes: Any = PROBES, line_extent: float = 1.0,
                 line_points: int = 21, drop_fraction: float = 0.5, range_fraction: float = 0.25,
                 lanczos_vectors: int = 6, method: str = "auto", step: float | None = None,
                 seed: int = 0) -> dict[str, float]:
    """The health numbers of :data:`PROBE_HEALTH` that evaluate ``objective`` around ``x`` (default its center).

    - ``"gradient_line"``: ``line_points`` points over ``[0, line_extent]`` along the normalized gradient (ascent of a
      reward, descent of a cost), the cliffs on it (:func:`~landscape_gym.analysis.lines.find_cliffs` with
      ``drop_fraction`` and ``range_fraction``, the criteria of Sullivan et al. 2022) and the gradient's length. Cost:
      the gradient (``2d + 2`` points by central differences, one autograd pass for a TorchObjective) and
      ``line_points``.
    - ``"curvature"``: :func:`top_curvature` with ``n_products=lanczos_vectors``: the largest-|λ| Ritz value of a
      few Lanczos steps and its relative residual. Cost: ``lanczos_vectors`` Hessian-vector products, each
      ``4d + 2`` points by finite differences (for a policy of d parameters about ``24 d`` episodes with the
      default of 6) or one autograd pass.

    ``probes`` is a subset of :data:`PROBES` (True: both; a name; empty: none). ``method``/``step``: those of
    :func:`~landscape_gym.analysis.curvature.hvp`. Arguments are checked first (``ValueError`` naming them); a probe
    whose evaluation fails (a zero or non-finite gradient, non-finite values near ``x``) gives NaN.
    """
    probes = check_probes(probes)
    line_extent = check_number(line_extent, "line_extent", low=0, low_open=True)
    line_points = check_int(line_points, "line_points", low=2)
    lanczos_vectors = check_int(lanczos_vectors, "lanczos_vectors", low=3)
    criteria: dict[str, Any] = {"drop_fraction": check_number(drop_fraction, "drop_fraction", low=0, high=1),
                                "range_fraction": check_number(range_fraction, "range_fraction", low=0, high=1,
                                                               high_open=True)}
    step = check_number(step, "step", low=0, low_open=True, optional=True)
    x = objective.center if x is None else x
    out: dict[str, float] = {}
    if "gradient_line" in probes:
        try:
            line = gradient_line(objective, x, extent=line_extent, n=line_points, step=step)
            cliffs = find_cliffs(line, **criteria)
            out.update(gradient_cliffs=float(len(cliffs)), gradient_norm=float(line.metadata["gradient_norm"]))
        except (ValueError, np.linalg.LinAlgError):  # a zero or non-finite gradient: no line to walk
            out.update(gradient_cliffs=math.nan, gradient_norm=math.nan)
    if "curvature" in probes:
        try:
            value, residual = top_curvature(objective, x, n_products=lanczos_vectors, method=method, step=step,
                                            seed=seed)
        except (ValueError, np.linalg.LinAlgError):  # non-finite values near x: no curvature to measure
            value, residual = math.nan, math.nan
        out.update(top_curvature=value, top_curvature_residual=residual)
    return out


def top_curvature(objective: Objective, x: Any = None, *, n_products: int = 6, method: str = "auto",
                  step: float | None = None, seed: int = 0) -> tuple[float, float]:
    """The largest-magnitude Hessian eigenvalue at ``x`` estimated by ``n_products`` Lanczos steps, and its residual.

    Plain Lanczos with full reorthogonalization, one :func:`~landscape_gym.analysis.curvature.hvp` per step from a
    seeded random start: the Ritz value θ of largest |θ| of the m × m tridiagonal matrix, and ``β_m |s_m| / |θ|``, the
    residual ``‖H y − θ y‖`` of its Ritz vector relative to θ (exact arithmetic). What the residual bounds: SOME
    eigenvalue lies within it of θ, not necessarily the largest one. Ritz values lie inside the spectrum, so |θ|
    never exceeds the largest |λ|: a few steps can only underestimate the top curvature. The extreme eigenvalues
    converge first, fastest when well separated from the rest; with a cluster just below the top, θ may settle on
    a lower eigenvalue with a small residual. A Hessian with fewer than m
    distinct eigenvalues exhausts the Krylov space early: with exact products the steps stop there (bound 0), with
    finite-difference ones the remaining steps see their rounding noise, which the bound then holds.
    Returns (NaN, NaN) for a zero Hessian along the start.

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> value, residual = top_curvature(IllConditionedQuadratic(dim=50, k=5, eps=1e-3), np.ones(50), method="fd")
        >>> round(value, 6), residual < 0.01
        (2.0, True)
    """
    m = check_int(n_products, "n_products", low=1)
    point = objective.center if x is None else np.asarray(x, dtype=np.float64)
    rng = np.random.default_rng(seed)
    q = rng.standard_normal(objective.dim)
    basis, alphas, betas = [q / np.linalg.norm(q)], [], []
    for _ in range(min(m, objective.dim)):
        w = hvp(objective, point, basis[-1], method=method, step=step)
        alphas.append(float(basis[-1] @ w))
        for b in basis:  # full reorthogonalization: m is small
            w = w - (b @ w) * b
        betas.append(float(np.linalg.norm(w)))
        if betas[-1] <= 1e-12 * max(1.0, max(abs(a) for a in alphas)):  # the Krylov space is exhausted
            betas[-1] = 0.0
            break
        basis.append(w / betas[-1])
    k = len(alphas)
    tri = np.diag(alphas) + np.diag(betas[:k - 1], 1) + np.diag(betas[:k - 1], -1)
    theta, s = np.linalg.eigh(tri)
    i = int(np.argmax(np.abs(theta)))
    if not abs(theta[i]) > 0:
        return math.nan, math.nan
    return float(theta[i]), float(betas[k - 1] * abs(s[k - 1, i]) / abs(theta[i]))


def hessian_summary(plane: Any) -> dict[str, Any]:
    """What a Hessian plane (:func:`landscape_gym.analysis.curvature.hessian_plane`) was found with, as plain data: the
    eigenvalues along its u and v and, from its eigenpairs, ``kappa``, ``kappa_kind``, ``resolvable``, ``method``,
    ``solver``, ``step`` and ``n_evaluations`` (NaN or None where the plane's ``info`` lacks them)."""
    info = getattr(plane, "info", None) or {}
    pairs = info.get("eigenpairs") or {}
    keep = ("kappa_kind", "resolvable", "method", "solver", "step", "n_evaluations")
    return {"eigenvalue_u": float(info.get("eigenvalue_u", math.nan)),
            "eigenvalue_v": float(info.get("eigenvalue_v", math.nan)),
            "kappa": float(pairs.get("kappa", math.nan)), **{k: pairs.get(k) for k in keep}}


def hessian_health(plane: Any) -> dict[str, float]:
    """The curvature numbers of a Hessian plane as scalars: ``hessian_eigenvalue_u``, ``hessian_eigenvalue_v`` and
    ``hessian_kappa`` (:func:`hessian_summary`'s eigenvalues and κ)."""
    summary = hessian_summary(plane)
    return {f"hessian_{name}": summary[name] for name in ("eigenvalue_u", "eigenvalue_v", "kappa")}


def landscape_health(landscape: Landscape, objective: Objective | None = None, *, probes: Any = (),
                     blur_sigma: float = 1.0, **options: Any) -> dict[str, float]:
    """:func:`grid_health` of ``landscape`` and, with ``objective`` and ``probes``, :func:`probe_health` at the slice's
    center (``landscape.plane.center``; ``options`` go to :func:`probe_health`)."""
    out = grid_health(landscape, blur_sigma=blur_sigma)
    probes = check_probes(probes)
    if probes:
        if objective is None:
            raise ValueError(f"`probes` {list(probes)} evaluate the objective: give `objective`")
        out.update(probe_health(objective, landscape.plane.center, probes=probes, **options))
    return out
