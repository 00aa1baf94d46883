"""Landscape logging for the trajectory CMA-ES driver: a hook for ``run_cmaes(..., hooks=[...])``.

Holds:

- :class:`CMAESLandscapeHook`: called with the driver's ``GenerationState`` after every generation; every
  ``every_generations`` it slices ``state.objective`` around ``state.mean`` and writes the slice to TensorBoard
  with the tag layout of :class:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter` (the same as
  the SB3 callback's), and saves each slice in a snapshot folder like the SB3 callback's,
  ``<save_dir>/generation-<n>/``: ``snapshot.json`` (the generation, the step, the objective's description and the
  hook's settings), ``center.npy`` (the mean), ``plane.npz``/``.json`` (the plane and grid exactly as logged) and
  ``landscape.npz``/``.json``; ``landscape-gym-slice <save_dir>/generation-<n>`` slices it again on that plane.
  Each slice's center is named ``"cmaes_mean"`` (``metadata["center"]``: its figures mark the CMA-ES mean).
- :data:`PLANES`, :data:`EXTENT_UNITS`, :data:`STEPS`: the choices of its ``plane``, ``extent_unit`` and ``step``.

The plane is either a random plane drawn once per run (``plane="random"``, seeded, so slices at different
generations share their axes), the two leading eigenvectors of the current search covariance
(``plane="covariance"``, ``state.principal_axes(2)``: the directions CMA-ES has learned to search along; they
turn as the covariance adapts, so those slices do not share axes), or the two extreme eigenvectors of the
objective's Hessian at the mean (``plane="hessian"``, :func:`~landscape_gym.analysis.curvature.hessian_plane`: the
highest- and lowest-curvature directions, along which the slice shows the full condition number; its
eigenvalues and κ are logged with the slice). With ``extent_unit="sigma"`` the half-width is
``extent × state.sigma`` (follows the search distribution as it shrinks), with ``"absolute"`` it is fixed.

Opt-in analytics: ``health`` (names of :data:`~landscape_gym.analysis.health.PROBES`) adds
:func:`~landscape_gym.analysis.health.probe_health`'s numbers at the mean to every slice's scalars; ``path=True`` keeps
the mean of every generation and, at :meth:`CMAESLandscapeHook.close`, slices the path's PCA plane and a random plane
with the path drawn on them and the line from the first to the final mean
(:func:`~landscape_gym.runs.path_slice.analyze_path`: ``path.npz``, ``path_pca.*``, ``path_random.*``, ``path_line.*``
under ``save_dir``, the images ``landscape/path``, ``landscape/path_random``, ``landscape/path_line``).

The optimization is not changed: the hook evaluates on the objective's own env copies, restores the global random
streams (torch, numpy, python) and the objective's ``simulated_steps`` counter (so the driver's step budget
counts only optimization steps): every slice goes through :func:`landscape_gym.grid.slicing.take_slice`, and the hook
reads only plain fields of the state; the Hessian planes, the probes and the path's slices run under
:func:`~landscape_gym.grid.slicing.uncounted` too. It never stops the run either: a slice that raises is counted, warned
about once, written to TensorBoard (``landscape/errors``, ``landscape/skipped``, the error as a
``landscape/error`` text: :class:`~landscape_gym.callbacks.faults.SliceFaults`) and skipped, unless
``on_error="raise"``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.analysis.health import check_probes
from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.common.triggers import EveryN
from landscape_gym.common.validation import check_bool, check_choice, check_int, check_number, check_seed
from landscape_gym.grid.planes import NORMALIZATIONS, Plane
from landscape_gym.grid.slicing import check_grid, take_slice
from landscape_gym.plotting.color_scale import DEFAULT_COLOR_LIMITS

from .faults import SliceFaults, write_run_animation
from .path_recorder import PathRecorder
from .run_folder import FOLDER_IN_USE, FolderOwner, check_folder, claim_folder
from .slice_spec import check_hessian_options, save_plane_record, slice_analytics
from .snapshot import cmaes_snapshot_document, save_cmaes_snapshot
from .tensorboard import LandscapeTensorBoardWriter

__all__ = ["EXTENT_UNITS", "PLANES", "STEPS", "CMAESLandscapeHook"]

PLANES: tuple[str, ...] = ("random", "covariance", "hessian")
EXTENT_UNITS: tuple[str, ...] = ("absolute", "sigma")
STEPS: tuple[str, ...] = ("generation", "evaluations", "simulated_steps")
_STEP_LABELS = {"generation": "generation", "evaluations": "evaluations", "simulated_steps": "simulated steps"}
# A flat parameter vector has no filters or layers to normalize by.
FLAT_NORMALIZATIONS: tuple[str, ...] = tuple(n for n in NORMALIZATIONS if n not in ("filter", "layer"))


class CMAESLandscapeHook:
    """Log a slice around the CMA-ES mean every ``every_generations`` generations.

    Args:
        log_dir: TensorBoard folder (ignored when ``writer`` is given).
        writer: a :class:`LandscapeTensorBoardWriter` to share.
        every_generations: cadence in generations (> 0; default 10); generation 1 is always logged, then every
            multiple (:class:`~landscape_gym.common.triggers.EveryN` with ``first=True``, in :attr:`trigger`).
        every_steps: the cadence counted in ``step`` instead (e.g. ``step="simulated_steps"``: a slice each time
            the simulated steps reach or cross a multiple, as the SB3 callback counts timesteps); the first
            generation is always logged. Give this or ``every_generations``, not both.
        resolution: grid points per axis (>= 3), an int or a pair.
        extent: half-width of the grid, in ``extent_unit``.
        extent_unit: ``"absolute"`` (plane units) or ``"sigma"`` (multiples of the current step size).
        plane: ``"random"`` (drawn once, with ``normalization``), ``"covariance"`` (the two leading covariance
            eigenvectors of each generation) or ``"hessian"`` (the two extreme Hessian eigenvectors at each
            generation's mean, :func:`~landscape_gym.analysis.curvature.hessian_plane`; ``hessian_eigenvalue_u``,
            ``hessian_eigenvalue_v`` and ``hessian_kappa`` are logged with the slice). Its cost: Hessian-vector
            products by finite differences of ``4d + 2`` points each (autograd for a TorchObjective); for
            ``d <= 40`` the whole Hessian in one batch of ``4d² + 2`` points, beyond that about 40 Lanczos products
            (one objective call each), plus one batched check of the two eigenvectors.
        hessian_options: keyword arguments of :func:`~landscape_gym.analysis.curvature.hessian_plane` (``pair``,
            ``method``, ``step``, ``solver``, ``tol``, ...) with ``plane="hessian"``; default ``{}``.
        health: probes of :data:`~landscape_gym.analysis.health.PROBES` (``"gradient_line"``, ``"curvature"``) run at
            the mean of every slice, their numbers (:func:`~landscape_gym.analysis.health.probe_health`) logged as the
            slice's scalars; they evaluate the objective again (see its cost there); default none.
        path: keep the mean of every generation and analyse the path at :meth:`close`
            (:func:`~landscape_gym.runs.path_slice.analyze_path`, result in :attr:`path_report`).
        normalization: of the random plane (``"unit"`` by default: trajectory parameters have no filters).
        seed: seed of the random plane.
        step: the TensorBoard step of a slice: ``"generation"``, ``"evaluations"`` or ``"simulated_steps"``.
        save_dir: where each slice's snapshot folder goes (``generation-<n>/``, see above); default
            ``<log_dir>/landscapes``.
        max_eval_seconds: hard cap on one slice; points not started by then are NaN (the center is kept).
        batch_size: points per objective call (default: one grid row).
        on_error: ``"warn"`` (a slice that raises is logged and skipped, the run goes on) or ``"raise"``.
        color_limits: the colour scale of the images when the hook makes its writer: ``"running"`` (default: one
            scale for the run, the union of the ranges so far), ``"first"``, ``(lo, hi)`` or ``None`` (each image its
            own range); a shared ``writer`` brings its own.
        folder_in_use: when the hook makes its writer on ``log_dir`` and another live run owns that folder:
            ``"raise"`` (default: :class:`~landscape_gym.callbacks.run_folder.FolderInUseError` naming the folder
            and the holder's host and pid) or ``"subfolder"`` (the first free ``run-<k>`` sub-folder, k = 2, 3, ...).
            The folder is owned from here to :meth:`close`; a run that ended or was killed holds nothing. (A shared
            ``writer`` is its maker's to own.)
        verbose: 1 prints every failed slice (the warning comes once).

    Example:
        >>> import tempfile, numpy as np
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.cmaes import run_cmaes
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     hook = CMAESLandscapeHook(d, every_generations=5, resolution=5)
        ...     _ = run_cmaes(f, sigma0=0.5, x0=np.ones(4), popsize=8, max_generations=10, hooks=[hook],
        ...                   progress=False)
        ...     hook.close()
        ...     hook.logged
        [1, 5, 10]
    """

    def __init__(
        self,
        log_dir: str | os.PathLike | None = None,
        *,
        writer: LandscapeTensorBoardWriter | None = None,
        every_generations: int | None = None,
        every_steps: int | None = None,
        resolution: int | tuple[int, int] = 11,
        extent: float | tuple[float, float] = 1.0,
        extent_unit: str = "absolute",
        plane: str = "random",
        hessian_options: dict[str, Any] | None = None,
        health: tuple[str, ...] | list[str] | str = (),
        path: bool = False,
        normalization: str = "unit",
        seed: int = 0,
        step: str = "generation",
        save_dir: str | os.PathLike | None = None,
        max_eval_seconds: float | None = None,
        batch_size: int | None = None,
        on_error: str = "warn",
        color_limits: str | tuple[float, float] | None = DEFAULT_COLOR_LIMITS,
        folder_in_use: str = "raise",
        verbose: int = 0,
    ) -> None:
        # Boolean and path arguments by name, before any work.
        self.keep_path = check_bool(path, "path")
        log_dir = check_folder(log_dir, "log_dir")
        save_dir = check_folder(save_dir, "save_dir")
        self.folder_in_use = check_choice(folder_in_use, "folder_in_use", FOLDER_IN_USE)
        if every_generations is not None and every_steps is not None:
            raise ValueError("give `every_generations` or `every_steps`, not both (they are two counts of one cadence)")
        self.every_steps = check_int(every_steps, "every_steps", low=1, optional=True)
        self.every_generations = check_int(10 if every_generations is None else every_generations,
                                           "every_generations", low=1)
        self.resolution = check_grid(resolution, extent)
        self.extent = extent
        self.extent_unit = check_choice(extent_unit, "extent_unit", EXTENT_UNITS)
        self.plane_kind = check_choice(plane, "plane", PLANES)
        self.hessian_options = check_hessian_options(hessian_options, self.plane_kind)
        self.health = check_probes(health, "health")
        try:
            self.normalization = check_choice(normalization, "normalization", FLAT_NORMALIZATIONS)
        except ValueError as err:
            raise ValueError(f"{err} (a flat parameter vector has no filters)") from None
        self.seed = check_seed(seed)
        self.step = check_choice(step, "step", STEPS)
        self.max_eval_seconds = check_number(max_eval_seconds, "max_eval_seconds", low=0, low_open=True,
                                             optional=True)
        self.batch_size = check_int(batch_size, "batch_size", low=1, optional=True)
        self.faults = SliceFaults("CMAESLandscapeHook", on_error=on_error, verbose=verbose, writer=lambda: self.writer)
        """Failed slices (counts, messages; each also written to TensorBoard)."""
        self.owner: FolderOwner | None = None
        """The claim on ``log_dir`` while the hook runs (its own writer only); given back at :meth:`close`."""
        writer = self._own_writer(log_dir, color_limits) if writer is None else self._shared(writer, color_limits)
        self.writer = writer
        self.save_dir = Path(save_dir) if save_dir is not None else Path(writer.log_dir) / "landscapes"
        self.trigger = EveryN(self.every_steps or self.every_generations, first=True)
        """When a generation gets a slice (counted in generations, or in ``step`` with ``every_steps``)."""
        self.plane: Plane | None = None
        self.logged: list[int] = []
        """Generations sliced so far."""
        self.landscapes: list[Path] = []
        """Saved landscape files, in order."""
        self.path = PathRecorder(1)
        """The mean of every generation seen and its step (per ``step``), kept with ``path=True``
        (:class:`~landscape_gym.callbacks.path_recorder.PathRecorder`, as the SB3 callback's path)."""
        self.objective: Any = None
        """The objective of the last state seen: the path is sliced on it at :meth:`close`."""
        self._recorded: int | None = None  # the generation recorded last
        self._path_done = False  # close() analysed the path

    def _own_writer(self, log_dir: Path | None, color_limits: Any) -> LandscapeTensorBoardWriter:
        """The hook's own TensorBoard writer in ``log_dir``, which the hook claims while it runs."""
        if log_dir is None:
            raise ValueError("give `log_dir` (a TensorBoard folder) or `writer`")
        self.owner = claim_folder(log_dir, "CMAESLandscapeHook", self.folder_in_use)
        try:
            writer = LandscapeTensorBoardWriter(self.owner.folder, color_limits=color_limits)
        except BaseException:
            self.owner.release()
            raise
        self._owned = True
        return writer

    def _shared(self, writer: LandscapeTensorBoardWriter, color_limits: Any) -> LandscapeTensorBoardWriter:
        """A writer shared with its owner, which keeps its own colour scale."""
        if color_limits != DEFAULT_COLOR_LIMITS:
            raise ValueError("`color_limits` is for the hook's own writer; a shared `writer` has its own")
        self._owned = False
        return writer

    snapshots = property(lambda self: self.path.snapshots, doc="With ``path=True``: the mean of every generation "
                         "seen (copies), in order.")
    snapshot_steps = property(lambda self: self.path.steps, doc="The step (per ``step``) of each of :attr:`snapshots`.")
    path_report = property(lambda self: self.path.report, doc="What :meth:`close` made of the path (``path=True``); "
                           "None before, or when it failed.")

    def state_dict(self) -> dict[str, Any]:
        """What a new hook resuming this run needs, as plain picklable data: the random plane (drawn at the first
        slice), where the cadence is due next, the generations sliced, their landscape files and the path so far."""
        plane = None if self.plane is None else dataclasses.asdict(self.plane)
        return {"plane": plane, "next_at": self.trigger.next_at, "logged": list(self.logged),
                "landscapes": [str(p) for p in self.landscapes], **self.path.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Go on from :meth:`state_dict` (also from a checkpoint of earlier versions, which held the plane itself
        and the path as ``snapshots``/``snapshot_steps``)."""
        plane = state.get("plane")
        self.plane = Plane(**plane) if isinstance(plane, dict) else plane
        self.logged = [int(g) for g in state.get("logged", [])]
        self.landscapes = [Path(p) for p in state.get("landscapes", [])]
        if state.get("next_at") is not None:
            self.trigger.next_at = int(state["next_at"])
        elif self.logged and self.every_steps is None:  # the earlier layout: on after the last slice's generation
            self.trigger.resume(self.logged[-1])
        if "snapshots" in state:  # the earlier layout
            state = {"path_snapshots": state["snapshots"], "path_steps": state.get("snapshot_steps", [])}
        self.path.load_state_dict(state)

    def __call__(self, state: Any) -> None:
        """Slice around ``state.mean`` when due; never stops the run (returns None) unless ``on_error="raise"``."""
        generation = int(state.generation)
        self.record(state)
        if not self.trigger.due(generation if self.every_steps is None else self._step(state)):
            return None
        try:
            self._slice(state, generation)
        except Exception as err:  # logged (or raised again with on_error="raise"); the run goes on
            self.faults.error(self._step(state), err)
        return None

    def record(self, state: Any) -> None:
        """Keep the objective and, with ``path=True``, a copy of ``state.mean`` and its step (once per generation).

        :meth:`__call__` does it at every generation; a driver that calls the hook only when a slice is due calls
        this at the other generations, so the path holds every generation.
        """
        self.objective = state.objective
        generation = int(state.generation)
        if not self.keep_path or generation == self._recorded:
            return
        self._recorded = generation
        self.path.add(self._step(state), state.mean)

    def _slice(self, state: Any, generation: int) -> None:
        center = np.asarray(state.mean, dtype=np.float64).copy()
        plane, scalars = slice_analytics(state.objective, center, hessian=self.plane_kind == "hessian",
                                         plane_at=lambda c: self._plane(state, c),
                                         hessian_options=self.hessian_options, health=self.health)
        scalars["sigma"] = float(state.sigma)
        extent, step, run = self._extent(state), self._step(state), f"CMA-ES {state.objective.name}"
        folder = self.save_dir / f"generation-{generation:06d}"
        simulated = getattr(state, "simulated_steps", None)
        save_cmaes_snapshot(folder, center, cmaes_snapshot_document(
            state.objective, generation=generation, step=step, step_kind=self.step,
            evaluations=int(state.evaluations), sigma=float(state.sigma),
            simulated_steps=None if simulated is None else int(simulated), settings=self._settings()))
        save_plane_record(folder, plane, extent=extent, resolution=self.resolution, step=step, run=run,
                          extra={"generation": generation, "plane_setting": self.plane_kind,
                                 "extent_unit": self.extent_unit})
        result = take_slice(
            state.objective, plane, extent=extent, resolution=self.resolution,
            batch_size=self.batch_size or self.resolution[1], max_eval_seconds=self.max_eval_seconds,
            metadata={"generation": generation, "sigma": float(state.sigma), "evaluations": int(state.evaluations),
                      "plane_kind": self.plane_kind, "run": run, "step": step, **scalars},
            save_to=folder / "landscape", sink=self.writer, step=step,
            title=f"CMA-ES {state.objective.name}, generation {generation}",
            extra_scalars=scalars, center_name="cmaes_mean",
        )
        self.logged.append(generation)
        assert result.path is not None  # save_to was given
        self.landscapes.append(result.path)

    def _settings(self) -> dict[str, Any]:
        """The hook's slice settings (``snapshot.json``'s ``landscape``)."""
        res = [int(r) for r in self.resolution]
        extent = [float(e) for e in self.extent] if isinstance(self.extent, list | tuple) else float(self.extent)
        return {"resolution": res, "extent": extent, "extent_unit": self.extent_unit, "plane": self.plane_kind,
                "normalization": self.normalization, "seed": self.seed, "step": self.step,
                "health": list(self.health), "hessian_options": dict(self.hessian_options),
                "batch_size": self.batch_size}

    def _plane(self, state: Any, center: np.ndarray) -> Plane:
        """A random or covariance plane through ``center`` (Hessian planes: :func:`slice_analytics`)."""
        if self.plane_kind == "covariance":
            axes = np.asarray(state.principal_axes(2), dtype=np.float64)
            if axes.shape != (center.size, 2):
                raise RuntimeError(f"principal_axes(2) returned shape {axes.shape}, expected ({center.size}, 2)")
            return make_plane("covariance", center, axes=axes, info={"generation": int(state.generation)})
        if self.plane is None:  # drawn once, at the first slice
            self.plane = make_plane("random", center, seed=self.seed, normalization=self.normalization)
        return self.plane.at(center)

    def _extent(self, state: Any) -> Any:
        if self.extent_unit == "absolute":
            return self.extent
        sigma = float(state.sigma)
        if not (math.isfinite(sigma) and sigma > 0):
            raise RuntimeError(f"extent_unit='sigma' needs a finite sigma > 0; the state has {sigma}")
        if isinstance(self.extent, list | tuple):
            return tuple(float(e) * sigma for e in self.extent)
        return float(self.extent) * sigma

    def _step(self, state: Any) -> int:
        return int(getattr(state, self.step))

    def close(self) -> None:
        """With ``path=True``, analyse the path (once; an error in it is counted and logged like a failed slice);
        then flush the writer (and close it if the hook made it), and write the run's animation
        (``<save_dir>/landscapes.gif``, every slice on one colour scale; an error in it is a warning)."""
        try:
            if self.keep_path and not self._path_done and self.snapshots:
                self._path_done = True
                self.path.analyze(self.objective, self.save_dir, self.faults, step_label=_STEP_LABELS[self.step],
                                  plane=self.plane if self.plane_kind == "random" else None,
                                  resolution=self.resolution, sink=self.writer,
                                  title=f"CMA-ES {getattr(self.objective, 'name', '')}",
                                  center_name="final CMA-ES mean", max_eval_seconds=self.max_eval_seconds,
                                  seed=self.seed)
        finally:
            try:
                if self._owned:
                    self.writer.close()
                else:
                    self.writer.flush()
                if self.landscapes:
                    write_run_animation("CMAESLandscapeHook", self.save_dir)
            finally:
                if self.owner is not None:
                    self.owner.release()
