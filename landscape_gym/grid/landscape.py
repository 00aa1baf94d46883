"""A landscape: an objective evaluated on a grid over a plane, with its coordinates and provenance.

Holds:

- :class:`Landscape`: ``values[i, j] = objective(center + alpha[i]·u + beta[j]·v)`` plus the plane,
  the objective's sense and label, metadata (seeds, package versions, timing) and, for objectives of episodes,
  per-point ``diagnostics`` (:mod:`landscape_gym.objectives.diagnostics`). ``NaN`` marks a point that failed (a
  non-finite objective value) or was not evaluated. :meth:`Landscape.save` writes
  ``<stem>.npz`` (arrays) and ``<stem>.json`` (everything else), each atomically; :func:`load_landscape`
  reads them back and names the file when one is missing, truncated or not a landscape.
- :func:`evaluate`: the grid, evaluated in batches of points (never point by point), in chunks that can
  run in worker processes (:mod:`landscape_gym.grid.execution`) and that are kept in a chunk store
  (:mod:`landscape_gym.grid.chunk_store`) as they finish when ``chunk_dir`` is given, so a killed run resumes
  where it stopped and processes on one folder share the work.
- :func:`grid_coordinates`: the coordinates ``linspace(-extent, extent, resolution)`` per axis.
- :data:`MAX_GRID_POINTS`: the most points a grid may have.
- :func:`atomic_write_bytes` (from :mod:`landscape_gym.grid.chunk_store`) and :func:`package_versions`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.atomic_files import atomic_write_files, npz_bytes
from landscape_gym.common.validation import (
    check_array,
    check_bool,
    check_choice,
    check_int,
    check_mapping,
    check_number,
    check_pair,
    check_path,
)
from landscape_gym.grid.chunk_store import ChunkStore, _json_default, atomic_write_bytes, fingerprint
from landscape_gym.grid.execution import BACKENDS, run_chunks
from landscape_gym.grid.planes import Plane
from landscape_gym.objectives import diagnostics as diag
from landscape_gym.objectives.base import Objective, check_sense

__all__ = ["MAX_GRID_POINTS", "Landscape", "atomic_write_bytes", "check_landscape", "check_objective_and_plane",
           "evaluate", "grid_coordinates", "load_landscape", "package_versions"]

MAX_GRID_POINTS = 10**8
"""The most points a grid may have (800 MB of float64 values alone; a paper-scale grid has 10^4)."""

_VERSIONED = ("landscape-gym", "numpy", "torch", "gymnasium", "mujoco", "stable-baselines3", "cma")
_ARRAYS = ("values", "alpha", "beta", "center", "u", "v")
_MAX_EXTENT = float(np.finfo(np.float64).max) / 2  # 2 × extent (the grid's width) must be a finite float64


def package_versions() -> dict[str, str]:
    """Installed versions of the packages a landscape's numbers depend on."""
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            pass
    return out


def _stem(path: str | os.PathLike, name: str = "path") -> Path:
    p = check_path(path, name, what="landscape file path (the .npz, the .json or their stem)")
    return p.with_suffix("") if p.suffix in (".npz", ".json") else p


@dataclass(frozen=True)
class Landscape:
    """An evaluated 2D slice. ``values`` has shape ``(len(alpha), len(beta))``."""

    values: np.ndarray
    """Objective values; NaN where a point failed or is not evaluated."""
    alpha: np.ndarray
    """Coordinates along ``plane.u`` (first axis of ``values``)."""
    beta: np.ndarray
    """Coordinates along ``plane.v`` (second axis of ``values``)."""
    plane: Plane
    """The plane the grid lies on."""
    sense: str = "min"
    """"min" (a cost: lower is better) or "max" (a reward or return)."""
    label: str = "cost"
    """What the values are, for colour bars ("cost", "reward", "mean return")."""
    objective: dict[str, Any] = field(default_factory=dict)
    """The objective's plain-data description."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """Seeds, package versions, timing and anything else worth keeping."""
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    """Per-point statistics, each shaped like ``values``
    (:data:`~landscape_gym.objectives.diagnostics.POINT_STATISTICS`); empty for objectives without them and in files
    written before landscapes carried them."""

    def __post_init__(self) -> None:
        check_sense(self.sense)
        if not isinstance(self.plane, Plane):
            raise TypeError(f"`plane` should be a landscape_gym Plane. Received {type(self.plane).__name__}")
        alpha = check_array(self.alpha, "alpha", ndim=1)
        beta = check_array(self.beta, "beta", ndim=1)
        values = check_array(self.values, "values", ndim=2, finite=False, non_empty=False)
        if values.shape != (alpha.size, beta.size):
            raise ValueError(f"`values` should have shape ({alpha.size}, {beta.size}). Received {values.shape}")
        if not isinstance(self.label, str):
            raise ValueError(f"`label` should be a str (what the values are: 'cost', 'reward', ...). Received "
                             f"{self.label!r}")
        object.__setattr__(self, "objective", check_mapping(self.objective, "objective", optional=False))
        object.__setattr__(self, "metadata", check_mapping(self.metadata, "metadata", optional=False))
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "beta", beta)
        object.__setattr__(self, "diagnostics", diag.check_diagnostics(self.diagnostics, values.shape))

    # -- reading -------------------------------------------------------------------------------
    @property
    def center_index(self) -> tuple[int, int]:
        """Grid index nearest to the plane's center (0, 0)."""
        return int(np.argmin(np.abs(self.alpha))), int(np.argmin(np.abs(self.beta)))

    @property
    def center_value(self) -> float:
        return float(self.values[self.center_index])

    @property
    def best_index(self) -> tuple[int, int]:
        """Grid index of the best finite value (lowest for "min", highest for "max")."""
        if not np.any(np.isfinite(self.values)):
            raise ValueError("the landscape has no finite value")
        signed = self.values if self.sense == "min" else -self.values
        flat = int(np.nanargmin(signed))
        i, j = np.unravel_index(flat, self.values.shape)
        return int(i), int(j)

    @property
    def best_value(self) -> float:
        return float(self.values[self.best_index])

    @property
    def best_offset(self) -> tuple[float, float]:
        """Plane coordinates (a, b) of the best value."""
        i, j = self.best_index
        return float(self.alpha[i]), float(self.beta[j])

    @property
    def complete(self) -> bool:
        return bool(self.metadata.get("n_pending", 0) == 0)

    def blurred(self, sigma: float = 1.0) -> Landscape:
        """A copy with the values smoothed by a Gaussian of ``sigma`` grid cells (the supplement's σ = 1).

        NaN points are left out of the weighted average (normalized convolution) and stay NaN; the diagnostics
        are kept as they are.
        """
        sigma = check_number(sigma, "sigma", low=0, low_open=True)
        from scipy.ndimage import gaussian_filter

        finite = np.isfinite(self.values)
        num = gaussian_filter(np.where(finite, self.values, 0.0), sigma, mode="nearest")
        den = gaussian_filter(finite.astype(float), sigma, mode="nearest")
        out = np.where(finite, num / np.maximum(den, 1e-300), np.nan)
        return replace(self, values=out, metadata={**self.metadata, "blur_sigma": float(sigma)})

    # -- files ---------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write ``<stem>.npz`` and ``<stem>.json``, both or neither; returns the ``.npz`` path.

        Both are encoded before either is written, so metadata that is not JSON leaves no file behind, and both
        are written to temporary files before either replaces a file (:func:`~landscape_gym.common.atomic_files.
        atomic_write_files`): a full disk or a read-only folder raises
        :class:`~landscape_gym.common.atomic_files.WriteError` naming the file, and leaves an earlier landscape at
        ``path`` as it was.
        """
        stem = _stem(path)
        npz = stem.with_name(stem.name + ".npz")
        doc = {"format": "landscape-gym/landscape-v1", "sense": self.sense, "label": self.label,
               "plane": self.plane.to_dict(), "objective": self.objective, "metadata": self.metadata}
        try:
            text = json.dumps(doc, indent=2, default=_json_default).encode()
        except (TypeError, ValueError) as err:
            raise TypeError(f"`metadata` and `objective` of the landscape should be plain JSON (numbers, texts, "
                             f"lists, dicts, numpy scalars and arrays) to be saved: {err}") from err
        arrays = npz_bytes(values=self.values, alpha=self.alpha, beta=self.beta, center=self.plane.center,
                            u=self.plane.u, v=self.plane.v, **diag.to_npz_arrays(self.diagnostics))
        js = stem.with_name(stem.name + ".json")
        atomic_write_files([(npz, arrays, f"the landscape's values {npz.name}"),
                            (js, text, f"the landscape's description {js.name}")])
        return npz


def _read_npz(npz: Path) -> dict[str, np.ndarray]:
    try:
        z = np.load(npz, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz archive")
        with z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise FileNotFoundError(f"landscape file {npz} does not exist") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as err:
        raise ValueError(f"{npz} is not a readable landscape file ({type(err).__name__}: {err})") from err
    missing = [k for k in _ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"{npz} is not a landscape file written by Landscape.save (it lacks {missing})")
    return arrays


def _read_doc(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_bytes().decode())
    except FileNotFoundError:
        raise FileNotFoundError(f"landscape file {path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} is not a readable landscape file ({type(err).__name__}: {err})") from err
    if not isinstance(doc, dict) or not isinstance(doc.get("plane"), dict) or "sense" not in doc:
        raise ValueError(f"{path} is not a landscape file written by Landscape.save (no `plane` and `sense`)")
    return doc


def _progress_bar(total: int, desc: str) -> Any:
    """A tqdm progress bar over a grid's chunks."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="chunk")


def _grid_fingerprint(plane: Plane, alpha: np.ndarray, beta: np.ndarray, obj_meta: dict[str, Any],
                      batch_size: int) -> str:
    """The chunk store's fingerprint of a grid: its plane, coordinates, objective and batch size."""
    try:
        return fingerprint([plane.center, plane.u, plane.v, alpha, beta], {**obj_meta, "batch_size": batch_size})
    except TypeError as err:
        raise TypeError(f"`objective.metadata()` should be plain JSON (it is fingerprinted): {err}") from err


def check_objective_and_plane(objective: Any, plane: Any, *, same_dim: bool = True) -> None:
    """An :class:`~landscape_gym.objectives.base.Objective` and a :class:`Plane` (of its dimension, with
    ``same_dim``), else an error naming the argument."""
    if not isinstance(objective, Objective):
        raise TypeError(f"`objective` should be a landscape_gym Objective. Received {type(objective).__name__}")
    if not isinstance(plane, Plane):
        raise TypeError(f"`plane` should be a landscape_gym Plane. Received {type(plane).__name__}")
    if same_dim and plane.dim != objective.dim:
        raise ValueError(f"`plane` has dimension {plane.dim} but the objective takes {objective.dim}")


def check_landscape(landscape: Any, name: str = "landscape") -> Landscape:
    """``landscape`` itself if it is a :class:`Landscape`; else a ``TypeError`` naming the argument."""
    if not isinstance(landscape, Landscape):
        raise TypeError(f"`{name}` should be a landscape_gym Landscape (from evaluate or load_landscape). "
                        f"Received {type(landscape).__name__}")
    return landscape


def load_landscape(path: str | os.PathLike) -> Landscape:
    """Read a landscape written by :meth:`Landscape.save` (give the ``.npz``, the ``.json`` or the stem).

    A missing file raises ``FileNotFoundError``; a truncated, corrupt or foreign file ``ValueError``; both name
    the file.
    """
    stem = _stem(path)
    npz, js = stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")
    if Path(path).is_dir() and not npz.exists():
        raise FileNotFoundError(f"`path` should be a landscape file (the .npz, the .json or their stem). Received "
                                f"{str(path)!r}, which is a folder (a run folder loads with load_run)")
    arrays = _read_npz(npz)
    doc = _read_doc(js)
    p = doc["plane"]
    try:
        plane = Plane(center=arrays["center"], u=arrays["u"], v=arrays["v"], normalization=p["normalization"],
                      seed=p["seed"], kind=p["kind"], info=p.get("info", {}))
        return Landscape(values=arrays["values"], alpha=arrays["alpha"], beta=arrays["beta"], plane=plane,
                         sense=doc["sense"], label=doc.get("label", "cost"), objective=doc.get("objective", {}),
                         metadata=doc.get("metadata", {}), diagnostics=diag.from_npz_arrays(arrays))
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{stem}.npz/.json do not make a landscape ({type(err).__name__}: {err})") from err


def _half_width(value: Any, name: str) -> float:
    # The grid spans [-extent, extent]: a zero or negative half-width has no points to tell apart, and a width
    # 2·extent beyond float64's range makes linspace return inf and NaN coordinates.
    half = check_number(value, name, low=0, low_open=True)
    if half > _MAX_EXTENT:
        raise ValueError(f"`{name}` should be at most {_MAX_EXTENT:.4g} (half of float64's range). Received {value!r}")
    return half


def _points_per_axis(value: Any, name: str) -> int:
    # Two points per axis is the least that spans [-extent, extent].
    return check_int(value, name, low=2)


def grid_coordinates(extent: float | tuple[float, float] = 1.0,
                     resolution: int | tuple[int, int] = 51) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates ``linspace(-extent, extent, resolution)`` along u and along v.

    ``extent`` is the half-width of the grid and ``resolution`` the number of points, each a scalar (both axes)
    or a pair (u, v). An odd resolution puts a grid point exactly on the center. A grid of more than
    :data:`MAX_GRID_POINTS` points is refused before anything is allocated.

    Example:
        >>> alpha, beta = grid_coordinates((1.0, 2.0), (3, 5))
        >>> alpha.tolist(), beta.tolist()
        ([-1.0, 0.0, 1.0], [-2.0, -1.0, 0.0, 1.0, 2.0])
        >>> grid_coordinates(1.0, 20_000)
        Traceback (most recent call last):
        ...
        ValueError: `resolution` should give at most 100000000 grid points. Received 20000 (400000000 points)
    """
    ea, eb = check_pair(extent, "extent", _half_width)
    ra, rb = check_pair(resolution, "resolution", _points_per_axis)
    if ra * rb > MAX_GRID_POINTS:
        raise ValueError(f"`resolution` should give at most {MAX_GRID_POINTS} grid points. "
                         f"Received {resolution!r} ({ra * rb} points)")
    return np.linspace(-ea, ea, ra), np.linspace(-eb, eb, rb)


def _check_grid_fits(plane: Plane, alpha: np.ndarray, beta: np.ndarray, batch_size: int) -> None:
    """Refuse a grid whose points overflow float64 on ``plane``, or whose values or one batch cannot fit in memory."""
    def largest(a: np.ndarray) -> float:
        return float(np.max(np.abs(a)))

    bound = largest(plane.center) + largest(alpha) * largest(plane.u) + largest(beta) * largest(plane.v)
    if not math.isfinite(bound):
        raise ValueError(f"`extent` should keep the grid points within float64 on this plane. Received "
                         f"{(float(alpha[-1]), float(beta[-1]))}: |center| + extent·|u| + extent·|v| overflows")
    n = alpha.size * beta.size
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # not a POSIX system: no limit known
        return
    if 8 * n > memory // 2:
        raise ValueError(f"`resolution` should give a grid whose values fit in memory. Received {alpha.size} × "
                         f"{beta.size}: {8 * n / 2**30:.1f} GiB of values, {memory / 2**30:.1f} GiB of memory")
    if 8 * min(batch_size, n) * plane.dim > memory // 2:
        raise ValueError(f"`batch_size` should give batches of points that fit in memory. Received {batch_size}: "
                         f"{8 * min(batch_size, n) * plane.dim / 2**30:.1f} GiB per batch of dimension {plane.dim}")


def _chunk_points(plane: Plane, alpha: np.ndarray, beta: np.ndarray, start: int, stop: int) -> np.ndarray:
    """Rows ``start:stop`` of ``plane.points(alpha, beta)`` (row-major (i, j)), computed the same way."""
    k = np.arange(start, stop)
    a, b = alpha[k // beta.size], beta[k % beta.size]
    return plane.center + a.reshape(-1, 1) * plane.u + b.reshape(-1, 1) * plane.v


class _GridRun:
    """One :func:`evaluate` call's grid: the points of each chunk, and the values as the chunks finish (here, in a
    pool of processes, or from a chunk store)."""

    def __init__(self, objective: Objective, plane: Plane, alpha: np.ndarray, beta: np.ndarray, batch_size: int,
                 backend: str, workers: int | None) -> None:
        self.objective, self.plane, self.alpha, self.beta = objective, plane, alpha, beta
        self.batch_size, self.backend, self.workers = batch_size, backend, workers
        n = alpha.size * beta.size
        self.flat = np.full(n, np.nan)
        self.grid_stats = diag.GridStatistics(objective, n)  # per-point statistics: columns 1.. of a chunk's rows
        self.starts = list(range(0, n, batch_size))
        self.sizes = [min(batch_size, n - s) for s in self.starts]
        self.obj_meta = objective.metadata()  # once: the fingerprint must not change while the grid runs
        self.store: ChunkStore | None = None
        self.computed = 0
        self.bar: Any = None

    def points(self, c: int) -> np.ndarray:
        return _chunk_points(self.plane, self.alpha, self.beta, self.starts[c], self.starts[c] + self.sizes[c])

    def on_loaded(self, c: int, vals: np.ndarray) -> None:
        self.flat[self.starts[c]:self.starts[c] + self.sizes[c]] = self.grid_stats.put(self.starts[c], vals)
        if self.bar is not None:
            self.bar.update(1)

    def on_done(self, c: int, vals: np.ndarray) -> None:
        expected = self.grid_stats.chunk_shape(self.sizes[c])
        if vals.shape != expected:
            raise RuntimeError(f"chunk {c}: the objective returned shape {vals.shape}, expected {expected}")
        vals = np.where(np.isfinite(vals), vals, np.nan)
        if self.store is not None:
            self.store.write(c, vals)
        self.computed += self.sizes[c]
        self.on_loaded(c, vals)

    def run(self, chunks: Iterator[tuple[int, np.ndarray]]) -> None:
        run_chunks(self.grid_stats.function, chunks, self.on_done, backend=self.backend, workers=self.workers)

    def fill(self, store_dir: Path | None, bar: Any) -> None:
        """Every chunk's values: evaluated, or loaded from (and written to) the chunk store in ``store_dir``."""
        self.bar = bar
        if store_dir is None:
            self.run((c, self.points(c)) for c in range(len(self.starts)))
            return
        alpha, beta = self.alpha, self.beta
        fp = _grid_fingerprint(self.plane, alpha, beta, self.obj_meta, self.batch_size)
        description = {"objective": self.objective.name, "resolution": [alpha.size, beta.size],
                       "extent": [float(alpha[-1]), float(beta[-1])], "batch_size": self.batch_size,
                       "n_points": alpha.size * beta.size}
        with ChunkStore.open(store_dir, fp, self.sizes, description=description,
                             columns=self.grid_stats.columns) as store:
            self.store = store
            store.fill(self.points, self.run, self.on_loaded)

    def landscape(self, elapsed: float, metadata: dict[str, Any] | None, store_dir: Path | None) -> Landscape:
        """The filled grid as a :class:`Landscape`, with its provenance."""
        alpha, beta, flat = self.alpha, self.beta, self.flat
        meta = {
            "seed": self.plane.seed, "extent": [float(alpha[-1]), float(beta[-1])],
            "resolution": [alpha.size, beta.size], "batch_size": self.batch_size, "backend": self.backend,
            "eval_seconds": elapsed, "n_points": flat.size, "n_evaluated_now": self.computed,
            "n_failed": int(np.count_nonzero(np.isnan(flat))), "n_pending": 0, "versions": package_versions(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **(metadata or {}),
        }
        return Landscape(values=flat.reshape(alpha.size, beta.size), alpha=alpha, beta=beta, plane=self.plane,
                         sense=self.objective.sense, label=self.objective.label, objective=self.obj_meta,
                         metadata=meta, diagnostics=self.grid_stats.finish((alpha.size, beta.size), where=store_dir))


def evaluate(
    objective: Objective,
    plane: Plane,
    extent: float | tuple[float, float] = 1.0,
    resolution: int | tuple[int, int] = 51,
    *,
    batch_size: int = 1024,
    chunk_dir: str | os.PathLike | None = None,
    backend: str = "inprocess",
    workers: int | None = None,
    progress: bool = False,
    metadata: dict[str, Any] | None = None,
) -> Landscape:
    """Evaluate ``objective`` on a ``resolution`` grid of half-width ``extent`` over ``plane``.

    Points go to the objective ``batch_size`` at a time (one chunk = one batch). With ``chunk_dir``, every
    finished chunk is kept there (:class:`~landscape_gym.grid.chunk_store.ChunkStore`: atomic files with checksums,
    a ``manifest.json`` fingerprinting the plane, grid and objective, an advisory lock): calling again with the
    same arguments loads the finished chunks and evaluates only the rest; processes running the same landscape on
    one folder share its chunks; a different landscape there is refused. A write the file system refuses (a full
    disk, a read-only folder) raises :class:`~landscape_gym.common.atomic_files.WriteError`, an ``OSError`` naming the
    file and the chunk, and leaves only whole, checked chunks; a complete store in a folder that cannot be written is
    read without being written (a finished landscape on a read-only file system loads). Non-finite objective values are
    stored as NaN. Every argument (``chunk_dir``: a non-empty path; ``metadata``: a dict; ``progress``: a bool) is
    checked before any work starts.

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> f = IllConditionedQuadratic(dim=10, k=1, eps=0.0)
        >>> ls = evaluate(f, random_plane(f.center, seed=0), extent=1.0, resolution=5)
        >>> ls.values.shape, ls.center_value
        ((5, 5), 0.0)
    """
    check_objective_and_plane(objective, plane)
    batch_size = check_int(batch_size, "batch_size", low=1)
    backend = check_choice(backend, "backend", BACKENDS)
    workers = check_int(workers, "workers", low=1, optional=True)
    store_dir = check_path(chunk_dir, "chunk_dir", optional=True, what="folder")
    progress = check_bool(progress, "progress")
    metadata = check_mapping(metadata, "metadata")
    alpha, beta = grid_coordinates(extent, resolution)
    _check_grid_fits(plane, alpha, beta, batch_size)
    grid = _GridRun(objective, plane, alpha, beta, batch_size, backend, workers)
    bar = _progress_bar(len(grid.starts), f"landscape {objective.name}") if progress else None
    t0 = time.perf_counter()
    try:
        grid.fill(store_dir, bar)
    finally:
        if bar is not None:
            bar.close()
    return grid.landscape(time.perf_counter() - t0, metadata, store_dir)
