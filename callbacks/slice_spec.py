"""A run's slice settings and one snapshot to slice: the same code in the training process and in the worker.

Holds:

- :data:`DIRECTIONS`: the planes a run's slices can lie on (``"random"``, drawn once; ``"hessian"``, found at
  every snapshot).
- :class:`SliceSpec`: a run's fixed slice settings (the plane drawn once, the grid, the time budget, the health
  probes) and :meth:`~SliceSpec.take`, one snapshot's slice through :func:`landscape_gym.grid.slicing.take_slice`: the
  same code in the training process (``mode="sync"``) and in the worker (``mode="async"``).
- :class:`SliceJob`: one snapshot to slice, as plain data (the step, the objective's ``snapshot_state()``, the
  folder, the title).
- :func:`save_plane_record`, :func:`load_plane_record`, :class:`PlaneRecord`: the plane of a snapshot's slice
  exactly as it was logged, ``<folder>/plane.npz`` (``center``, ``u``, ``v``, ``alpha``, ``beta``, float64) and
  ``plane.json`` (the plane's kind, seed, normalization and info, the extent and grid, the run and the step),
  written before the slice is evaluated; ``landscape-gym-slice`` slices a snapshot on it again. A snapshot folder
  written before these files existed gives its plane from its ``landscape.npz``.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.common.atomic_files import atomic_write_files, npz_bytes
from landscape_gym.common.threads import isolated_global_state
from landscape_gym.grid.landscape import grid_coordinates
from landscape_gym.grid.planes import Plane
from landscape_gym.grid.slicing import LandscapeSink, Slice, take_slice, uncounted

__all__ = ["DIRECTIONS", "PLANE_FORMAT", "PlaneRecord", "SliceJob", "SliceSpec", "check_hessian_options",
           "load_plane_record", "save_plane_record", "slice_analytics"]

PLANE_FORMAT = 1
"""The version of ``plane.json``'s layout."""

DIRECTIONS: tuple[str, ...] = ("random", "hessian")
"""``"random"``: one seeded random plane per run, moved to each snapshot (slices share their axes);
``"hessian"``: at each snapshot the plane of the two extreme Hessian eigenvectors there
(:func:`landscape_gym.analysis.curvature.hessian_plane`), which turns as training goes on."""


def check_hessian_options(options: Any, plane: str, hessian: str = "hessian") -> dict[str, Any]:
    """``hessian_options`` as a dict of :func:`~landscape_gym.analysis.curvature.hessian_plane`'s keyword arguments
    (``{}`` for None), given only where the plane is ``hessian`` (``ValueError`` naming the argument otherwise).

    >>> check_hessian_options({"maxiter": 5}, "hessian"), check_hessian_options(None, "random")
    ({'maxiter': 5}, {})
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping) or not all(isinstance(k, str) for k in options):
        raise ValueError(f"`hessian_options` should be a dict of hessian_plane's keyword arguments or None. "
                         f"Received {options!r}")
    if plane != hessian:
        raise ValueError(f"`hessian_options` is for Hessian planes ({hessian!r}); the plane is {plane!r}")
    for name in ("k", "which"):
        if name in options:
            raise ValueError(f"`hessian_options` may not set {name!r}: the plane takes the two eigenpairs `pair` says")
    return dict(options)


def slice_analytics(objective: Any, center: np.ndarray, *, hessian: bool, plane_at: Callable[[np.ndarray], Plane],
                    hessian_options: dict[str, Any], health: tuple[str, ...]) -> tuple[Plane, dict[str, float]]:
    """The plane of a slice around ``center`` and the scalars found on the way, for the SB3 callback and the CMA-ES
    hook alike: with ``hessian`` the plane of the two extreme Hessian eigenvectors there
    (:func:`~landscape_gym.analysis.curvature.hessian_plane` with ``hessian_options``) and its eigenvalues and κ, else
    ``plane_at(center)``; the ``health`` probes' numbers (:func:`~landscape_gym.analysis.health.probe_health`); and
    ``analytics_seconds`` (their time, which ``max_eval_seconds``, a cap on the grid, does not cover) when there is
    any of them. The global random streams are left as they were and the evaluations do not count in
    ``simulated_steps``."""
    from landscape_gym.analysis.health import hessian_health, probe_health

    scalars: dict[str, float] = {}
    t0 = time.perf_counter()
    with isolated_global_state(), uncounted(objective):
        if hessian:
            plane = make_plane("hessian", center, objective=objective, hessian_options=hessian_options)
            scalars.update(hessian_health(plane))
        else:
            plane = plane_at(center)
        if health:
            scalars.update(probe_health(objective, center, probes=health))
    if scalars:
        scalars["analytics_seconds"] = time.perf_counter() - t0
    return plane, scalars


@dataclass(frozen=True)
class SliceJob:
    """One snapshot to slice: plain data, cheap to send."""

    step: int
    """Training step of the snapshot (the TensorBoard step)."""
    state: dict[str, Any]
    """The objective's ``snapshot_state()``: the center and what else the evaluation needs."""
    folder: Path
    """The snapshot folder (``step-<N>/``); the landscape goes to ``folder / "landscape"``."""
    title: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SliceSpec:
    """The slice settings of one run, fixed when training starts."""

    plane: Plane
    """The plane drawn once, at the initial parameters."""
    extent: Any
    resolution: tuple[int, int]
    max_eval_seconds: float | None = None
    renormalize: bool = False
    """Normalize the seeded directions again at each center (else the plane is moved there)."""
    normalization: str = "filter"
    bias: str = "zero"
    seed: int = 0
    shapes: list[tuple[int, ...]] | None = None
    """Tensor shapes for filter and layer normalization (None otherwise)."""
    directions: str = "random"
    """One of :data:`DIRECTIONS`."""
    hessian_options: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of :func:`~landscape_gym.analysis.curvature.hessian_plane` (``directions="hessian"``)."""
    health: tuple[str, ...] = ()
    """The health probes of :func:`landscape_gym.analysis.health.probe_health` taken at each snapshot."""

    def plane_at(self, center: np.ndarray) -> Plane:
        """The plane of a slice around ``center``."""
        if self.renormalize:
            return make_plane("random", center, seed=self.seed, normalization=self.normalization, shapes=self.shapes,
                              bias=self.bias)
        return self.plane.at(center)

    def analytics(self, objective: Any, center: np.ndarray) -> tuple[Plane, dict[str, float]]:
        """:func:`slice_analytics` of this run's settings: the plane around ``center`` and the scalars on the way."""
        return slice_analytics(objective, center, hessian=self.directions == "hessian", plane_at=self.plane_at,
                               hessian_options=self.hessian_options, health=self.health)

    def take(self, objective: Any, job: SliceJob, sink: LandscapeSink | None) -> Slice:
        """A slice by :func:`~landscape_gym.grid.slicing.take_slice` of ``objective`` at ``job``'s snapshot on this
        run's plane there (:meth:`SliceSpec.analytics`: the random plane moved there, or the Hessian's); the
        objective already evaluates around the snapshot. Saved with its plane record and handed to ``sink``."""
        plane, scalars = self.analytics(objective, np.asarray(job.state["center"], dtype=np.float64))
        save_plane_record(job.folder, plane, extent=self.extent, resolution=self.resolution, step=job.step,
                          run=str(job.metadata.get("run", "")), extra={"directions": self.directions,
                                                                     "renormalize": self.renormalize})
        return take_slice(
            objective, plane, extent=self.extent, resolution=self.resolution, batch_size=self.resolution[1],
            max_eval_seconds=self.max_eval_seconds, metadata={**job.metadata, "plane_kind": plane.kind},
            save_to=job.folder / "landscape", sink=sink, step=job.step, title=job.title, extra_scalars=scalars,
        )




@dataclass(frozen=True)
class PlaneRecord:
    """The plane of one logged slice and its grid, as the snapshot folder keeps it."""

    plane: Plane
    """Center, directions and how they were made, exactly as logged (float64)."""
    extent: tuple[float, float]
    """Half-widths of the logged grid along ``u`` and ``v``."""
    resolution: tuple[int, int]
    """Grid points of the logged grid along ``u`` and ``v``."""
    step: int | None = None
    """The step of the logged slice (SB3 timesteps; CMA-ES: the TensorBoard step of the hook)."""
    run: str = ""
    """The run in words (``"PPO HalfCheetah-v5"``, ``"CMA-ES trajectory:..."``); empty where unknown."""
    source: str = "plane.npz"
    """Where it was read: ``"plane.npz"``, or ``"landscape.npz"`` (a snapshot folder of an earlier version)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """What else ``plane.json`` says (``directions``, ``generation``, ...)."""

    @property
    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The logged grid's coordinates along ``u`` and ``v``."""
        return grid_coordinates(self.extent, self.resolution)


def _pair(value: Any) -> tuple[Any, Any]:
    return (value[0], value[1]) if isinstance(value, list | tuple) else (value, value)


def save_plane_record(folder: str | os.PathLike, plane: Plane, *, extent: Any, resolution: Any, step: int,
                      run: str = "", extra: dict[str, Any] | None = None) -> Path:
    """Write ``<folder>/plane.npz`` and ``plane.json`` (both or neither): ``plane`` and the grid of ``extent`` and
    ``resolution`` (:func:`~landscape_gym.grid.landscape.grid_coordinates`) at ``step`` of ``run``; returns the
    ``.npz``.

    Example:
        >>> import tempfile
        >>> from landscape_gym.grid.planes import random_plane
        >>> p = random_plane(np.ones(3), seed=4)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = save_plane_record(d, p, extent=0.5, resolution=(5, 7), step=12, run="PPO Pendulum-v1")
        ...     rec = load_plane_record(d)
        >>> bool(np.array_equal(rec.plane.u, p.u)), rec.extent, rec.resolution, rec.step, rec.plane.seed
        (True, (0.5, 0.5), (5, 7), 12, 4)
    """
    folder = Path(folder)
    alpha, beta = grid_coordinates(extent, resolution)
    doc = {"format": PLANE_FORMAT, **plane.to_dict(), "extent": [float(e) for e in _pair(extent)],
           "resolution": [int(alpha.size), int(beta.size)], "step": int(step), "run": str(run),
           **(extra or {})}
    arrays = npz_bytes(center=np.asarray(plane.center, dtype=np.float64), u=np.asarray(plane.u, dtype=np.float64),
                       v=np.asarray(plane.v, dtype=np.float64), alpha=alpha, beta=beta)
    # default=repr: a Hessian plane's info may hold a numpy scalar or an object; it is named rather than failing
    text = json.dumps(doc, indent=2, default=lambda o: o.tolist() if hasattr(o, "tolist") else repr(o)).encode()
    atomic_write_files([(folder / "plane.npz", arrays, "the logged plane plane.npz"),
                        (folder / "plane.json", text, "the logged plane's description plane.json")])
    return folder / "plane.npz"


def _read_plane_files(folder: Path) -> PlaneRecord:
    npz, js = folder / "plane.npz", folder / "plane.json"
    try:
        doc = json.loads(js.read_text())
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k], dtype=np.float64) for k in ("center", "u", "v")}
    except Exception as err:  # a torn or foreign file: named, whatever numpy or json raised
        raise ValueError(f"{npz} / {js.name} cannot be read as a logged plane ({type(err).__name__}: {err})") from None
    if not isinstance(doc, dict) or doc.get("format") != PLANE_FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"{js} should have format {PLANE_FORMAT}. Received {found!r}")
    known = {"format", "normalization", "seed", "kind", "info", "extent", "resolution", "step", "run"}
    try:
        plane = Plane(**arrays, normalization=doc["normalization"], seed=doc["seed"], kind=doc["kind"],
                      info=doc.get("info", {}))
        extent = tuple(float(e) for e in doc["extent"])
        resolution = tuple(int(r) for r in doc["resolution"])
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{npz} / {js.name} do not make a plane ({type(err).__name__}: {err})") from None
    return PlaneRecord(plane=plane, extent=(extent[0], extent[1]), resolution=(resolution[0], resolution[1]),
                       step=None if doc.get("step") is None else int(doc["step"]), run=str(doc.get("run", "")),
                       source="plane.npz", extra={k: v for k, v in doc.items() if k not in known})


def load_plane_record(folder: str | os.PathLike) -> PlaneRecord | None:
    """The logged plane of the snapshot folder ``folder``: its ``plane.npz``/``.json``, else (a folder written
    before them) the plane and grid of its ``landscape.npz``, else None. A file that cannot be read is a
    ``ValueError`` naming it."""
    folder = Path(folder)
    if (folder / "plane.npz").is_file() and (folder / "plane.json").is_file():
        return _read_plane_files(folder)
    if not (folder / "landscape.npz").is_file():
        return None
    from landscape_gym.grid.landscape import load_landscape

    ls = load_landscape(folder / "landscape")
    meta = ls.metadata
    step = meta.get("timesteps", meta.get("generation"))
    run = " ".join(str(meta[k]) for k in ("algorithm",) if k in meta)
    return PlaneRecord(plane=ls.plane, extent=(float(ls.alpha[-1]), float(ls.beta[-1])),
                       resolution=(int(ls.alpha.size), int(ls.beta.size)),
                       step=None if step is None else int(step), run=run, source="landscape.npz")
