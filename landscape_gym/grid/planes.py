"""Planes to slice an objective along: a center and two directions.

Holds:

- :class:`Plane`: ``center`` x*, directions ``u`` and ``v`` (plain arrays), how they were made
  (``normalization``, ``seed``, ``kind``), and :meth:`Plane.points` that lays a grid on it.
- :func:`random_plane`: the random plane of Li et al. (2018) as used by Hämäläinen et al., with the
  normalizations

  * ``"unit"``: Gaussian directions made exactly orthonormal by QR;
  * ``"mean_length"``: elements uniform in [−1, 1], ``v`` orthogonalized against ``u``, both rescaled to
    the mean of their sampled lengths (§10.3; keeps the scale of features that unit length hides in high
    dimension);
  * ``"filter"`` and ``"layer"`` (Li et al.): for a list of parameter tensors (``shapes``), each filter
    (one output neuron: a row of a weight matrix, the first axis of a conv kernel) or each whole tensor
    of the direction gets the norm of the same filter/tensor of ``center``. Biases and other 1-D tensors
    are set to zero (``bias="zero"``, Li's ``--xignore biasbn``) or copied from ``center``
    (``bias="copy"``, Li's default). ``v`` is orthogonalized against ``u`` inside each filter/tensor
    before rescaling, so ``u ⟂ v`` exactly wherever a group has two or more elements.
  * ``"none"``: raw Gaussian directions (``v`` orthogonalized), no rescaling.

- :func:`plane_from_directions`, :func:`eigenvector_plane` (the lowest and highest curvature
  eigenvectors of a Hessian, §10.5, from the matrix or from eigenpairs such as the Lanczos ones of
  :mod:`landscape_gym.analysis.curvature`) and :func:`pca_plane` (the two principal components of an
  optimization path).
- :func:`check_directions`: the refusal of directions that span no plane (a zero direction, ``v ∥ u``), which
  every :class:`Plane` runs: along such a "plane" a slice is a line and κ_2D reads as infinite.

Directions are drawn from ``numpy.random.default_rng(seed)`` only, so the same seed gives the same
plane in every process and at every training step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_choice, check_int, check_mapping, check_seed

__all__ = [
    "BIAS_MODES",
    "EIGENVECTOR_PAIRS",
    "NORMALIZATIONS",
    "PLANE_NORMALIZATIONS",
    "SHAPED_NORMALIZATIONS",
    "Plane",
    "check_directions",
    "eigenvector_plane",
    "normalization_shapes",
    "pca_plane",
    "plane_from_directions",
    "random_plane",
]

NORMALIZATIONS: tuple[str, ...] = ("unit", "mean_length", "filter", "layer", "none")
BIAS_MODES: tuple[str, ...] = ("zero", "copy")
SHAPED_NORMALIZATIONS: tuple[str, ...] = ("filter", "layer")
"""The normalizations that scale random directions by the parameters' tensor shapes."""
PLANE_NORMALIZATIONS: tuple[str, ...] = (*NORMALIZATIONS, "custom")
"""What a :class:`Plane`'s ``normalization`` may say: one of :data:`NORMALIZATIONS`, or ``"custom"`` (given
directions)."""


@dataclass(frozen=True)
class Plane:
    """A 2D plane ``center + a·u + b·v`` through parameter space."""

    center: np.ndarray
    """The point the slice is centered on, shape (d,)."""
    u: np.ndarray
    """First direction (the slice's first axis), shape (d,)."""
    v: np.ndarray
    """Second direction (the slice's second axis), shape (d,)."""
    normalization: str = "unit"
    """How the directions were scaled (one of NORMALIZATIONS, or "custom")."""
    seed: int | None = None
    """Seed the directions were drawn with (None for non-random planes)."""
    kind: str = "random"
    """"random", "eigenvector", "pca" or "custom"."""
    info: dict[str, Any] = field(default_factory=dict)
    """Extra plain-data facts (e.g. the eigenvalues an eigenvector plane was built from)."""

    def __post_init__(self) -> None:
        c = check_array(self.center, "center", ndim=1)
        u = check_array(self.u, "u", ndim=1)
        v = check_array(self.v, "v", ndim=1)
        for name, arr in (("u", u), ("v", v)):
            if arr.shape != c.shape:
                raise ValueError(f"`{name}` should have the shape of `center` {c.shape}. Received {arr.shape}")
        check_directions(u, v)
        check_seed(self.seed, optional=True)
        check_choice(self.normalization, "normalization", PLANE_NORMALIZATIONS)
        if not isinstance(self.kind, str) or not self.kind.strip():
            raise ValueError(f"`kind` should be a non-empty str ('random', 'eigenvector', 'pca', 'custom', ...). "
                             f"Received {self.kind!r}")
        object.__setattr__(self, "info", check_mapping(self.info, "info", optional=False))
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "v", v)

    @property
    def dim(self) -> int:
        return int(self.center.shape[0])

    @property
    def basis(self) -> np.ndarray:
        """The (d, 2) matrix ``[u v]``."""
        return np.stack([self.u, self.v], axis=1)

    def points(self, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """Grid points ``center + alpha[i] u + beta[j] v`` in row-major (i, j) order, shape (n_a·n_b, d)."""
        a, b = np.meshgrid(np.asarray(alpha, float), np.asarray(beta, float), indexing="ij")
        return self.center + a.reshape(-1, 1) * self.u + b.reshape(-1, 1) * self.v

    def at(self, center: np.ndarray) -> Plane:
        """The same directions (and description) through another ``center``, shape (d,).

        Example:
            >>> p = Plane(center=np.zeros(2), u=np.array([1.0, 0.0]), v=np.array([0.0, 1.0]))
            >>> q = p.at(np.array([3.0, 4.0]))
            >>> q.center.tolist(), q.u is p.u, q.kind
            ([3.0, 4.0], True, 'random')
        """
        return Plane(center=center, u=self.u, v=self.v, normalization=self.normalization, seed=self.seed,
                     kind=self.kind, info=self.info)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description without the (large) arrays."""
        return {"normalization": self.normalization, "seed": self.seed, "kind": self.kind, "info": self.info}


def check_directions(u: np.ndarray, v: np.ndarray, names: tuple[str, str] = ("u", "v")) -> None:
    """Refuse directions that span no plane: a zero direction, or ``v`` parallel to ``u``.

    Along such a "plane" the slice is a line (or a point) drawn as a grid: every row repeats, the fitted
    curvature across it is 0 and κ_2D is infinite, which reads as a result although it is an artefact.
    Parallel means ``sin²(angle) < 1e-12`` (an angle below 1e-6 rad), far above rounding (~1e-16).
    """
    uu, vv = float(u @ u), float(v @ v)
    for name, sq in zip(names, (uu, vv), strict=True):
        if not sq > 0.0:
            raise ValueError(f"`{name}` should be a non-zero direction. Received a vector of norm {math.sqrt(sq)}")
    sin2 = 1.0 - float(u @ v) ** 2 / (uu * vv)
    if sin2 < 1e-12:
        raise ValueError(
            f"`{names[1]}` should not be parallel to `{names[0]}`: the two directions span a line, not a plane "
            f"(sin² of their angle is {max(sin2, 0.0):.3g})"
        )


def _check_center(center: Any) -> np.ndarray:
    return check_array(center, "center", ndim=1)


def _orthogonalize(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` minus its projection on ``u`` (returned unchanged where ``u`` is zero)."""
    uu = float(u @ u)
    return v if uu == 0.0 else v - (float(u @ v) / uu) * u


def _groups(shapes: Sequence[Sequence[int]], d: int, normalization: str) -> list[tuple[slice, bool]]:
    """Flat index ranges of each filter (or each tensor) and whether it is a 1-D (bias-like) tensor."""
    if isinstance(shapes, str) or not isinstance(shapes, Sequence):
        raise ValueError(f"`shapes` should be a list of tensor shapes (tuples of ints). Received {shapes!r}")
    groups: list[tuple[slice, bool]] = []
    offset = 0
    for shape in shapes:
        if isinstance(shape, str) or not isinstance(shape, Sequence):
            raise ValueError(f"`shapes` should be a list of tensor shapes (tuples of ints). Received {shape!r}")
        shape = tuple(check_int(s, "shapes", low=1) for s in shape)
        n = int(np.prod(shape)) if shape else 1
        is_bias = len(shape) <= 1
        if is_bias or normalization == "layer":
            groups.append((slice(offset, offset + n), is_bias))
        else:
            per_filter = n // shape[0]
            for k in range(shape[0]):
                groups.append((slice(offset + k * per_filter, offset + (k + 1) * per_filter), False))
        offset += n
    if offset != d:
        raise ValueError(f"`shapes` should cover the {d} entries of `center`. They cover {offset}")
    return groups


def normalization_shapes(objective: Any, normalization: str) -> Any:
    """The tensor shapes ``normalization`` needs (``shapes`` of :func:`random_plane`): the objective's ``shapes`` for
    filter and layer normalization, None for the others (and for an objective that has none)."""
    return getattr(objective, "shapes", None) if normalization in SHAPED_NORMALIZATIONS else None


def random_plane(
    center: Any,
    seed: int = 0,
    normalization: str = "unit",
    shapes: Sequence[Sequence[int]] | None = None,
    bias: str = "zero",
) -> Plane:
    """Draw a random plane through ``center``.

    Args:
        center: the slice center x*, shape (d,).
        seed: seed of the directions (``numpy.random.default_rng``).
        normalization: one of ``NORMALIZATIONS`` (see the module docstring).
        shapes: shapes of the parameter tensors that ``center`` concatenates (flattened in C order),
            required for ``"filter"`` and ``"layer"``.
        bias: ``"zero"`` or ``"copy"``: what ``"filter"``/``"layer"`` do with 1-D tensors.

    Example:
        >>> p = random_plane(np.zeros(5), seed=0)
        >>> bool(np.isclose(p.u @ p.v, 0.0)), bool(np.isclose(p.u @ p.u, 1.0))
        (True, True)
    """
    c = _check_center(center)
    seed = check_seed(seed)
    normalization = check_choice(normalization, "normalization", NORMALIZATIONS)
    bias = check_choice(bias, "bias", BIAS_MODES)
    d = int(c.shape[0])
    if d < 2 and normalization in ("unit", "mean_length", "none"):
        raise ValueError(f"a random plane needs `center` of dimension >= 2. Received dimension {d}")
    rng = np.random.default_rng(seed)
    info: dict[str, Any] = {}

    if normalization == "unit":
        q, _ = np.linalg.qr(rng.standard_normal((d, 2)))
        u, v = q[:, 0].copy(), q[:, 1].copy()
    elif normalization == "mean_length":
        u = rng.uniform(-1.0, 1.0, d)
        v = rng.uniform(-1.0, 1.0, d)
        mean_len = 0.5 * (np.linalg.norm(u) + np.linalg.norm(v))
        v = _orthogonalize(u, v)
        u = u * (mean_len / np.linalg.norm(u))
        v = v * (mean_len / np.linalg.norm(v))
        info["mean_length"] = float(mean_len)
    elif normalization == "none":
        u = rng.standard_normal(d)
        v = _orthogonalize(u, rng.standard_normal(d))
    else:
        if shapes is None:
            raise ValueError(f"`shapes` (the parameter tensor shapes) is required for normalization={normalization!r}")
        u = rng.standard_normal(d)
        v = rng.standard_normal(d)
        for sl, is_bias in _groups(shapes, d, normalization):
            if is_bias:
                u[sl] = 0.0 if bias == "zero" else c[sl]
                v[sl] = 0.0 if bias == "zero" else c[sl]
                continue
            target = np.linalg.norm(c[sl])
            gu = u[sl]
            gv = _orthogonalize(gu, v[sl]) if gu.size >= 2 else v[sl]
            nu, nv = np.linalg.norm(gu), np.linalg.norm(gv)
            u[sl] = gu * (target / nu) if nu > 0 else 0.0
            v[sl] = gv * (target / nv) if nv > 0 else 0.0
        info["bias"] = bias
        if not np.any(u) or not np.any(v):
            raise ValueError(
                f"normalization={normalization!r} gave a zero direction: `center` is zero on every weight tensor "
                "(filter/layer normalization scales by the center's norms; use 'unit' for an all-zero center)"
            )
    return Plane(center=c, u=u, v=v, normalization=normalization, seed=seed, kind="random", info=info)


def plane_from_directions(center: Any, u: Any, v: Any, kind: str = "custom", **info: Any) -> Plane:
    """A plane through ``center`` along given directions (used as they are).

    ``u`` and ``v`` must be finite, non-zero and not parallel (:func:`check_directions`).

    Example:
        >>> plane_from_directions(np.zeros(2), [1.0, 0.0], [2.0, 0.0])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: `v` should not be parallel to `u`: the two directions span a line, not a plane ...
    """
    return Plane(center=_check_center(center), u=check_array(u, "u", ndim=1), v=check_array(v, "v", ndim=1),
                 normalization="custom", seed=None, kind=kind, info=dict(info))


EIGENVECTOR_PAIRS: tuple[str, ...] = ("extremes", "top")
"""The two eigenvectors :func:`eigenvector_plane` takes: the largest- and smallest-|λ| ones, or the two largest."""


def _eigenpairs(c: np.ndarray, hessian: Any, eigenvalues: Any, eigenvectors: Any) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (n,) and unit eigenvectors (d, n) from a Hessian or as given (checked)."""
    if (hessian is None) == (eigenvalues is None and eigenvectors is None):
        raise ValueError("give either `hessian` or both `eigenvalues` and `eigenvectors`")
    if hessian is not None:
        h = check_array(hessian, "hessian", ndim=2)
        if h.shape != (c.size, c.size):
            raise ValueError(f"`hessian` should have shape ({c.size}, {c.size}). Received {h.shape}")
        return np.linalg.eigh(0.5 * (h + h.T))
    if eigenvalues is None or eigenvectors is None:
        raise ValueError("`eigenvalues` and `eigenvectors` should be given together")
    lam = check_array(eigenvalues, "eigenvalues", ndim=1)
    vec = check_array(eigenvectors, "eigenvectors", ndim=2)
    if vec.shape != (c.size, lam.size) or lam.size < 2:
        raise ValueError(f"`eigenvectors` should have shape ({c.size}, n) with n = len(eigenvalues) >= 2 (one "
                         f"eigenvector per column). Received {vec.shape} for {lam.size} eigenvalues")
    norms = np.linalg.norm(vec, axis=0)
    if not np.all(norms > 0):
        raise ValueError(f"`eigenvectors` should have non-zero columns (one eigenvector each). Received zero "
                         f"column(s) {np.flatnonzero(~(norms > 0)).tolist()}")
    return lam, vec / norms


def eigenvector_plane(center: Any, hessian: Any = None, *, eigenvalues: Any = None, eigenvectors: Any = None,
                      pair: str = "extremes") -> Plane:
    """The plane of two eigenvectors of a Hessian (§10.5), from the matrix or from eigenpairs found without it.

    Give ``hessian`` (d, d), or ``eigenvalues`` (n,) and ``eigenvectors`` (d, n), e.g. the Lanczos eigenpairs of a
    black box (:func:`landscape_gym.analysis.curvature.top_eigenpairs`;
    :func:`landscape_gym.analysis.curvature.hessian_plane` does both steps). ``pair="extremes"``: ``u`` along the
    highest-|curvature| eigenvector and ``v`` along the lowest-|λ| one; along this plane a slice shows the full
    condition number κ of the Hessian, instead of the optimistic κ_2D ≤ κ of a random plane. ``pair="top"``: the two
    highest-|λ| eigenvectors.

    >>> p = eigenvector_plane(np.zeros(3), eigenvalues=[0.1, 5.0], eigenvectors=np.eye(3)[:, [2, 1]])
    >>> p.u.tolist(), p.v.tolist(), p.info
    ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], {'eigenvalue_u': 5.0, 'eigenvalue_v': 0.1})
    """
    c = _check_center(center)
    if c.size < 2:
        raise ValueError(f"an eigenvector plane needs `center` of dimension >= 2. Received dimension {c.size}")
    pair = check_choice(pair, "pair", EIGENVECTOR_PAIRS)
    eigval, eigvec = _eigenpairs(c, hessian, eigenvalues, eigenvectors)
    order = np.argsort(np.abs(eigval))
    hi, lo = order[-1], (order[0] if pair == "extremes" else order[-2])
    info: dict[str, Any] = {"eigenvalue_u": float(eigval[hi]), "eigenvalue_v": float(eigval[lo])}
    if pair != "extremes":
        info["pair"] = pair
    return Plane(center=c, u=eigvec[:, hi], v=eigvec[:, lo], normalization="unit", seed=None,
                 kind="eigenvector", info=info)


def pca_plane(center: Any, path: Any) -> Plane:
    """The plane of the two principal components of an optimization path (rows = iterates).

    The directions are unit length; ``info["explained_variance_ratio"]`` says how much of the path's
    spread they capture. A path whose iterates lie on a line (or all at one point) has no second principal
    component and is refused: its "plane" would be an arbitrary direction beside the line.
    """
    c = _check_center(center)
    p = check_array(path, "path", ndim=2)
    if p.shape[1] != c.size or p.shape[0] < 3:
        raise ValueError(f"`path` should have shape (n >= 3, {c.size}). Received {p.shape}")
    centered = p - c
    _, s, vt = np.linalg.svd(centered - centered.mean(axis=0), full_matrices=False)
    if not s[1] > 1e-12 * s[0]:
        raise ValueError(
            "`path` should spread in at least two directions; its iterates lie on a line or at one point "
            f"(singular values {s[0]:.3g}, {s[1]:.3g})"
        )
    ratio = (s**2 / max(float(np.sum(s**2)), 1e-300))[:2]
    return Plane(center=c, u=vt[0], v=vt[1], normalization="unit", seed=None, kind="pca",
                 info={"explained_variance_ratio": [float(r) for r in ratio]})
