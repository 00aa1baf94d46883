"""The slice of an optimizer's path plane, with the path projected on it: Li et al.'s trajectory plot, for any run.

Holds:

- :class:`PathSlice`: a path's slice (the :class:`~landscape_gym.grid.landscape.Landscape` over the plane, wide enough
  to hold the projected path) and the path's :class:`~landscape_gym.analysis.optimizer_path.PathProjection` on that
  plane.
- :func:`path_geometry`: the plane, the projection and the slice's half-widths of a path, nothing evaluated.
- :func:`slice_path`: the plane (the path's PCA plane through its final snapshot, a random one, or a plane of the
  caller's moved there), the extent that holds the path, the slice by :func:`~landscape_gym.grid.slicing.take_slice`
  (saved, time-budgeted, with its center named) and the projection.
- :func:`save_path_figure`: the two-panel figure of :func:`landscape_gym.plotting.path.path_figure` saved as PNG.
- :func:`save_path`, :func:`load_path`: the snapshots and their steps as ``path.npz``.
- :func:`analyze_path`: everything a run shows of its path at the end: the PCA and the random plane's slices with
  the path on them, the line from the first to the final snapshot with its cliffs, saved as files and handed to
  a sink (the TensorBoard writer's ``log_path``/``log_line``): :class:`PathReport`.
- :data:`PATH_FILES`: the names of those files.

The SB3 callback keeps the actor's parameters along training and the CMA-ES hook the mean of every generation;
both call :func:`analyze_path` at the end of training (``path=True``).

Example:
    >>> import tempfile
    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> f = IllConditionedQuadratic(dim=6, k=2, eps=0.1)
    >>> path = np.outer(np.linspace(1.0, 0.0, 8), np.ones(6)) + np.outer(np.sin(np.arange(8.0)), np.eye(6)[0]) * 0.1
    >>> ps = slice_path(f, path, resolution=5)
    >>> ps.landscape.values.shape, ps.plane.kind, bool(ps.projection.distance.max() < 1e-9)
    ((5, 5), 'pca', True)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from landscape_gym.analysis.lines import Line, interpolation_line
from landscape_gym.analysis.optimizer_path import PATH_PLANES, PathProjection, path_extent, path_plane, project_path
from landscape_gym.common.atomic_files import atomic_write_npz
from landscape_gym.common.validation import check_array, check_choice, check_number
from landscape_gym.grid.landscape import Landscape
from landscape_gym.grid.planes import Plane
from landscape_gym.grid.slicing import LandscapeSink, check_grid, take_slice, uncounted
from landscape_gym.objectives.base import Objective
from landscape_gym.runs.line_files import save_line, with_cliffs

if TYPE_CHECKING:
    import os

__all__ = ["PATH_FILES", "SINK_NAMES", "PathReport", "PathSink", "PathSlice", "analyze_path", "load_path",
           "path_geometry", "save_path", "save_path_figure", "slice_path"]

PATH_FILES: dict[str, str] = {"path": "path.npz", "pca": "path_pca", "random": "path_random", "line": "path_line"}
"""A run's path files: the snapshots (``path.npz``), per plane the slice's stem (``.npz``/``.json``/``.png``), and
the line's (``path_line.npz``/``.json``/``.png``)."""
SINK_NAMES: dict[str, str] = {"pca": "path", "random": "path_random", "line": "path_line"}
"""The image names a sink gets (the TensorBoard tags ``landscape/path``, ``landscape/path_random``,
``landscape/path_line``)."""


@dataclass(frozen=True)
class PathSlice:
    """A path's slice and its projection on the slice's plane."""

    landscape: Landscape
    """The slice over ``projection.plane``, centred on the final snapshot, holding the whole projected path."""
    projection: PathProjection
    """Every snapshot's plane coordinates and off-plane distance."""

    @property
    def plane(self) -> Plane:
        return self.landscape.plane


@runtime_checkable
class PathSink(Protocol):
    """Where :func:`analyze_path` hands its images (``LandscapeTensorBoardWriter`` is one)."""

    def log_path(self, path_slice: PathSlice, step: int, *, name: str = ..., title: str | None = ...) -> None: ...

    def log_line(self, line: Line, step: int, *, name: str = ..., title: str | None = ...) -> None: ...


def save_path(path_file: str | os.PathLike, snapshots: Any, steps: Any) -> Path:
    """Write the snapshots (n, d) and their steps (n,) to ``path_file`` (``.npz``, atomically)."""
    return atomic_write_npz(path_file, snapshots=np.asarray(snapshots, dtype=np.float64),
                            steps=np.asarray(steps, dtype=np.float64))


def load_path(path_file: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """The snapshots (n, d) and steps (n,) of :func:`save_path`'s file."""
    with np.load(Path(path_file)) as data:
        return np.array(data["snapshots"]), np.array(data["steps"])


def path_geometry(path: Any, dim: int, *, steps: Any = None, kind: str = "pca", plane: Plane | None = None,
                  margin: float = 0.15, seed: int = 0, normalization: str = "unit"
                  ) -> tuple[Plane, PathProjection, tuple[float, float]]:
    """The plane of :func:`slice_path` through the final snapshot, the path's projection on it and the slice's
    half-widths, without evaluating anything. ``ValueError`` where the path cannot be drawn on that plane (a PCA
    plane of fewer than 3 snapshots or of a path along one line, a path that never leaves the plane's center) or
    an argument is bad."""
    snapshots = check_array(path, "path", ndim=2)
    if snapshots.shape[1] != dim:
        raise ValueError(f"`path` should have shape (n, {dim}) (the objective's dim). Received {snapshots.shape}")
    kind = check_choice(kind, "kind", PATH_PLANES)
    margin = check_number(margin, "margin", low=0)
    if plane is not None:
        if not isinstance(plane, Plane) or plane.dim != dim:
            raise ValueError(f"`plane` should be a Plane of dim {dim}. Received {plane!r:.80}")
        plane = plane.at(snapshots[-1])
    else:
        plane = path_plane(snapshots, kind, seed=seed, normalization=normalization)
    projection = project_path(snapshots, plane, steps)
    return plane, projection, path_extent(projection, margin)


def slice_path(
    objective: Objective,
    path: Any,
    *,
    steps: Any = None,
    kind: str = "pca",
    plane: Plane | None = None,
    resolution: int | tuple[int, int] = 21,
    margin: float = 0.15,
    seed: int = 0,
    normalization: str = "unit",
    batch_size: int | None = None,
    max_eval_seconds: float | None = None,
    save_to: str | os.PathLike | None = None,
    sink: LandscapeSink | None = None,
    step: int | None = None,
    title: str | None = None,
    center_name: str | None = None,
    metadata: dict[str, Any] | None = None,
    progress: bool = False,
) -> PathSlice:
    """A slice by :func:`~landscape_gym.grid.slicing.take_slice` of ``objective`` on a plane through the final snapshot
    of ``path`` (n, d), and the path projected onto it.

    The plane: ``plane`` moved to the final snapshot when given (e.g. a run's own filter-normalized random plane),
    else :func:`~landscape_gym.analysis.optimizer_path.path_plane` of ``kind`` (one of ``PATH_PLANES``: ``"pca"``, the
    path's two principal components, or ``"random"`` with ``seed`` and ``normalization``). The slice's half-widths
    are :func:`~landscape_gym.analysis.optimizer_path.path_extent` (``margin`` beyond the farthest projected snapshot,
    square). The rest goes to :func:`~landscape_gym.grid.slicing.take_slice` (``resolution``, ``batch_size``,
    ``max_eval_seconds``, ``save_to``, ``sink``/``step``/``title``, ``progress``); the landscape's metadata records
    ``path_plane`` (the plane's kind), the number of snapshots and the share of the path's variance the plane holds.
    ``center_name`` defaults to ``"final snapshot"``.
    """
    if not isinstance(objective, Objective):
        raise TypeError(f"`objective` should be a landscape_gym Objective. Received {type(objective).__name__}")
    plane, projection, extent = path_geometry(path, objective.dim, steps=steps, kind=kind, plane=plane,
                                              margin=margin, seed=seed, normalization=normalization)
    resolution = check_grid(resolution, extent)
    meta = {**(metadata or {}), "path_plane": plane.kind, "path_snapshots": int(projection.n),
            "path_captured_variance": float(projection.captured_variance)}
    result = take_slice(objective, plane, extent=extent, resolution=resolution, batch_size=batch_size,
                        max_eval_seconds=max_eval_seconds, metadata=meta, save_to=save_to, sink=sink, step=step,
                        title=title, progress=progress, center_name=center_name or "final snapshot")
    return PathSlice(landscape=result.landscape, projection=projection)


def save_path_figure(path_slice: PathSlice, png: str | os.PathLike, title: str | None = None, *,
                     step_label: str = "snapshot") -> Path:
    """The path figure (:func:`~landscape_gym.plotting.path.path_figure`: the slice with the path, and the
    distances per snapshot against ``step_label``) saved at ``png``."""
    from landscape_gym.plotting import save_figure
    from landscape_gym.plotting.path import path_figure

    fig = path_figure(path_slice.landscape, path_slice.projection, title, step_label=step_label)
    out = Path(png)
    save_figure(fig, out)
    return out


@dataclass(frozen=True)
class PathReport:
    """What :func:`analyze_path` made of a path."""

    slices: dict[str, PathSlice]
    """By plane kind (``"pca"``, ``"random"``): the slices taken."""
    line: Line | None
    """The line from the first to the final snapshot (None with ``line=False`` or a path that never moved)."""
    files: list[Path]
    """Every file written, in order."""
    skipped: dict[str, str]
    """By plane kind or ``"line"``: why it was not made (too few snapshots, a path without two directions)."""


def analyze_path(objective: Objective, snapshots: Any, steps: Any, out_dir: str | os.PathLike, *,
                 plane: Plane | None = None, kinds: tuple[str, ...] = PATH_PLANES, resolution: Any = 21,
                 line: bool = True, line_points: int = 51, sink: PathSink | None = None, step: int | None = None,
                 title: str = "", step_label: str = "snapshot", center_name: str | None = None,
                 max_eval_seconds: float | None = None, seed: int = 0, progress: bool = False) -> PathReport:
    """The path's files and images at the end of a run: ``path.npz``, a slice per plane of ``kinds`` with the path
    on it (:func:`slice_path`, saved as ``path_<kind>.npz``/``.json``/``.png``; ``"random"`` uses ``plane`` when
    given, e.g. the run's own filter-normalized plane, else one seeded by ``seed``), and with ``line`` the
    ``line_points``-point line from the first to the final snapshot with its cliffs
    (``path_line.npz``/``.json``/``.png``, :func:`landscape_gym.runs.line_files.save_line`). ``center_name`` says what
    the final snapshot is (``"trained policy"``, ``"final CMA-ES mean"``): the slices' star and the line's end
    are named by it (default "final snapshot").

    Each is also handed to ``sink`` at ``step`` (``log_path``/``log_line`` under :data:`SINK_NAMES`). A plane that
    cannot hold the path (a PCA plane of fewer than 3 snapshots, or of a path along one line) is skipped and the
    reason kept in :attr:`PathReport.skipped`. The objective's ``simulated_steps`` counter is left as it was.
    """
    snapshots = check_array(snapshots, "snapshots", ndim=2)
    kinds = tuple(check_choice(k, "kinds", PATH_PLANES) for k in kinds)
    out = Path(out_dir)
    files = [save_path(out / PATH_FILES["path"], snapshots, steps)]
    slices: dict[str, PathSlice] = {}
    skipped: dict[str, str] = {}
    head = f"{title}: " if title else ""
    with uncounted(objective):
        for kind in kinds:
            given = plane if kind == "random" else None
            try:  # only the geometry may refuse the path; an error of the evaluation is the caller's to log
                path_geometry(snapshots, objective.dim, steps=steps, kind=kind, plane=given, seed=seed)
            except ValueError as err:  # too few snapshots, a path along one line, a path that never moved
                skipped[kind] = str(err)
                continue
            ps = slice_path(objective, snapshots, steps=steps, kind=kind, plane=given, resolution=resolution,
                            seed=seed, save_to=out / PATH_FILES[kind], max_eval_seconds=max_eval_seconds,
                            center_name=center_name, progress=progress)
            slices[kind] = ps
            name = f"{head}path on its {'PCA' if kind == 'pca' else 'random'} plane"
            files += [out / f"{PATH_FILES[kind]}.npz",
                      save_path_figure(ps, out / f"{PATH_FILES[kind]}.png", name, step_label=step_label)]
            if sink is not None:
                sink.log_path(ps, int(step or 0), name=SINK_NAMES[kind], title=name)
        found = None
        if line and not np.array_equal(snapshots[0], snapshots[-1]):
            from landscape_gym.plotting.style import center_label

            end = center_label(None, center_name or "final snapshot")  # what the final snapshot is
            found = interpolation_line(objective, snapshots[0], snapshots[-1], n=line_points,
                                       names=("first snapshot", end))
            name = f"{head}first snapshot to {end}"
            found, cliffs = with_cliffs(found)  # find_cliffs' defaults: Sullivan et al.'s criteria
            files += list(save_line(found, cliffs, out / PATH_FILES["line"], name).values())
            if sink is not None:
                sink.log_line(found, int(step or 0), name=SINK_NAMES["line"], title=name)
        elif line:
            skipped["line"] = "the first and the final snapshot are the same point"
    return PathReport(slices=slices, line=found, files=files, skipped=skipped)
