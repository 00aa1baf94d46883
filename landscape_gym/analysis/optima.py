"""Local optima of a slice: the grid points better than all their (up to 8) finite neighbours.

- :func:`local_optima`: the boolean mask of a grid's local optima (minima of a cost, maxima of a reward).
- :func:`count_local_optima`: how many a slice has, optionally after blurring away noise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from landscape_gym.common.validation import check_array, check_choice, check_number
from landscape_gym.grid.landscape import Landscape, check_landscape
from landscape_gym.objectives.base import SENSES

__all__ = ["count_local_optima", "local_optima"]


def local_optima(values: Any, sense: str = "min") -> np.ndarray:
    """Boolean mask of grid points strictly better than every finite 8-neighbour.

    Border points count with the neighbours they have; NaN points are never optima.

    >>> v = np.array([[3., 2., 3.], [2., 0., 2.], [3., 2., 1.]])
    >>> int(local_optima(v).sum())
    1
    """
    arr = check_array(values, "values", finite=False)
    if arr.ndim != 2:
        raise ValueError(f"`values` should be a 2D grid. Received shape {arr.shape}")
    sense = check_choice(sense, "sense", SENSES)
    signed = arr if sense == "min" else -arr
    padded = np.pad(np.where(np.isfinite(signed), signed, np.inf), 1, constant_values=np.inf)
    n, m = arr.shape
    better = np.isfinite(signed)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            neighbour = padded[1 + di:1 + di + n, 1 + dj:1 + dj + m]
            better &= signed < neighbour
    return better


def count_local_optima(landscape: Landscape, blur_sigma: float | None = None) -> int:
    """Number of local optima of a slice (optionally after :meth:`Landscape.blurred`)."""
    landscape = check_landscape(landscape)
    blur_sigma = check_number(blur_sigma, "blur_sigma", low=0, optional=True)
    ls = landscape.blurred(blur_sigma) if blur_sigma else landscape
    return int(local_optima(ls.values, ls.sense).sum())
