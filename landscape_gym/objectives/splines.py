"""Catmull-Rom splines: a few control points (knots) define a whole action sequence (§5.1, §9.2).

Holds:

- :func:`knot_times`: the time steps the knots sit at, spread evenly over ``[0, n_steps − 1]``.
- :func:`catmull_rom_matrix`: the ``(n_steps, n_knots)`` matrix ``M`` with ``actions = M @ knots``
  (:func:`catmull_rom_weights`: the same weights at any, also fractional, times).
  A uniform Catmull-Rom spline is linear in its control points, so the whole interpolation is one
  matrix product; it works on numpy arrays and torch tensors alike, for any number of action
  dimensions (``knots`` of shape ``(n_knots, action_dim)``) and batched over K parameter vectors.

The curve passes through every knot; its end segments use a duplicated end knot as the missing
neighbour (a clamped spline), so the first and last actions equal the first and last knots.
"""

from __future__ import annotations

import numpy as np

from landscape_gym.common.validation import check_int

__all__ = ["catmull_rom_matrix", "catmull_rom_weights", "knot_times"]


def _check(n_knots: int, n_steps: int) -> tuple[int, int]:
    # A spline segment needs two knots; more knots than steps would put several knots inside one step.
    n_steps = check_int(n_steps, "n_steps", low=2)
    n_knots = check_int(n_knots, "n_knots", low=2)
    if n_knots > n_steps:
        raise ValueError(f"`n_knots` should be <= `n_steps` ({n_steps}): at most one knot per step. Received {n_knots}")
    return n_knots, n_steps


def knot_times(n_knots: int, n_steps: int) -> np.ndarray:
    """Times (in steps, possibly fractional) of the knots: ``linspace(0, n_steps − 1, n_knots)``."""
    n_knots, n_steps = _check(n_knots, n_steps)
    return np.linspace(0.0, n_steps - 1.0, n_knots)


def catmull_rom_weights(times: np.ndarray, n_knots: int, n_steps: int) -> np.ndarray:
    """Interpolation weights ``(len(times), n_knots)`` of the spline at arbitrary ``times``."""
    n_knots, n_steps = _check(n_knots, n_steps)
    t = np.asarray(times, dtype=np.float64)
    spacing = (n_steps - 1.0) / (n_knots - 1.0)
    pos = np.clip(t / spacing, 0.0, n_knots - 1.0)
    seg = np.minimum(np.floor(pos).astype(int), n_knots - 2)
    s = pos - seg
    s2, s3 = s * s, s * s * s
    basis = 0.5 * np.stack([-s3 + 2 * s2 - s, 3 * s3 - 5 * s2 + 2, -3 * s3 + 4 * s2 + s, s3 - s2], axis=1)
    weights = np.zeros((t.size, n_knots))
    rows = np.arange(t.size)
    for offset in range(4):
        idx = np.clip(seg - 1 + offset, 0, n_knots - 1)
        np.add.at(weights, (rows, idx), basis[:, offset])
    return weights


def catmull_rom_matrix(n_knots: int, n_steps: int) -> np.ndarray:
    """The ``(n_steps, n_knots)`` matrix that turns knots into one value per integer time step.

    >>> m = catmull_rom_matrix(3, 5)
    >>> m @ np.array([0.0, 1.0, 0.0])
    array([0.    , 0.5625, 1.    , 0.5625, 0.    ])
    """
    n_knots, n_steps = _check(n_knots, n_steps)
    return catmull_rom_weights(np.arange(n_steps, dtype=np.float64), n_knots, n_steps)
