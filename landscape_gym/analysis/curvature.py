"""Curvature of any objective without forming its Hessian: gradients, Hessian-vector products, Lanczos eigenpairs.

:func:`gradient` and :func:`hvp` (``H(x) v`` for a batch of vectors): autograd for a
:class:`~landscape_gym.objectives.torch_objective.TorchObjective`, else central differences of values, every
perturbation of a batch in one objective call. :func:`top_eigenpairs`: Lanczos on :func:`hvp`, κ, and a check of every
eigenpair (an :class:`Eigenpairs`; a :class:`CurvatureWarning` says why where the spectrum is not resolved).
:func:`hessian_plane`: the plane of two eigenvectors (§10.5's suggestion), for black boxes too. Derivatives are of
the values as returned: a reward at a maximum has a negative (semi)definite Hessian.

**Steps** (``step=None``). With values rounded to a relative ε = 2.2e-16 and a length scale ``s = max(1, ||x||)``, a
central first difference has truncation error ∝ h² and rounding error ∝ ε/h, balanced at ``h = ε^(1/3)·s`` ≈ 6e-6·s;
a central second difference has truncation ∝ h² and rounding ∝ ε/h², balanced at ``h = ε^(1/4)·s`` ≈ 1.2e-4·s.

**Common random numbers.** The project's objectives fix their randomness in their attributes (episode ``i`` of every
point resets with seed ``seed + i``; stochastic policy evaluation draws the same action noise for every point of a
call), and all ± perturbations of a batch go to the objective in one call, so the differences compare the same
episodes. Each finite-difference call also evaluates ``x`` twice: if the copies differ, or ``x`` changes value
between calls, the objective draws fresh randomness and a :class:`CurvatureWarning` says so.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_choice, check_int, check_number, check_seed
from landscape_gym.grid.planes import EIGENVECTOR_PAIRS, Plane, eigenvector_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.torch_objective import TorchObjective

__all__ = ["HVP_METHODS", "SOLVERS", "WHICH", "CurvatureWarning", "Eigenpairs", "default_step", "gradient",
           "hessian_plane", "hvp", "top_eigenpairs"]

HVP_METHODS: tuple[str, ...] = ("auto", "fd", "autograd")
"""``"autograd"`` (TorchObjective only), ``"fd"`` (any objective) or ``"auto"`` (autograd where available)."""
WHICH: tuple[str, ...] = ("both", "largest", "smallest", "magnitude")
"""Which eigenvalues Lanczos targets: both ends, the largest, the smallest (algebraic), or the largest |λ|."""
_ARPACK_WHICH = {"both": "BE", "largest": "LA", "smallest": "SA", "magnitude": "LM"}
SOLVERS: tuple[str, ...] = ("auto", "lanczos", "dense")
"""ARPACK's Lanczos, the dense Hessian from d products in one batch, or ``"auto"`` (dense for d <= 40)."""
_EPS = float(np.finfo(np.float64).eps)
_NCV = 40  # the default Krylov dimension: 20 (scipy's) restarted often on the pendulum's clustered spectra


class CurvatureWarning(UserWarning):
    """Curvature estimates that cannot be trusted: unresolved eigenvalues, no convergence, non-repeatable values."""


def default_step(x: Any, order: int) -> float:
    """The default step at ``x``: ``ε^(1/3)·max(1, ||x||)`` for first differences (order 1), ``ε^(1/4)·…`` for second.

    >>> f"{default_step(np.zeros(3), 2):.2e}", f"{default_step(np.full(4, 5.0), 1):.2e}"
    ('1.22e-04', '6.06e-05')
    """
    root = {1: 3.0, 2: 4.0}[check_int(order, "order", low=1, high=2)]
    return _EPS ** (1.0 / root) * max(1.0, float(np.linalg.norm(check_array(x, "x", ndim=1))))


def _check(objective: Any, x: Any, method: str = "auto") -> tuple[Objective, np.ndarray, str]:
    """The objective, the point (default its ``center``) and the method ("auto" resolved), checked."""
    if not isinstance(objective, Objective):
        raise TypeError(f"`objective` should be a landscape_gym Objective (a batched (K, d) -> (K,) function). "
                        f"Received {type(objective).__name__}")
    point = objective.center if x is None else check_array(x, "x", ndim=1)
    if point.shape != (objective.dim,):
        raise ValueError(f"`x` should have shape ({objective.dim},) (the objective's dim). Received {point.shape}")
    method, torch = check_choice(method, "method", HVP_METHODS), isinstance(objective, TorchObjective)
    if method == "autograd" and not torch:
        raise ValueError(f"`method`='autograd' needs a TorchObjective; {type(objective).__name__} is a black box: "
                         "use method='fd' or 'auto'")
    return objective, np.array(point, dtype=np.float64), ("autograd" if torch else "fd") if method == "auto" else method


class _Counter:
    """Objective calls, evaluated points and the value at ``x`` across the finite-difference calls of one task."""

    def __init__(self) -> None:
        self.calls = self.evaluations = self.products = 0
        self.value_at_x: float | None = None  # the value at x in the first call
        self.warned = False  # warned once

    def evaluate(self, objective: Objective, x: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Values of ``points`` (one call, with ``x`` appended twice); warns where the objective is not repeatable."""
        values = objective(np.concatenate([points, x[None], x[None]]))
        self.calls += 1
        self.evaluations += len(points) + 2
        a, b = float(values[-2]), float(values[-1])
        first = self.value_at_x = a if self.value_at_x is None else self.value_at_x
        if not self.warned and not np.allclose([a, b], first, rtol=1e-12, atol=1e-300):
            self.warned = True
            warnings.warn(f"{objective.name}: the value at `x` is not repeatable ({a!r} and {b!r} in one call, "
                          f"{first!r} in the first): the objective draws fresh randomness per point or per call, so "
                          "its finite differences measure noise; fix its seeds (common random numbers)",
                          CurvatureWarning, stacklevel=3)
        bad = ~np.isfinite(values[:-2])
        if bad.any():
            raise ValueError(f"`objective` returned NaN or inf at {int(bad.sum())} of the {len(points)} "
                             "finite-difference points around `x`; choose a smaller `step` or another `x`")
        return values[:-2]


def _torch_derivatives(objective: TorchObjective, x: np.ndarray, vectors: np.ndarray | None) -> np.ndarray:
    """The gradient (``vectors=None``) or the products ``H v`` (rows of ``vectors``) by autograd, batched."""
    import torch

    from landscape_gym.common.threads import torch_threads

    m = 1 if vectors is None else vectors.shape[0]
    with torch_threads(1):  # see landscape_gym.common.threads.torch_threads
        X = torch.from_numpy(np.repeat(x[None], max(m, 1), axis=0)).requires_grad_(True)
        values = objective.torch_forward(X)  # rows are independent: row j's gradient is ∇f(x)
        zeros = np.zeros((m, x.size))
        if not values.requires_grad:  # a constant objective
            return zeros if vectors is not None else zeros[0]
        (g,) = torch.autograd.grad(values.sum(), X, create_graph=vectors is not None)
        if vectors is None or not g.requires_grad:  # the gradient, or the products of a linear objective
            return g[0].detach().numpy().astype(np.float64) if vectors is None else zeros
        (hv,) = torch.autograd.grad((g * torch.from_numpy(vectors)).sum(), X, allow_unused=True)
    return zeros if hv is None else hv.detach().numpy().astype(np.float64)


def gradient(objective: Objective, x: Any, *, step: float | None = None, method: str = "auto") -> np.ndarray:
    """∇f(x), shape (d,): autograd for a TorchObjective, else central differences.

    Central differences ``(f(x + h e_i) − f(x − h e_i)) / 2h`` evaluate all 2d points (and ``x`` twice, the
    repeatability check of the module docstring) in ONE objective call; the default step is
    :func:`default_step` ``(x, 1)``. ``method`` is one of :data:`HVP_METHODS`.

    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> f = IllConditionedQuadratic(dim=3, k=1, eps=0.5)
    >>> gradient(f, np.ones(3)).tolist(), np.round(gradient(f, np.ones(3), method="fd"), 6).tolist()
    ([2.0, 1.0, 1.0], [2.0, 1.0, 1.0])
    """
    objective, point, method = _check(objective, x, method)
    if method == "autograd":
        return _torch_derivatives(objective, point, None)  # type: ignore[arg-type]
    h = _step(point, step, 1)
    eye = np.eye(point.size) * h
    values = _Counter().evaluate(objective, point, np.concatenate([point + eye, point - eye]))
    return (values[: point.size] - values[point.size:]) / (2.0 * h)


def _fd_hvp(objective: Objective, x: np.ndarray, vectors: np.ndarray, h: float, counter: _Counter) -> np.ndarray:
    """``H v`` by the polarized second difference ``[q(u+e_i) − q(u−e_i)] / 4h²`` with ``q(w) = f(x+hw) + f(x−hw)``.

    ``u = v/||v||`` (the product is scaled back), ``e_i`` the unit vectors: 4d points per vector, exact for a
    quadratic up to rounding; ``f(x)`` cancels. All 4·d·m points go to the objective in one call.
    """
    m, d = vectors.shape
    norms = np.linalg.norm(vectors, axis=1)
    live = norms > 0
    out = np.zeros((m, d))
    if not live.any():
        return out
    u = vectors[live] / norms[live, None]
    plus, minus = u[:, None, :] + np.eye(d)[None], u[:, None, :] - np.eye(d)[None]  # (m', d, d): u ± e_i
    points = x + h * np.stack([plus, -plus, minus, -minus])  # (4, m', d, d)
    f = counter.evaluate(objective, x, points.reshape(-1, d)).reshape(4, -1, d)
    out[live] = (f[0] + f[1] - f[2] - f[3]) / (4.0 * h * h) * norms[live, None]
    return out


def _products(objective: Objective, point: np.ndarray, vecs: np.ndarray, method: str, h: float,
              counter: _Counter) -> np.ndarray:
    """``H v`` for the rows of ``vecs`` by ``method`` ("autograd" or "fd", already resolved), counted in ``counter``."""
    counter.products += len(vecs)
    if method == "autograd":
        counter.calls += 1
        counter.evaluations += len(vecs)
        return _torch_derivatives(objective, point, vecs)  # type: ignore[arg-type]
    return _fd_hvp(objective, point, vecs, h, counter)


def _step(point: np.ndarray, step: float | None, order: int) -> float:
    return default_step(point, order) if step is None else float(check_number(step, "step", low=0, low_open=True))


def hvp(objective: Objective, x: Any, vectors: Any, *, step: float | None = None, method: str = "auto") -> np.ndarray:
    """Hessian-vector products ``H(x) v`` of a batch of vectors: shape (m, d) for ``vectors`` (m, d), (d,) for (d,).

    ``method`` (one of :data:`HVP_METHODS`): ``"autograd"`` differentiates a TorchObjective's ``torch_forward`` twice
    (one forward pass of m copies of ``x``, one backward, one double backward); ``"fd"`` uses central second
    differences of values (``[q(u + e_i) − q(u − e_i)] / 4h²`` with ``q(w) = f(x + hw) + f(x − hw)``, ``u = v/||v||``:
    exact for a quadratic up to rounding), 4·d evaluations per vector, all m vectors (and ``x`` twice) in ONE
    objective call, so a stochastic objective's perturbations share its seeds. ``step`` (fd only): default
    :func:`default_step` ``(x, 2)``.

    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> f = IllConditionedQuadratic(dim=3, k=1, eps=0.01)
    >>> hvp(f, np.ones(3), np.eye(3)[:2]).round(6).tolist()
    [[2.0, 0.0, 0.0], [0.0, 0.02, 0.0]]
    >>> hvp(f, np.ones(3), [1.0, 1.0, 1.0], method="fd").round(6).tolist()
    [2.0, 0.02, 0.02]
    """
    objective, point, method = _check(objective, x, method)
    vecs = check_array(vectors, "vectors")
    if vecs.shape[-1:] != (objective.dim,) or vecs.ndim > 2:
        raise ValueError(f"`vectors` should have shape (m, {objective.dim}) or ({objective.dim},). "
                         f"Received {vecs.shape}")
    out = _products(objective, point, np.atleast_2d(vecs), method, _step(point, step, 2), _Counter())
    return out[0] if vecs.ndim == 1 else out


@dataclass(frozen=True)
class Eigenpairs:
    """Extreme eigenpairs of a Hessian found from Hessian-vector products, and how far they can be trusted.

    Besides the fields documented one by one: ``method`` (``"autograd"`` or ``"fd"``), ``solver`` (``"lanczos"``, or
    ``"dense"``: the Hessian from d products in one batch), ``step`` (the finite-difference step; None for autograd),
    ``which`` (one of :data:`WHICH`) and the counts ``n_calls`` (objective calls), ``n_evaluations`` (points) and
    ``n_products`` (Hessian-vector products), the check included.
    """

    eigenvalues: np.ndarray
    """The eigenvalues found, ascending, shape (n,): n = k, or fewer where Lanczos did not converge."""
    eigenvectors: np.ndarray
    """Unit eigenvectors as columns, shape (d, n), in the order of ``eigenvalues``."""
    kappa: float
    """max(|λ_lo|, |λ_hi|) / min(|λ_lo|, |λ_hi|) of the lowest and highest eigenvalues found."""
    kappa_kind: str
    """``"condition_number"`` (ends of one sign), ``"lower_bound"`` (opposite signs) or ``"unavailable"``."""
    resolved: np.ndarray
    """Per eigenpair, shape (n,): ``relative_errors`` within ``rtol``."""
    relative_errors: np.ndarray
    """Per eigenpair: ``min(r, r²/gap) / |λ|``, r = ``||H'v − λv||`` with ``H'`` the products at the check step."""
    noise: float
    """``min(r, r²/gap)`` of the smallest-|λ| eigenpair: the (absolute) error of its eigenvalue."""
    resolvable_kappa: float
    """``rtol · max|λ| / noise``: the largest κ whose smallest eigenvalue these products resolve to ``rtol``."""
    converged: bool
    """Lanczos met ``tol`` for all k eigenpairs (always true for the dense solver)."""
    reasons: tuple[str, ...]
    """Why the spectrum is not resolved (empty when it is): the text of the warning."""
    method: str
    solver: str
    step: float | None
    which: str
    n_calls: int
    n_evaluations: int
    n_products: int

    @property
    def resolvable(self) -> bool:
        """Converged, and every eigenpair resolved."""
        return self.converged and self.eigenvalues.size > 0 and bool(np.all(self.resolved))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (everything but the eigenvectors, with ``resolvable``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "eigenvectors"}
        out = {key: value.tolist() if isinstance(value, np.ndarray) else value for key, value in out.items()}
        return {**out, "reasons": list(self.reasons), "resolvable": self.resolvable}


def _select(lam: np.ndarray, k: int, which: str) -> np.ndarray:
    """Indices of the k eigenvalues ``which`` picks from an ascending spectrum (ARPACK's rules), ascending."""
    n = lam.size
    if which == "magnitude":
        return np.sort(np.argsort(np.abs(lam))[n - k:])
    low = {"largest": 0, "smallest": k, "both": k // 2}[which]  # both ends: an odd k takes one more from the top
    return np.concatenate([np.arange(low), np.arange(n - (k - low), n)])


def _solve(objective: Objective, point: np.ndarray, k: int, which: str, method: str, h: float,
           counter: _Counter, options: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, str]:
    """The k eigenpairs picked (ascending values, unit vectors (d, n)), all eigenvalues found, converged, solver.

    Lanczos asks for one more eigenpair beside each end it targets: their values give the gaps of the error bound.
    """
    d = point.size
    if options["solver"] == "dense" or (options["solver"] == "auto" and d <= _NCV):
        hmat = _products(objective, point, np.eye(d), method, h, counter)
        lam, vec = np.linalg.eigh(0.5 * (hmat + hmat.T))
        return lam[_select(lam, k, which)], vec[:, _select(lam, k, which)], lam, True, "dense"
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

    op = LinearOperator((d, d), dtype=np.float64,
                        matvec=lambda v: _products(objective, point, np.ravel(v)[None], method, h, counter)[0],
                        matmat=lambda V: _products(objective, point, np.asarray(V).T, method, h, counter).T)
    wanted = min(k + (2 if which == "both" else 1), d - 1)
    try:
        lam, vec = eigsh(op, k=wanted, which=_ARPACK_WHICH[which], tol=options["tol"], maxiter=options["maxiter"],
                         ncv=min(d, max(options["ncv"] or _NCV, 2 * wanted + 1)),
                         v0=np.random.default_rng(options["seed"]).standard_normal(d))
        order = np.argsort(lam)
        idx = order[_select(lam[order], min(k, wanted), which)]
        return lam[idx], vec[:, idx], lam, True, "lanczos"
    except ArpackNoConvergence as err:  # the eigenpairs that converged, none picked out
        lam, order = np.asarray(err.eigenvalues), np.argsort(err.eigenvalues)
        return lam[order], np.asarray(err.eigenvectors)[:, order], lam, False, "lanczos"


def _kappa(lam: np.ndarray, which: str, converged: bool) -> tuple[float, str]:
    if which != "both" or lam.size < 2 or not converged:
        return float("nan"), "unavailable"
    (small, large), definite = sorted((abs(lam[0]), abs(lam[-1]))), lam[0] > 0 or lam[-1] < 0
    return float("inf") if small == 0 else float(large / small), "condition_number" if definite else "lower_bound"


def _reasons(lam: np.ndarray, rel: np.ndarray, converged: bool, kappa: float, resolvable_kappa: float,
             method: str, h: float, options: dict[str, Any]) -> list[str]:
    reasons = [] if converged else [f"Lanczos (ARPACK) did not converge within maxiter={options['maxiter']}: only "
                                    f"{lam.size} eigenpairs met tol={options['tol']:g}; raise `maxiter` or `tol`"]
    check = f"at twice the finite-difference step (2h = {2 * h:.3g})" if method == "fd" else "(autograd)"
    reasons += [f"eigenvalue {value:.6g} is not resolved: its error bound from the residual of its eigenvector "
                f"{check} is {r:.3g}·|λ| (allowed rtol={options['rtol']:g})" for value, r in zip(lam, rel, strict=True)
                if not r <= options["rtol"]]
    if reasons and np.isfinite(kappa):
        where = "below the finite-difference noise" if method == "fd" else "beyond the Lanczos tolerance"
        reasons.append(f"κ ≈ {kappa:.4g} is not resolvable ({where}): these products resolve κ up to about "
                       f"{resolvable_kappa:.3g}")
    return reasons


def top_eigenpairs(objective: Objective, x: Any = None, k: int = 2, which: str = "both", *,
                   maxiter: int | None = None, tol: float = 1e-4, ncv: int | None = None, method: str = "auto",
                   step: float | None = None, rtol: float = 0.01, seed: int = 0, solver: str = "auto") -> Eigenpairs:
    """The ``k`` extreme eigenpairs of the Hessian of ``objective`` at ``x`` (default its ``center``), from :func:`hvp`.

    Lanczos: ``scipy.sparse.linalg.eigsh`` (ARPACK) on a ``LinearOperator`` whose ``matvec``/``matmat`` are one
    (batched) :func:`hvp`; ``which`` (one of :data:`WHICH`) maps to ARPACK's ``"BE"``, ``"LA"``, ``"SA"``, ``"LM"``,
    ``tol`` is its relative residual tolerance, ``maxiter`` its restarts, ``ncv`` its Krylov dimension (default 40),
    ``seed`` its start vector. ``solver`` (:data:`SOLVERS`): ``"auto"`` forms the Hessian from d products in one batch
    and decomposes it densely for d <= 40 (Lanczos would need about d sequential products anyway).

    Check: one more batched product of the eigenvectors (fd: at twice the step) gives each residual
    ``r = ||H'v − λv||``, and with the gap to the nearest other eigenvalue found (Lanczos finds one more beside each
    end) the error bound ``min(r, r²/gap)``; an eigenpair is resolved when that is at most ``rtol·|λ|``. Rounding
    error (∝ 1/h², so the two steps disagree by about its size), truncation error (∝ h²), non-smooth values and an
    unconverged Lanczos all show there; a :class:`CurvatureWarning` names every unresolved eigenpair. κ
    (``which="both"``): ``λ_hi/λ_lo`` for a positive definite Hessian (a cost at a minimum), ``λ_lo/λ_hi`` for a
    negative definite one; for an indefinite one the smallest |λ| lies inside the spectrum and
    ``max(|λ_lo|, |λ_hi|) / min(|λ_lo|, |λ_hi|)`` is a lower bound (``kappa_kind``).

    Cost: one objective call per Lanczos product (ARPACK asks for one vector at a time), for k = 2 about 40 products
    on the pendulum and the §10 quadratics (d = 50..400), more on clustered spectra or a tighter ``tol``; ``"fd"``
    evaluates 4d + 2 points per call, about ``(4d + 2)·n_products / k`` per eigenpair, ``"autograd"`` one forward
    and two backward passes of one point. The dense solver makes one call (4d² + 2 points, or d autograd copies),
    the check one (4dk + 2 points); ``n_calls``, ``n_evaluations`` and ``n_products`` count them.

    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> r = top_eigenpairs(IllConditionedQuadratic(dim=50, k=5, eps=1e-3), np.ones(50), method="fd")
    >>> r.eigenvalues.round(6).tolist(), round(r.kappa), r.kappa_kind, r.resolvable, r.solver, r.n_calls
    ([0.002, 2.0], 1000, 'condition_number', True, 'lanczos', 42)
    """
    objective, point, method = _check(objective, x, method)
    which = check_choice(which, "which", WHICH)
    k = check_int(k, "k", low=2 if which == "both" else 1, high=objective.dim)  # Lanczos: eigsh refuses k >= d
    options: dict[str, Any] = {"maxiter": check_int(maxiter, "maxiter", low=1, optional=True),
                               "tol": check_number(tol, "tol", low=0),
                               "ncv": check_int(ncv, "ncv", low=k + 1, optional=True),
                               "rtol": check_number(rtol, "rtol", low=0, low_open=True), "seed": check_seed(seed),
                               "solver": check_choice(solver, "solver", SOLVERS)}
    h = _step(point, step, 2) if method == "fd" else 0.0
    counter = _Counter()
    lam, vec, found, converged, solver = _solve(objective, point, k, which, method, h, counter, options)
    check = _products(objective, point, vec.T, method, 2.0 * h, counter) if lam.size else vec.T
    residual = np.linalg.norm(check - lam[:, None] * vec.T, axis=1)
    gaps = np.sort(np.abs(found[:, None] - lam[None, :]), axis=0)[1] if found.size > 1 else np.full(lam.size, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):  # gap: to the nearest other eigenvalue; isolated: r²/gap
        bound = np.fmin(residual, residual**2 / gaps)
        rel = np.where(lam != 0, bound / np.abs(lam), np.inf)
    flat = int(np.argmin(np.abs(lam))) if lam.size else None  # where noise shows first: the smallest |λ|
    noise, top = (float(bound[flat]), float(np.abs(lam).max())) if flat is not None else (np.nan, np.nan)
    resolvable_kappa = float("inf") if noise == 0 else options["rtol"] * top / noise
    kappa, kind = _kappa(lam, which, converged)
    reasons = _reasons(lam, rel, converged, kappa, resolvable_kappa, method, h, options)
    if reasons:
        warnings.warn(f"top_eigenpairs on {objective.name}: " + "; ".join(reasons), CurvatureWarning, stacklevel=2)
    return Eigenpairs(eigenvalues=lam, eigenvectors=vec, kappa=kappa, kappa_kind=kind, resolved=rel <= options["rtol"],
                      relative_errors=rel, noise=noise, resolvable_kappa=resolvable_kappa, converged=converged,
                      reasons=tuple(reasons), method=method, solver=solver, step=h if method == "fd" else None,
                      which=which, n_calls=counter.calls, n_evaluations=counter.evaluations,
                      n_products=counter.products)


def hessian_plane(objective: Objective, x: Any = None, *, pair: str = "extremes", **options: Any) -> Plane:
    """The plane through ``x`` along two Hessian eigenvectors found by :func:`top_eigenpairs`, for any objective.

    ``pair`` (``EIGENVECTOR_PAIRS``): ``"extremes"`` (``u`` along the larger-|λ| end of the spectrum, ``v`` along
    the other: for a definite Hessian the highest- and lowest-curvature directions of §10.5, along which a slice shows
    the full κ) or ``"top"`` (the two largest |λ|). ``options``: :func:`top_eigenpairs`' keyword arguments but ``k`` and
    ``which``. ``info`` holds ``eigenvalue_u``, ``eigenvalue_v`` and ``eigenpairs`` (:meth:`Eigenpairs.to_dict`).

    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> p = hessian_plane(IllConditionedQuadratic(dim=30, k=1, eps=0.01), method="fd")
    >>> round(float(abs(p.u[0])), 6), round(p.info["eigenvalue_v"], 6), p.kind, p.info["eigenpairs"]["solver"]
    (1.0, 0.02, 'eigenvector', 'dense')
    """
    pair = check_choice(pair, "pair", EIGENVECTOR_PAIRS)
    for name in ("k", "which"):
        if name in options:
            raise ValueError(f"`{name}` is set by `pair` ({EIGENVECTOR_PAIRS}); do not pass it to hessian_plane")
    objective, point, _ = _check(objective, x)
    result = top_eigenpairs(objective, point, k=2, which="both" if pair == "extremes" else "magnitude", **options)
    if result.eigenvalues.size < 2:
        raise ValueError(f"Lanczos found {result.eigenvalues.size} of 2 eigenpairs (not converged); raise `maxiter`")
    plane = eigenvector_plane(point, eigenvalues=result.eigenvalues, eigenvectors=result.eigenvectors, pair=pair)
    return Plane(center=plane.center, u=plane.u, v=plane.v, normalization=plane.normalization, seed=None,
                 kind=plane.kind, info={**plane.info, "eigenpairs": result.to_dict()})
