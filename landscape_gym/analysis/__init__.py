"""Numbers about a landscape: how ill-conditioned it is, where its optima are, how hard it is to optimize.

- :mod:`~landscape_gym.analysis.conditioning`: :func:`hessian`, :func:`condition_number` (κ), :func:`kappa_2d`
  (κ_2D of a plane) and :func:`kappa_2d_from_slice` (from a slice's values alone).
- :mod:`~landscape_gym.analysis.optima`: the one rule for local optima: :func:`local_optima`,
  :func:`count_local_optima`, :func:`refined_optima` (confirmed with the objective) and :func:`other_optima`.
- :mod:`~landscape_gym.analysis.curvature`: gradients, Hessian-vector products and Lanczos eigenpairs of any
  objective, without forming its Hessian.
- :mod:`~landscape_gym.analysis.health`: a slice's health numbers (κ_2D, optima after blur, roughness, cliffs).
- :mod:`~landscape_gym.analysis.lines`: 1D lines (checkpoint interpolation, gradient line search) and cliffs.
- :mod:`~landscape_gym.analysis.optimizer_path`: an optimizer's snapshots projected on a (PCA) plane.

Everything takes plain arrays, objectives or :class:`~landscape_gym.grid.Landscape` objects and returns plain data.
"""

from landscape_gym.analysis.conditioning import (
    condition_number,
    eigenvalues,
    fit_quadratic,
    hessian,
    kappa_2d,
    kappa_2d_from_slice,
    restrict_to_plane,
)
from landscape_gym.analysis.optima import count_local_optima, local_optima, other_optima, refined_optima

__all__ = [
    "condition_number",
    "count_local_optima",
    "eigenvalues",
    "fit_quadratic",
    "hessian",
    "kappa_2d",
    "kappa_2d_from_slice",
    "local_optima",
    "other_optima",
    "refined_optima",
    "restrict_to_plane",
]
