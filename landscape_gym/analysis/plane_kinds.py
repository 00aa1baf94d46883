"""The one place a plane kind becomes a :class:`~landscape_gym.grid.planes.Plane`: :func:`make_plane`.

Every caller that chooses a plane by name (the loop logger and the SB3 callback, the CMA-ES hook, the command's
slices, a path's slice) goes through :func:`make_plane`, so a kind means the same plane everywhere:

- ``"random"``: seeded random directions (:func:`~landscape_gym.grid.planes.random_plane`); filter and layer
  normalization scale them by the objective's tensor ``shapes`` (Li et al. 2018), read from the objective when
  not given.
- ``"hessian"``: the two eigenvectors of the Hessian at the center that ``hessian_options["pair"]`` names
  (default the extremes of the spectrum, along which a slice shows the full condition number; §10.5), by
  :func:`~landscape_gym.analysis.curvature.hessian_plane` (autograd for a torch objective, else finite differences).
- ``"covariance"``: the two principal axes of a search distribution (CMA-ES's covariance), orthonormalized.
- ``"pca"``: the two principal components of an optimizer's path (Li et al.'s trajectory plot).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_choice
from landscape_gym.grid.planes import Plane, normalization_shapes, pca_plane, plane_from_directions, random_plane

__all__ = ["PLANE_KINDS", "make_plane"]

PLANE_KINDS: tuple[str, ...] = ("random", "hessian", "covariance", "pca")
"""The kinds of :func:`make_plane`."""
def _needs(value: Any, name: str, kind: str) -> Any:
    if value is None:
        raise ValueError(f"`{name}` is needed for a {kind!r} plane. Received None")
    return value


def make_plane(kind: str, center: Any, *, objective: Any = None, seed: int = 0, normalization: str = "unit",
               shapes: Sequence[Sequence[int]] | None = None, bias: str = "zero",
               hessian_options: Mapping[str, Any] | None = None, axes: Any = None, path: Any = None,
               info: Mapping[str, Any] | None = None) -> Plane:
    """The plane of ``kind`` (one of :data:`PLANE_KINDS`) through ``center``.

    Args:
        kind: ``"random"``, ``"hessian"``, ``"covariance"`` or ``"pca"`` (the module docstring says what each is).
        center: the point the plane passes through, shape (d,).
        objective: the objective the plane is for: its ``shapes`` for a random plane with filter or layer
            normalization, its Hessian for ``"hessian"``.
        seed: the random directions' seed (``"random"``; a Hessian plane's Lanczos start vector takes
            ``hessian_options["seed"]``).
        normalization, shapes, bias: of the random directions (:func:`~landscape_gym.grid.planes.random_plane`;
            ``shapes`` default :func:`normalization_shapes` of ``objective``).
        hessian_options: keyword arguments of :func:`~landscape_gym.analysis.curvature.hessian_plane` (``pair``,
            ``method``, ``step``, ``tol``, ...).
        axes: the search distribution's principal axes, shape (d, 2) (``"covariance"``).
        path: the optimizer's snapshots, shape (n, d) with n >= 3 (``"pca"``).
        info: extra plain data for the plane's ``info`` (``"covariance"``: e.g. the generation).

    Example:
        >>> p = make_plane("random", np.zeros(4), seed=1)
        >>> p.kind, p.normalization, bool(np.isclose(np.linalg.norm(p.u), 1.0))
        ('random', 'unit', True)
        >>> make_plane("covariance", np.zeros(3), axes=np.eye(3)[:, :2]).u.tolist()
        [1.0, 0.0, 0.0]
    """
    kind = check_choice(kind, "kind", PLANE_KINDS)
    if kind == "hessian":  # hessian_plane checks the objective and the point itself
        from landscape_gym.analysis.curvature import hessian_plane

        return hessian_plane(_needs(objective, "objective", kind), center, **dict(hessian_options or {}))
    c = check_array(center, "center", ndim=1)
    if kind == "random":
        if shapes is None:
            shapes = normalization_shapes(objective, normalization)
        return random_plane(c, seed=seed, normalization=normalization, shapes=shapes, bias=bias)
    if kind == "covariance":
        a = np.asarray(_needs(axes, "axes", kind), dtype=np.float64)
        if a.ndim != 2:
            raise ValueError(f"`axes` should have shape ({c.size}, 2). Received {a.shape}")
        if a.shape != (c.size, 2):
            raise ValueError(f"`axes` should have shape ({c.size}, 2). Received {a.shape}")
        u = a[:, 0] / np.linalg.norm(a[:, 0])
        v = a[:, 1] - (a[:, 1] @ u) * u
        return plane_from_directions(c, u, v / np.linalg.norm(v), kind="covariance", **dict(info or {}))
    return pca_plane(c, _needs(path, "path", kind))
