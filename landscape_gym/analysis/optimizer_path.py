"""An optimizer's path of parameter snapshots placed on a slice plane, with how far it lies off the plane.

The trajectory plot of Li et al. (2018), whose random slices the paper builds on; the paper's §2 names a plane
determined from the path taken during optimization among the common views of high-dimensional optimization.
Snapshots ``x_0 … x_{n−1}`` of an optimization (CMA-ES means, a policy's parameters during training) are drawn on
the plane through the final point along the two principal components of the path. A plane shows only two of ``d``
dimensions, so every drawn point comes with its off-plane distance: a path drawn on a random plane looks like a
short wiggle near the center while almost all of its length lies off the plane, and only the distance says so.

Holds:

- :class:`PathProjection`: per snapshot the plane coordinates (α, β) of its least-squares projection onto the
  plane's (u, v) (exact for directions that are not orthogonal), its off-plane distance
  ``‖x − (c + αu + βv)‖`` and its distance ``‖x − c‖`` from the center, and the share of the path's variance
  that the plane holds (per direction for a PCA plane).
- :func:`project_path`: a path (n, d) onto a :class:`~landscape_gym.grid.planes.Plane`.
- :func:`path_plane`: the plane of a path, through its final (or first, or mean) point: the PCA plane
  (:func:`~landscape_gym.grid.planes.pca_plane`) or a random one (:func:`~landscape_gym.grid.planes.random_plane`).
- :func:`path_extent`: the half-widths of a slice that holds the whole projected path.
- :data:`PATH_PLANES`, :data:`PATH_CENTERS`: the allowed ``kind`` and ``center`` of :func:`path_plane`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.common.validation import check_array, check_bool, check_choice, check_number, check_seed
from landscape_gym.grid.planes import NORMALIZATIONS, Plane

__all__ = ["PATH_CENTERS", "PATH_PLANES", "PathProjection", "path_extent", "path_plane", "project_path"]

PATH_PLANES: tuple[str, ...] = ("pca", "random")
"""``kind`` of :func:`path_plane`: the path's two principal components, or a random plane."""
PATH_CENTERS: tuple[str, ...] = ("final", "first", "mean")
"""``center`` of :func:`path_plane`: the snapshot the plane passes through (or the path's mean)."""


@dataclass(frozen=True, eq=False)
class PathProjection:
    """A path of ``n`` snapshots placed on a plane: coordinates, off-plane distances and captured variance.

    Snapshot ``k`` is drawn at ``(alpha[k], beta[k])``, the coordinates of the point ``c + αu + βv`` of the plane
    nearest to it; ``distance[k]`` is how far the snapshot lies from that point (0: on the plane).
    """

    alpha: np.ndarray
    """Coordinate along ``plane.u`` of each snapshot's projection, shape (n,)."""
    beta: np.ndarray
    """Coordinate along ``plane.v``, shape (n,)."""
    distance: np.ndarray
    """Off-plane distance ``‖x_k − (c + α_k u + β_k v)‖``, shape (n,)."""
    displacement: np.ndarray
    """Distance ``‖x_k − c‖`` of each snapshot from the plane's center, shape (n,)."""
    plane: Plane
    """The plane the path is projected onto."""
    captured_variance: float
    """Share of the path's variance (squared deviations from its mean snapshot) that lies in the plane's span:
    1 for a path in the plane, the sum of ``explained_variance`` for its PCA plane."""
    explained_variance: tuple[float, float] | None = None
    """Per direction, the share of the path's variance of a PCA plane's two components (None for other planes)."""
    steps: np.ndarray | None = None
    """What each snapshot is (generation, training step), shape (n,); None: the snapshot index."""
    info: dict[str, Any] = field(default_factory=dict)
    """Plain-data facts about how the path and plane were made."""

    @property
    def n(self) -> int:
        """The number of snapshots."""
        return int(self.alpha.size)

    @property
    def index(self) -> np.ndarray:
        """``steps``, or the snapshot index ``0 … n−1``."""
        return np.arange(self.n, dtype=np.float64) if self.steps is None else self.steps

    @property
    def reach(self) -> float:
        """The farthest any snapshot lies from the plane's center, ``max ‖x_k − c‖`` (no distance exceeds it)."""
        return float(self.displacement.max())

    @property
    def off_plane_ratio(self) -> float:
        """``max distance / reach``: 0 for a path in the plane, near 1 where the path lies beside it (a random
        plane in many dimensions); 0 for a path that never leaves the center."""
        return float(self.distance.max()) / self.reach if self.reach > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (lists of floats, the plane's description without its arrays).

        Example:
            >>> path = np.array([[2.0, 0.0, 1.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
            >>> plane = Plane(center=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([0, 1.0, 0]), kind="custom")
            >>> d = project_path(path, plane).to_dict()
            >>> d["alpha"], d["beta"], d["distance"]
            ([2.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
        """
        out: dict[str, Any] = {key: [float(x) for x in getattr(self, key)]
                               for key in ("alpha", "beta", "distance", "displacement")}
        out.update(plane=self.plane.to_dict(), captured_variance=self.captured_variance,
                   explained_variance=None if self.explained_variance is None else list(self.explained_variance),
                   steps=None if self.steps is None else [float(s) for s in self.steps], info=self.info)
        return out


def _check_path(path: Any, dim: int | None = None) -> np.ndarray:
    """``path`` as a finite (n >= 2, d) float64 array (``d == dim`` when given)."""
    p = check_array(path, "path", ndim=2)
    want = "d" if dim is None else str(dim)
    if p.shape[0] < 2 or (dim is not None and p.shape[1] != dim):
        raise ValueError(f"`path` should have shape (n >= 2, {want}): at least two snapshots, one per row. "
                         f"Received {p.shape}")
    return p


def _check_steps(steps: Any, n: int) -> np.ndarray | None:
    if steps is None:
        return None
    s = check_array(steps, "steps", ndim=1)
    if s.shape != (n,):
        raise ValueError(f"`steps` should have one entry per snapshot, shape ({n},). Received {s.shape}")
    return s


def project_path(path: Any, plane: Plane, steps: Any = None) -> PathProjection:
    """Place every snapshot of ``path`` (rows) on ``plane``: least-squares coordinates and off-plane distances.

    The coordinates solve the 2x2 normal equations ``[u v]ᵀ[u v] (α, β)ᵀ = [u v]ᵀ (x − c)``, so they are the
    nearest point of the plane for any two directions that span it, orthogonal or not, of any lengths.

    Args:
        path: snapshots, shape (n >= 2, d), in the order the optimizer visited them.
        plane: the plane (``plane.dim == d``).
        steps: what each snapshot is (generation, training step), shape (n,); default the index.

    Returns:
        A :class:`PathProjection`; ``explained_variance`` is the PCA plane's own (``plane.info``) for a plane of
        kind ``"pca"``.

    Example:
        >>> plane = Plane(center=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([1.0, 1.0, 0]), kind="custom")
        >>> pr = project_path(np.array([[3.0, 2.0, 0.0], [1.0, 1.0, 5.0]]), plane)
        >>> pr.alpha.tolist(), pr.beta.tolist(), pr.distance.tolist()
        ([1.0, 0.0], [2.0, 1.0], [0.0, 5.0])
    """
    if not isinstance(plane, Plane):
        raise ValueError(f"`plane` should be a landscape_gym Plane. Received {type(plane).__name__}")
    p = _check_path(path, plane.dim)
    steps = _check_steps(steps, p.shape[0])
    basis = plane.basis
    rel = p - plane.center
    coords = np.linalg.solve(basis.T @ basis, basis.T @ rel.T).T  # (n, 2)
    residual = rel - coords @ basis.T
    centered = rel - rel.mean(axis=0)
    total = float(np.sum(centered**2))
    off = float(np.sum((residual - residual.mean(axis=0)) ** 2))
    captured = 1.0 - off / total if total > 0 else 1.0
    explained = None
    ratio = plane.info.get("explained_variance_ratio") if plane.kind == "pca" else None
    if ratio is not None and len(ratio) == 2:
        explained = (float(ratio[0]), float(ratio[1]))
    return PathProjection(alpha=coords[:, 0].copy(), beta=coords[:, 1].copy(),
                          distance=np.linalg.norm(residual, axis=1), displacement=np.linalg.norm(rel, axis=1),
                          plane=plane, captured_variance=float(np.clip(captured, 0.0, 1.0)),
                          explained_variance=explained, steps=steps)


def _oriented(plane: Plane, start: np.ndarray) -> Plane:
    """``plane`` with ``u`` and ``v`` signed so that ``start`` has coordinates α >= 0, β >= 0.

    A principal component's sign is arbitrary (it differs between LAPACK builds); fixing it on the path's first
    snapshot draws the same path the same way on every machine.
    """
    rel = start - plane.center
    su = -1.0 if float(plane.u @ rel) < 0 else 1.0
    sv = -1.0 if float(plane.v @ rel) < 0 else 1.0
    return Plane(center=plane.center, u=su * plane.u, v=sv * plane.v, normalization=plane.normalization,
                 seed=plane.seed, kind=plane.kind, info=plane.info)


def path_plane(path: Any, kind: str = "pca", *, seed: int = 0, center: str = "final",
               normalization: str = "unit") -> Plane:
    """The plane to draw ``path`` on: through its final snapshot, along its principal components or at random.

    ``kind="pca"`` is the trajectory plot of Li et al. (2018): the two leading principal components of the
    snapshots (:func:`~landscape_gym.grid.planes.pca_plane`; ``info["explained_variance_ratio"]`` holds their share
    of the path's variance), signed so that the first snapshot lies at α >= 0, β >= 0. ``kind="random"`` is a
    random plane (:func:`~landscape_gym.grid.planes.random_plane` with ``seed`` and ``normalization``) through the
    same point: for a path in d >> 2 dimensions it holds little of the path, which :func:`project_path`'s
    distances show.

    Args:
        path: snapshots, shape (n, d); a PCA plane needs n >= 3 snapshots that spread in two directions.
        kind: one of :data:`PATH_PLANES`.
        seed: seed of a random plane's directions.
        center: one of :data:`PATH_CENTERS`: the point the plane passes through (the final snapshot: the slice
            is centered on where the optimizer ended).
        normalization: a random plane's normalization (one of ``NORMALIZATIONS`` that needs no tensor shapes).

    Example:
        >>> t = np.linspace(0.0, 1.0, 5)
        >>> path = np.stack([t, t**2, np.zeros(5)], axis=1)
        >>> plane = path_plane(path)
        >>> plane.kind, plane.center.tolist(), bool(project_path(path, plane).distance.max() < 1e-12)
        ('pca', [1.0, 1.0, 0.0], True)
    """
    p = _check_path(path)
    kind = check_choice(kind, "kind", PATH_PLANES)
    center = check_choice(center, "center", PATH_CENTERS)
    seed = check_seed(seed)
    normalization = check_choice(normalization, "normalization", tuple(n for n in NORMALIZATIONS
                                                                       if n not in ("filter", "layer")))
    c = {"final": p[-1], "first": p[0], "mean": p.mean(axis=0)}[center]
    if kind == "pca":
        if p.shape[0] < 3:
            raise ValueError(f"`path` should have at least 3 snapshots for a PCA plane. Received {p.shape[0]}")
        plane = make_plane("pca", c, path=p)
    else:
        plane = make_plane("random", c, seed=seed, normalization=normalization)
    start = p[-1] if center == "first" else p[0]
    return _oriented(plane, start)


def path_extent(projection: PathProjection, margin: float = 0.15, *, square: bool = True) -> tuple[float, float]:
    """Half-widths ``(e_α, e_β)`` of a slice (``extent=`` of :func:`~landscape_gym.grid.landscape.evaluate`) that holds
    the whole projected path, each ``(1 + margin)`` times the path's largest |coordinate| on that axis.

    With ``square`` (the default) both get the larger one: a square slice, as figure panels and TensorBoard's
    image card are; ``square=False`` fits each axis on its own (an axis along which the path does not move takes
    the other's half-width).

    Example:
        >>> plane = Plane(center=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([0, 1.0, 0]), kind="custom")
        >>> pr = project_path(np.array([[2.0, -1.0, 0.0], [-1.0, 0.5, 3.0]]), plane)
        >>> path_extent(pr, margin=0.5, square=False), path_extent(pr, margin=0.0)
        ((3.0, 1.5), (2.0, 2.0))
    """
    if not isinstance(projection, PathProjection):
        raise ValueError(f"`projection` should be a PathProjection. Received {type(projection).__name__}")
    margin = check_number(margin, "margin", low=0)
    square = check_bool(square, "square")
    ea, eb = float(np.max(np.abs(projection.alpha))), float(np.max(np.abs(projection.beta)))
    if not max(ea, eb) > 0:
        raise ValueError("`projection` should move away from the plane's center: every snapshot projects onto it "
                         "(coordinates all 0), so no extent holds the path")
    if square or ea == 0 or eb == 0:
        ea = eb = max(ea, eb)
    return ea * (1.0 + margin), eb * (1.0 + margin)
