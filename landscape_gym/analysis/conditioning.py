"""How ill-conditioned an objective is around a point: its Hessian, condition numbers κ and κ_2D.

Holds:

- :func:`hessian`: the full Hessian of a :class:`~landscape_gym.objectives.torch_objective.TorchObjective` at a
  point, by torch autograd (float64).
- :func:`eigenvalues` and :func:`condition_number`: κ = max|λ| / min|λ| (∞ for a singular Hessian).
  Absolute values make κ the same for a cost and for its negation (a reward at its maximum).
- :func:`restrict_to_plane` and :func:`kappa_2d`: the Hessian of the objective restricted to a plane,
  ``Bᵀ H B`` with ``B = [u v]``, and its condition number κ_2D. For an orthonormal ``B`` the eigenvalues
  of ``Bᵀ H B`` interlace those of ``H`` (Cauchy), hence κ_2D ≤ κ for a definite ``H`` (§10.1).
- :func:`fit_quadratic` and :func:`kappa_2d_from_slice`: the same κ_2D estimated from the values of a
  slice alone, by least squares on a quadratic around the center, for objectives with no gradient.

Everything takes plain arrays or a :class:`~landscape_gym.grid.landscape.Landscape`; nothing here
evaluates an objective except :func:`hessian`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_number
from landscape_gym.grid.landscape import Landscape, check_landscape
from landscape_gym.grid.planes import Plane, check_directions
from landscape_gym.objectives.torch_objective import TorchObjective

__all__ = [
    "condition_number",
    "eigenvalues",
    "fit_quadratic",
    "hessian",
    "kappa_2d",
    "kappa_2d_from_slice",
    "restrict_to_plane",
]


def hessian(objective: TorchObjective, x: Any | None = None) -> np.ndarray:
    """The (d, d) Hessian of ``objective`` at ``x`` (default: its ``center``), by autograd.

    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> hessian(IllConditionedQuadratic(dim=3, k=1, eps=0.5)).diagonal()
    array([2., 1., 1.])
    """
    if not isinstance(objective, TorchObjective):
        raise TypeError(
            f"`objective` should be a TorchObjective (differentiable). Received {type(objective).__name__}; "
            "for black-box objectives use kappa_2d_from_slice on an evaluated landscape"
        )
    import torch

    point = objective.center if x is None else check_array(x, "x", finite=False, non_empty=False)
    if point.shape != (objective.dim,) or not np.all(np.isfinite(point)):
        raise ValueError(f"`x` should be a finite vector of shape ({objective.dim},). Received shape {point.shape}")

    def scalar(p: torch.Tensor) -> torch.Tensor:
        return objective.torch_forward(p.unsqueeze(0))[0]

    from landscape_gym.common.threads import torch_threads

    with torch_threads(1):  # see landscape_gym.common.threads.torch_threads
        h = torch.autograd.functional.hessian(scalar, torch.from_numpy(point.copy()), vectorize=True)
    h = h.detach().numpy().astype(np.float64)
    return 0.5 * (h + h.T)


def _check_square(h: Any) -> np.ndarray:
    m = check_array(h, "hessian", ndim=2)
    if m.shape[0] != m.shape[1]:
        raise ValueError(f"`hessian` should be a square matrix. Received shape {m.shape}")
    return 0.5 * (m + m.T)


def eigenvalues(h: Any) -> np.ndarray:
    """Eigenvalues of a symmetric matrix in ascending order."""
    return np.linalg.eigvalsh(_check_square(h))


def condition_number(h: Any) -> float:
    """κ = max|λ| / min|λ| of a symmetric matrix; ``inf`` when it is singular.

    >>> condition_number(np.diag([2.0, 0.02]))
    100.0
    """
    lam = np.abs(eigenvalues(h))
    lo, hi = float(lam.min()), float(lam.max())
    if hi == 0.0:
        return float("inf")
    return float("inf") if lo <= hi * 1e-15 else hi / lo


def restrict_to_plane(h: Any, plane: Plane | Any) -> np.ndarray:
    """The 2×2 Hessian of the objective along a plane: ``Bᵀ H B`` with ``B = [u v]``."""
    m = _check_square(h)
    if isinstance(plane, Plane):
        basis = plane.basis
    else:
        try:
            basis = check_array(plane, "plane", ndim=2)
        except ValueError:
            raise ValueError(f"`plane` should be a landscape_gym Plane or a ({m.shape[0]}, 2) matrix [u v] of "
                             f"finite numbers. Received {plane!r}") from None
    if basis.shape != (m.shape[0], 2):
        raise ValueError(f"`plane` basis should have shape ({m.shape[0]}, 2). Received {basis.shape}")
    if not isinstance(plane, Plane):  # a Plane checked its directions when it was made
        check_directions(basis[:, 0], basis[:, 1], names=("plane[:, 0]", "plane[:, 1]"))
    return basis.T @ m @ basis


def kappa_2d(h: Any, plane: Plane | Any) -> float:
    """κ_2D: the condition number of the Hessian restricted to ``plane`` (§10.1)."""
    return condition_number(restrict_to_plane(h, plane))


def fit_quadratic(landscape: Landscape, radius: float | None = None) -> dict[str, Any]:
    """Least-squares fit ``f ≈ c + gᵀp + ½ pᵀ A p`` to the finite slice values within ``radius`` of the center.

    ``radius`` is in plane coordinates (default: a quarter of the smaller extent, at least two grid
    cells). Returns ``{"hessian": A (2, 2), "gradient": g, "value": c, "r2": fit quality, "n": points}``.
    """
    landscape = check_landscape(landscape)
    radius = check_number(radius, "radius", low=0, low_open=True, optional=True)
    a, b = np.meshgrid(landscape.alpha, landscape.beta, indexing="ij")
    if radius is None:
        step = min(np.diff(landscape.alpha).min(), np.diff(landscape.beta).min())
        radius = max(0.25 * min(abs(landscape.alpha).max(), abs(landscape.beta).max()), 2.01 * step)
    mask = (a**2 + b**2 <= radius**2) & np.isfinite(landscape.values)
    if mask.sum() < 6:
        raise ValueError(f"a quadratic fit needs >= 6 finite points within radius {radius}; found {int(mask.sum())}")
    pa, pb, f = a[mask], b[mask], landscape.values[mask]
    design = np.stack([np.ones_like(pa), pa, pb, 0.5 * pa**2, pa * pb, 0.5 * pb**2], axis=1)
    coef, *_ = np.linalg.lstsq(design, f, rcond=None)
    resid = f - design @ coef
    total = float(np.sum((f - f.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / total if total > 0 else 1.0
    hess = np.array([[coef[3], coef[4]], [coef[4], coef[5]]])
    return {"hessian": hess, "gradient": coef[1:3].copy(), "value": float(coef[0]), "r2": r2,
            "n": int(mask.sum()), "radius": float(radius)}


def kappa_2d_from_slice(landscape: Landscape, radius: float | None = None) -> float:
    """κ_2D estimated from a slice's values by :func:`fit_quadratic` (no gradients needed)."""
    return condition_number(fit_quadratic(landscape, radius)["hessian"])
