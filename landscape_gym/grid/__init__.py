"""The landscape itself: a plane through parameter space, an objective evaluated on a grid over it, and one slice
taken the way every run takes it.

- :mod:`~landscape_gym.grid.planes`: :class:`Plane` (a center and two directions) and the ways to choose one
  (:func:`random_plane`, :func:`eigenvector_plane`, :func:`pca_plane`, :func:`plane_from_directions`).
- :mod:`~landscape_gym.grid.landscape`: :func:`evaluate` (the grid, in batches and chunks), :class:`Landscape`
  (values, coordinates and provenance) and :func:`load_landscape`.
- :mod:`~landscape_gym.grid.slicing`: :func:`take_slice`, the one function that takes a slice (a plane, its grid,
  analytics and sinks in one call), and the :class:`Slice` it returns.
- :mod:`~landscape_gym.grid.chunk_store` and :mod:`~landscape_gym.grid.execution`: finished chunks on disk that a
  rerun trusts, and where chunks run (this process, a process pool, ray).
"""


from landscape_gym.common.deprecation import renamed_attributes
from landscape_gym.grid.landscape import Landscape, evaluate, grid_coordinates, load_landscape
from landscape_gym.grid.planes import Plane, eigenvector_plane, pca_plane, plane_from_directions, random_plane
from landscape_gym.grid.slicing import EmptySliceError, Slice, take_slice

__all__ = [
    "EmptySliceError",
    "Landscape",
    "Plane",
    "Slice",
    "eigenvector_plane",
    "evaluate",
    "grid_coordinates",
    "load_landscape",
    "pca_plane",
    "plane_from_directions",
    "random_plane",
    "take_slice",
]


__getattr__ = renamed_attributes(__name__, {"SliceResult": (Slice, "landscape_gym.grid.Slice")}, since="0.3")
