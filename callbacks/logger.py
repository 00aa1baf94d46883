"""Landscapes from any training loop: a framework-free logger that slices the policy as it trains.

Holds:

- :class:`LandscapeLogger`: a plain loop calls ``logger.step(global_step, policy)`` once per iteration (or per
  environment step) with its step count and its torch module; every ``every_timesteps`` steps it snapshots the
  module, evaluates a 2D slice of the mean episode return around it
  (:class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective`, on its own evaluation env copies) along a
  plane drawn once per run, saves the parameter vector, a ``snapshot.json`` and the
  :class:`~landscape_gym.grid.landscape.Landscape` side by side, and writes image and scalars to TensorBoard
  (:class:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter`). ``logger.close()`` (or the end of a
  ``with`` block) takes the end slice, waits for the background worker, slices the optimizer's path
  (``path=True``) and writes the run's GIF.

The Stable-Baselines3 :class:`~landscape_gym.callbacks.LandscapeCallback` is a thin adapter over this class: it
attaches an :class:`~landscape_gym.objectives.policy.SB3PolicyObjective` of its model and calls the lifecycle
methods below from SB3's template methods. Any other framework can do the same:

1. :meth:`LandscapeLogger.attach`: the objective whose center follows training (anything with ``snapshot_state()``,
   ``dim``, ``shapes`` and ``env_id``: the torch and SB3 policy objectives), the TensorBoard run folder (or a
   ``SummaryWriter`` to share), and what names the run. :meth:`~LandscapeLogger.step` attaches by itself on its first
   call, from the module it is given.
2. :meth:`~LandscapeLogger.start` at a ``step``: the slices a checkpoint held in flight are queued again, first; the
   start slice is due (``at_start``, once per run); ``total_timesteps`` says where this stretch of training ends.
3. :meth:`~LandscapeLogger.observe` at every step count: a slice is due at every multiple of ``every_timesteps``
   reached or crossed (:class:`landscape_gym.common.triggers.EveryN`); one due at or after ``total_timesteps`` is left
   to the end slice, which takes it after the last update.
4. :meth:`~LandscapeLogger.end` at the last step: the end slice (``at_end``), unless a slice was due at that step or
   the policy is the last slice's; :meth:`~LandscapeLogger.finish` then waits for the worker, slices the path,
   closes the writer, writes the GIF and gives the folders back.

A due slice costs the training thread a copy of the parameters (``snapshot_state()``) and its files; the worker
process (``mode="async"``, :mod:`.runner`) evaluates, renders and writes. Training is never changed: the snapshot
runs inside :func:`landscape_gym.common.threads.isolated_global_state`, and ``tests/callbacks/test_logger.py`` trains a
plain PPO loop with and without the logger to the same parameters bit for bit.
"""

from __future__ import annotations

import dataclasses
import os
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from landscape_gym.analysis.health import check_probes
from landscape_gym.analysis.plane_kinds import make_plane
from landscape_gym.common.threads import isolated_global_state
from landscape_gym.common.triggers import EveryN
from landscape_gym.common.validation import check_bool, check_choice, check_int, check_number, check_seed, check_text
from landscape_gym.envs.factory import as_env_factory, build_env
from landscape_gym.grid.planes import BIAS_MODES, NORMALIZATIONS, Plane, normalization_shapes
from landscape_gym.grid.slicing import check_grid
from landscape_gym.plotting.color_scale import RunColorLimits
from landscape_gym.wrappers.determinism import require_determinism

from .background import state_digest
from .faults import LandscapeWarning, SliceFaults, write_run_animation
from .overhead import OverheadBudget
from .path_recorder import PathRecorder
from .run_folder import FOLDER_IN_USE, FolderOwner, check_folder, claim_folder, make_writer
from .runner import SliceRunner
from .settings import Analytics, Cadence, Execution, SliceSettings, Storage, accepts_groups
from .slice_spec import DIRECTIONS, SliceSpec, check_hessian_options
from .snapshot import logger_hparams, logger_settings, save_snapshot_job
from .tensorboard import LandscapeTensorBoardWriter

__all__ = ["LandscapeLogger"]


def _check_destinations(log_dir: Any, save_dir: Any, writer: Any) -> tuple[Path | None, Path | None, Any]:
    """``log_dir`` and ``save_dir`` as folders, and ``writer`` (a SummaryWriter) only without ``log_dir``."""
    log_folder, save_folder = check_folder(log_dir, "log_dir"), check_folder(save_dir, "save_dir")
    if writer is not None and log_dir is not None:
        raise ValueError("give `log_dir` or `writer`, not both (the writer's run folder is the landscapes' folder)")
    if writer is not None and not callable(getattr(writer, "get_logdir", None)):
        raise ValueError(f"`writer` should be None or a torch.utils.tensorboard.SummaryWriter. Received "
                         f"{type(writer).__name__}")
    return log_folder, save_folder, writer


class LandscapeLogger:
    """Log a 2D slice of the return landscape around a policy every ``every_timesteps`` steps of any training loop.

    Args:
        eval_env: an env id (made with ``env_kwargs``), an :class:`~landscape_gym.envs.factory.EnvFactory` or a
            factory of fresh envs, deterministic from a reset seed (checked here; else wrap it in
            :class:`landscape_gym.wrappers.DeterministicReset`). Never the training env.
        every_timesteps: cadence in the loop's step count (environment steps, > 0).
        log_dir: the TensorBoard run folder the landscapes go to (their own event file). Give this or ``writer``.
        writer: a ``torch.utils.tensorboard.SummaryWriter`` the loop already logs to: the landscapes share its
            event file and run folder.
        total_timesteps: where the loop stops, when known: a slice due at or after it is taken by :meth:`close`
            (after the last update), and a cadence that gives no slice before it is said once.
        output: what the module given to :meth:`step` returns (one of
            :data:`~landscape_gym.objectives.torch_policy.OUTPUTS`): ``"action"`` (default), ``"distribution"`` or
            ``"q_values"`` (the greedy argmax is the action).
        params: which of the module's parameters span the landscape: ``None`` (all) or names and module prefixes
            (``"actor"``: the actor of an actor-critic agent; see
            :class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective`).
        obs_transform: applied to the observations before the forward pass (e.g.
            :class:`~landscape_gym.objectives.torch_policy.FrozenObsNormalization`).
        algorithm: what trains the policy, as the snapshots, titles and HParams name it (default: the module's class
            name, e.g. ``"Agent"``).
        resolution: grid points per axis (an odd number puts one on the center), an int or a pair, >= 3.
        extent: half-width of the grid in plane units (with filter normalization, 1.0 moves every neuron's
            weights by their own norm), a number or a pair.
        n_episodes: evaluation episodes per grid point, reset with seeds ``seed + i``; one is simulated when they
            would be identical (deterministic env and policy).
        deterministic: evaluate the mean (greedy) action (True) or sample actions (False).
        max_steps: episode horizon; default the eval env's ``max_episode_steps``.
        normalization, bias: of the random directions (:func:`landscape_gym.grid.planes.random_plane`).
        seed: seed of the directions, of the evaluation resets and of stochastic evaluation's noise.
        renormalize: False (default): directions normalized once, at the initial parameters (slices share their
            axes); True: normalized again to each snapshot's filter norms (Li et al.'s per-model convention).
        save_dir: where snapshots go (``step-<steps>/``: ``snapshot.json``, ``actor_parameters.npy``,
            ``landscape.npz``/``.json``; an SB3 model also ``model.zip``); default ``<run folder>/landscapes``.
        save_model: save the attached model with every snapshot (``model.zip``; SB3 models only).
        max_overhead: skip a slice while the training thread's landscape time would exceed this fraction of the
            training time (:class:`~landscape_gym.callbacks.overhead.OverheadBudget`); ``None``: never.
        max_eval_seconds: hard cap on one slice; grid points not started by then are NaN ("not evaluated").
        at_start: take a slice when training starts (the start slice, once per run).
        at_end: take a slice at the end (:meth:`close`, :meth:`end`), unless a slice was already due at that step.
        env_kwargs: ``gym.make`` arguments when ``eval_env`` is an env id.
        hparams: extra entries for the HParams tab.
        mode: ``"async"`` (default): slices are evaluated, rendered and written by a background worker process
            while training goes on; ``"sync"``: in the training thread, at the exact step.
        max_backlog: ``"async"`` only: how many snapshots may wait behind the one the worker is slicing.
        on_full: ``"async"`` only, when ``max_backlog`` snapshots already wait: ``"wait"`` (training waits for
            room; no slice is lost) or ``"skip"`` (the slice is skipped).
        on_error: ``"warn"`` (default): a slice that raises (or a worker that dies) is counted, logged and
            skipped, and training goes on; ``"raise"``: the error propagates.
        finish_timeout: seconds to wait at the end for the worker's queue (None: as long as it takes; later slices
            are skipped, ``"timeout"``), and at most for room in a full queue (``"full queue"``).
        wait_at_end: :meth:`end` waits for the worker and closes it (True), or keeps it for more training
            (False; call :meth:`finish` when done). :meth:`close` always finishes.
        color_limits: the colour scale of the images over the run: ``"running"`` (default: the union of the
            ranges so far), ``"first"``, ``(lo, hi)`` or ``None`` (each image its own range)
            (:class:`~landscape_gym.plotting.color_scale.RunColorLimits`).
        directions: ``"random"`` (one seeded plane for the run) or ``"hessian"`` (at each snapshot, the plane of
            the two extreme Hessian eigenvectors there; ``hessian_options`` go to
            :func:`~landscape_gym.analysis.curvature.hessian_plane`).
        health: probes of :func:`landscape_gym.analysis.health.probe_health` at each snapshot (``"gradient_line"``,
            ``"curvature"``); the grid's own health numbers are always logged.
        path: keep the policy's parameters every ``path_every`` steps (default ``every_timesteps // 4``) and at
            every slice; at the end, :func:`landscape_gym.runs.path_slice.analyze_path` of them (``<save_dir>/path_*``).
        folder_in_use: when another live run owns the run folder or ``save_dir``: ``"raise"`` (default:
            :class:`~landscape_gym.callbacks.run_folder.FolderInUseError`) or ``"subfolder"`` (the first free
            ``run-<k>`` sub-folder).
        verbose: 1 prints one line per slice and every skipped or failed one.
        owner: the name warnings and errors give this logger (the SB3 adapter says ``"LandscapeCallback"``).
        slices, cadence, analytics, storage, execution: the same settings in groups
            (:mod:`landscape_gym.callbacks.settings`: :class:`~landscape_gym.callbacks.settings.SliceSettings`,
            ``Cadence``, ``Analytics``, ``Storage``, ``Execution``), for code that keeps them apart; a group and one
            of its own keywords together is a ``TypeError``.

    Example:
        >>> import tempfile, torch
        >>> _ = torch.manual_seed(0)
        >>> actor = torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))
        >>> with tempfile.TemporaryDirectory() as d:
        ...     with LandscapeLogger("Pendulum-v1", log_dir=d, every_timesteps=64, resolution=3, max_steps=20,
        ...                          mode="sync") as landscapes:
        ...         for global_step in range(0, 129, 32):
        ...             with torch.no_grad():  # one "update" of the loop
        ...                 actor[2].bias += 0.1
        ...             landscapes.step(global_step, actor)
        ...     [p.name for p in landscapes.snapshots], landscapes.skipped
        (['step-000000000', 'step-000000064', 'step-000000128'], 0)
    """

    @accepts_groups
    def __init__(
        self,
        eval_env: str | Callable[[], gym.Env],
        *,
        every_timesteps: int = 50_000,
        log_dir: str | os.PathLike | None = None,
        writer: Any = None,
        total_timesteps: int | None = None,
        output: str = "action",
        params: Any = None,
        obs_transform: Callable[[np.ndarray], np.ndarray] | None = None,
        algorithm: str | None = None,
        resolution: int | tuple[int, int] = 11,
        extent: float | tuple[float, float] = 1.0,
        n_episodes: int = 1,
        deterministic: bool = True,
        max_steps: int | None = None,
        normalization: str = "filter",
        bias: str = "zero",
        seed: int = 0,
        renormalize: bool = False,
        save_dir: str | os.PathLike | None = None,
        save_model: bool = True,
        max_overhead: float | None = None,
        max_eval_seconds: float | None = None,
        at_start: bool = True,
        at_end: bool = True,
        env_kwargs: dict[str, Any] | None = None,
        hparams: dict[str, Any] | None = None,
        mode: str = "async",
        max_backlog: int = 4,
        on_full: str = "wait",
        on_error: str = "warn",
        finish_timeout: float | None = None,
        wait_at_end: bool = True,
        color_limits: str | tuple[float, float] | RunColorLimits | None = "running",
        directions: str = "random",
        hessian_options: dict[str, Any] | None = None,
        health: tuple[str, ...] | str | None = (),
        path: bool = False,
        path_every: int | None = None,
        folder_in_use: str = "raise",
        verbose: int = 0,
        owner: str = "LandscapeLogger",
        slices: SliceSettings | None = None,
        cadence: Cadence | None = None,
        analytics: Analytics | None = None,
        storage: Storage | None = None,
        execution: Execution | None = None,
    ) -> None:
        from landscape_gym.objectives.torch_policy import OUTPUTS

        # Every boolean and path argument by name first: "no" would be truthy, a number no folder.
        for name, value in (("deterministic", deterministic), ("renormalize", renormalize), ("save_model", save_model),
                            ("at_start", at_start), ("at_end", at_end), ("wait_at_end", wait_at_end),
                            ("path", path)):
            check_bool(value, name)
        self.owner = check_text(owner, "owner")
        self.log_dir, self.save_dir, self.summary_writer = _check_destinations(log_dir, save_dir, writer)
        self.total_timesteps = check_int(total_timesteps, "total_timesteps", low=1, optional=True)
        self.output = check_choice(output, "output", OUTPUTS)
        self.params = params
        self.obs_transform = obs_transform
        self._algorithm_setting = None if algorithm is None else check_text(algorithm, "algorithm")
        self.algorithm = self._algorithm_setting
        """What trains the attached policy (``algorithm``, else the attached model's or module's class name)."""
        self.folder_in_use = check_choice(folder_in_use, "folder_in_use", FOLDER_IN_USE)
        self._take_slice_settings(every_timesteps, resolution, extent, n_episodes, max_steps, normalization, bias,
                                  seed, deterministic, renormalize, directions, hessian_options, health, path,
                                  path_every)
        self._take_limits(max_overhead, max_eval_seconds, finish_timeout, wait_at_end, verbose, on_error, color_limits,
                          mode, max_backlog, on_full)
        self.save_model = bool(save_model)
        self.at_start = bool(at_start)
        self.at_end = bool(at_end)
        self.extra_hparams = dict(hparams or {})
        self.make_env = self._checked_eval_env(eval_env, env_kwargs)
        self._init_state()

    def _take_slice_settings(self, every_timesteps: int, resolution: Any, extent: Any, n_episodes: int,
                             max_steps: int | None, normalization: str, bias: str, seed: int, deterministic: bool,
                             renormalize: bool, directions: str, hessian_options: dict[str, Any] | None,
                             health: Any, path: bool, path_every: int | None) -> None:
        """What a slice is and when one is due (the constructor's arguments of the same names), checked."""
        self.every_timesteps = check_int(every_timesteps, "every_timesteps", low=1)
        self.resolution = check_grid(resolution, extent)
        self.extent = extent
        self.n_episodes = check_int(n_episodes, "n_episodes", low=1)
        self.max_steps = check_int(max_steps, "max_steps", low=1, optional=True)
        self.normalization = check_choice(normalization, "normalization", NORMALIZATIONS)
        self.bias = check_choice(bias, "bias", BIAS_MODES)
        self.seed = check_seed(seed)
        self.deterministic = check_bool(deterministic, "deterministic")
        self.renormalize = bool(renormalize)
        self.directions = check_choice(directions, "directions", DIRECTIONS)
        self.hessian_options = check_hessian_options(hessian_options, self.directions)
        self.health = check_probes(health, "health")
        path_every = check_int(path_every, "path_every", low=1, optional=True)  # checked with or without a path
        every = max(1, self.every_timesteps // 4) if path_every is None else path_every
        self.path = PathRecorder(every) if check_bool(path, "path") else None
        """The optimizer's path (:class:`~landscape_gym.callbacks.path_recorder.PathRecorder`), None without it."""

    def _take_limits(self, max_overhead: float | None, max_eval_seconds: float | None, finish_timeout: float | None,
                     wait_at_end: bool, verbose: int, on_error: str, color_limits: Any, mode: str, max_backlog: int,
                     on_full: str) -> None:
        """How much a slice may cost and where it runs: the limits, the faults' policy, the runner."""
        # Fractions and seconds of 0 would skip every slice; None turns the limit off.
        self.max_overhead = check_number(max_overhead, "max_overhead", low=0, low_open=True, optional=True)
        self.max_eval_seconds = check_number(max_eval_seconds, "max_eval_seconds", low=0, low_open=True, optional=True)
        self.finish_timeout = check_number(finish_timeout, "finish_timeout", low=0, optional=True)
        self.wait_at_end = bool(wait_at_end)
        self.verbose = int(verbose)
        self.faults = SliceFaults(self.owner, on_error=on_error, verbose=verbose, writer=lambda: self.writer)
        """Skipped, late and failed slices (counts by reason, error messages)."""
        scale = color_limits if isinstance(color_limits, RunColorLimits) else RunColorLimits(color_limits)
        self.runner = SliceRunner(self.faults, mode=mode, max_backlog=max_backlog, on_full=on_full,
                                  color_scale=scale, verbose=verbose)
        """Where the slices are taken (the worker, or here), with their results."""

    def _checked_eval_env(self, eval_env: Any, env_kwargs: dict[str, Any] | None) -> Callable[[], gym.Env]:
        """The eval env's factory, once built to check it gives an env whose rollouts repeat."""
        make_env = as_env_factory(eval_env, env_kwargs, name="eval_env")
        probe = build_env(make_env, name="eval_env", kwargs_name="env_kwargs")
        if not isinstance(probe, gym.Env):
            raise TypeError(f"`eval_env` should give a gymnasium.Env. It gave {type(probe).__name__}")
        horizon = self.max_steps or (probe.spec.max_episode_steps if probe.spec is not None else None) or 50
        probe.close()
        require_determinism(make_env, seed=self.seed, n_steps=min(int(horizon), 50), name="eval_env")
        return make_env

    def _init_state(self) -> None:
        """What the logger holds while it runs: nothing attached, no slice due yet."""
        self.objective: Any = None
        """The attached objective (its center follows training; :meth:`attach`)."""
        self.model: Any = None
        """The attached model, when there is one to save (an SB3 model: ``model.zip``, its hyperparameters)."""
        self.plane: Plane | None = None
        self.run_dir: Path | None = None
        """The TensorBoard run folder (``log_dir``, the ``writer``'s, or SB3's)."""
        self.due = 0
        """Slices that were due (taken, queued or skipped)."""
        self.budget = OverheadBudget(self.max_overhead)
        """The training thread's landscape seconds against training's (``max_overhead``)."""
        self.finish_seconds = 0.0
        """Seconds the ends waited for the worker's queue."""
        self.trigger = EveryN(self.every_timesteps)
        """When a slice is due (a multiple of ``every_timesteps`` reached or crossed)."""
        self.num_timesteps = 0
        """The last step count the loop reported."""
        self.owners: list[FolderOwner] = []
        """The folders this run owns while it trains; given back at :meth:`finish`."""
        self._writer: LandscapeTensorBoardWriter | None = None
        self._shared_writer: Any = None  # the SummaryWriter the landscapes share (the loop's or SB3's), or None
        self._module: Any = None  # the module step() attached
        self._last_digest: str | None = None
        self._started_once = False
        self._running = False  # between start() and end()
        self._last_due_step: int | None = None  # the step of the last slice that was due (taken or not)
        self._end_due = False  # a cadence slice fell at or after total_timesteps: the end takes it
        self._learn_end: int | None = None  # where this stretch of training ends (total_timesteps), if known
        self._cadence_told = False  # the line that the cadence gives no slice in between, once per run
        self._closed = False  # close() ended the run: step() refuses to go on
        self.stretch = "run"
        """What one stretch of training from :meth:`start` to :meth:`end` is called (SB3: ``"learn()"``)."""

    mode = property(lambda self: self.runner.mode, doc="``'async'`` or ``'sync'`` (async falls back to sync when "
                    "the objective cannot go to a worker).")
    snapshots = property(lambda self: self.runner.snapshots, doc="Snapshot folders with a landscape, in step order.")
    history = property(lambda self: self.runner.history, doc="Steps and scalars of every slice (also in "
                       "``<save_dir>/landscapes.npz``).")
    slice_seconds = property(lambda self: self.runner.slice_seconds, doc="Evaluation seconds of the slices taken.")
    wait_seconds = property(lambda self: self.runner.wait_seconds, doc="Seconds training waited for a full queue.")
    color_scale = property(lambda self: self.runner.color_scale, doc="The run's colour limits (RunColorLimits).")
    skipped = property(lambda self: self.faults.skipped, doc="Slices that were due and got no landscape (every "
                       "reason; ``faults.by_reason`` says which).")
    thread_seconds = property(lambda self: self.budget.thread_seconds, doc="Seconds the training thread spent on "
                              "landscapes (async: snapshots, files, waits; sync: everything).")

    @property
    def writer(self) -> LandscapeTensorBoardWriter | None:
        """The training process's writer: every landscape item in ``"sync"`` mode; in ``"async"`` mode only
        ``landscape/skipped``, ``landscape/errors`` and error texts (the worker writes the slices)."""
        if self._writer is None and self.run_dir is not None:
            self._writer = make_writer(self.run_dir, self._shared_writer, self.color_scale, layout=self.mode == "sync")
        return self._writer

    # -- a plain loop ----------------------------------------------------------------------------------
    def step(self, global_step: int, policy: Any = None) -> None:
        """The loop is at ``global_step`` (its count of environment steps, never decreasing) with ``policy`` (a
        ``torch.nn.Module``; needed on the first call, the same module after). Takes the slices that are due.

        The first call attaches the module (:meth:`attach`) and starts the run there (the start slice)."""
        step = check_int(global_step, "global_step", low=0)
        if self._closed:
            raise RuntimeError(f"{self.owner} is closed: its run ended at step {self.num_timesteps:,}; make a new "
                               f"logger (with load_state_dict() of this one's state_dict() to go on with its plane)")
        if self.objective is None and self.log_dir is None and self.summary_writer is None:
            raise ValueError(f"{self.owner} needs a TensorBoard folder: give `log_dir` or `writer`")
        if policy is not None and policy is not self._module:
            self._attach_module(policy, step)
        if self.objective is None:
            raise ValueError(f"{self.owner}.step needs the policy on its first call: step(global_step, policy) with "
                             f"a torch.nn.Module")
        if not self._running:
            self.start(step, total_timesteps=self.total_timesteps, stacklevel=3)  # the loop that called step()
        if step < self.num_timesteps:
            raise ValueError(f"`global_step` should not decrease: {step} after {self.num_timesteps}")
        self.observe(step)

    def close(self, global_step: int | None = None, *, timeout: float | None = None) -> None:
        """The end of training at ``global_step`` (default: the last step :meth:`step` saw): the end slice there
        (:meth:`end`), then :meth:`finish` (the worker's queue, up to ``timeout``; the path, the GIF, the folders
        given back) and the evaluation envs closed."""
        if global_step is not None:
            global_step = check_int(global_step, "global_step", low=self.num_timesteps)
        self._closed = True
        try:
            if self._running:
                self.end(self.num_timesteps if global_step is None else global_step, finish=False)
        finally:
            try:
                self.finish(timeout)
            finally:
                if self.objective is not None:
                    self.objective.close()

    def __enter__(self) -> LandscapeLogger:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None:
            self.close()
            return
        # The loop raised: no end slice of a policy that did not finish training; the slices taken are kept. An
        # interrupt (Ctrl-C) does not wait for the worker's queue either.
        self._running, self._closed = False, True
        try:
            self.finish(None if issubclass(exc_type, Exception) else 0.0)
        finally:
            if self.objective is not None:
                self.objective.close()

    def _attach_module(self, module: Any, step: int) -> None:
        """Attach a :class:`~landscape_gym.objectives.torch_policy.TorchPolicyObjective` of ``module``."""
        from landscape_gym.objectives.torch_policy import TorchPolicyObjective

        if self._module is not None:
            raise ValueError(f"`policy` should be the module of the first step() call ({type(self._module).__name__}"
                             f" at {id(self._module):#x}); received another {type(module).__name__}")
        with isolated_global_state():  # the first forward pass and the env probes leave training's streams alone
            objective = TorchPolicyObjective(
                module, self.make_env, output=self.output, params=self.params, obs_transform=self.obs_transform,
                n_episodes=self.n_episodes, max_steps=self.max_steps, deterministic=self.deterministic,
                seed=self.seed, check_determinism=False,
            )
        self._module = module
        run_dir = Path(self.summary_writer.get_logdir()) if self.summary_writer is not None else self.log_dir
        assert run_dir is not None
        self.attach(objective, run_dir=run_dir, summary_writer=self.summary_writer,
                    algorithm=self._algorithm_setting or type(module).__name__, step=step)

    # -- the lifecycle an adapter drives ---------------------------------------------------------------
    def attach(self, objective: Any, *, run_dir: str | os.PathLike, summary_writer: Any = None, model: Any = None,
               algorithm: str | None = None, step: int = 0) -> None:
        """Slice ``objective`` (its center follows training: ``snapshot_state()`` reads the live parameters) into
        the TensorBoard run folder ``run_dir`` (sharing ``summary_writer`` when given). ``model``: what
        ``save_model`` saves and HParams reads (an SB3 model); ``algorithm`` names the run (default the model's
        class). The plane is drawn at the first attach of a run (and kept across attaches of one run); the folders
        are owned until :meth:`finish`. ``step``: where training is now."""
        self.objective, self.model = objective, model
        named = type(model).__name__ if model is not None else "policy"  # each attach names its own model
        self.algorithm = algorithm or self._algorithm_setting or named
        if self.plane is None or self.plane.dim != objective.dim:  # kept across learn() calls of one run
            self.plane = self._draw_plane(objective.center)
        self.run_dir, self._shared_writer = Path(run_dir), summary_writer
        self._writer = None  # made on first use, on this run folder
        self._claim_folders()
        assert self.save_dir is not None  # _claim_folders set it
        self.runner.bind(objective, self._spec(), run_dir=self.run_dir, save_dir=self.save_dir,
                         writer=lambda: self.writer, hparams=lambda: logger_hparams(self))
        # The next multiple after where training starts (a resumed run goes on from its count).
        self.num_timesteps = int(step)
        self.trigger.resume(self.num_timesteps)
        if self.path is not None:
            self.path.trigger.resume(self.num_timesteps)

    def start(self, step: int, *, total_timesteps: int | None = None, stacklevel: int = 2) -> None:
        """Training starts (or goes on) at ``step``: the in-flight slices of a checkpoint first, then the start
        slice (``at_start``, the first start of a run). ``total_timesteps``: where this stretch ends, if known;
        ``stacklevel``: whose line the cadence's warning names, as ``warnings.warn`` counts from this method (2:
        its caller)."""
        self.num_timesteps = int(step)
        self._running = True
        self._path_point(force=True)  # where this stretch starts (the same point as the last one's end)
        self.budget.start()
        self.runner.log_hparams()
        self.runner.requeue()  # the slices a checkpoint held in flight, first and in order
        self._end_due = False
        self._learn_end = total_timesteps
        start_slice = self.at_start and not self._started_once
        if start_slice:
            self._slice_due()
        self._started_once = True
        self._tell_cadence(start_slice, stacklevel + 1)

    def observe(self, step: int) -> None:
        """Training is at ``step``: collect finished slices, keep a path point, take a slice when one is due."""
        self.num_timesteps = int(step)
        if self.runner.pending:
            self.runner.collect(0.0)
        self._path_point()
        if self.trigger.due(self.num_timesteps):
            if self._learn_end is not None and self.num_timesteps >= self._learn_end:
                self._end_due = True  # the last stretch before the end: taken at the end, after the last update
            else:
                self._slice_due()

    def end(self, step: int, *, finish: bool | None = None) -> None:
        """Training stopped at ``step``: the end slice (``at_end``, or a cadence slice left to the end), then
        :meth:`finish` (``finish=None``: when ``wait_at_end``) or a flush of the writer."""
        self.num_timesteps = int(step)
        self._running = False
        self._path_point(force=True)  # where training ended: the path's final snapshot
        if (self.at_end or self._end_due) and self._last_due_step != self.num_timesteps:
            self._slice_due(end=True)
        self._end_due = False
        self.budget.end()
        if self.wait_at_end if finish is None else finish:
            self.finish()
        elif self._writer is not None:
            self._writer.flush()

    def finish(self, timeout: float | None = None) -> None:
        """Wait for the worker's queue (up to ``timeout``, default ``finish_timeout``), close it and the writer,
        slice the path (``path=True``), write the run's animation (``<save_dir>/landscapes.gif``, every slice so far
        on one colour scale) and give the folders back."""
        t0 = time.perf_counter()
        self.runner.drain(self.finish_timeout if timeout is None else timeout)
        self.finish_seconds += time.perf_counter() - t0
        try:  # the path so far (an error is logged, or raised with on_error="raise" after the files below)
            if self.path is not None and self.objective is not None and self.save_dir is not None:
                self.path.analyze(self.objective, self.save_dir, self.faults, plane=self.plane, seed=self.seed,
                                  resolution=self.resolution, sink=self.writer, center_name="trained policy",
                                  max_eval_seconds=self.max_eval_seconds,
                                  title=f"{self.algorithm} {self.objective.env_id}")
        finally:
            try:
                if self._writer is not None:
                    self._writer.close()  # kept: its log_dir stays readable; the next start makes a new one
                if self.snapshots and self.save_dir is not None:
                    write_run_animation(self.owner, self.save_dir)
            finally:
                self._release_folders()

    # -- state of a resumed run ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """What a new logger resuming this run needs, as plain picklable data: the plane, the last snapshot's
        digest, the snapshot folders, the history, the colour scale, whether HParams is written, and the slices
        still in the worker (``in_flight``: taken again, first, by the logger that loads this state), so a
        checkpoint never waits for the worker (docs/callback.md)."""
        plane = None if self.plane is None else dataclasses.asdict(self.plane)
        path = {} if self.path is None else self.path.state_dict()
        return {"plane": plane, "last_digest": self._last_digest, **self.runner.state_dict(), **path}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Go on from :meth:`state_dict` (call it before training goes on)."""
        self.plane = None if state["plane"] is None else Plane(**state["plane"])
        self._last_digest = state["last_digest"]
        self._started_once = self._started_once or self.plane is not None  # a run that started: no start slice
        self.runner.load_state_dict(state)
        if self.path is not None:
            self.path.load_state_dict(state)

    # -- folders ---------------------------------------------------------------------------------------
    def _claim_folders(self) -> None:
        """Own this run folder (and ``save_dir`` outside it), or take sub-folders (``folder_in_use``)."""
        assert self.run_dir is not None
        held = [owner for owner in self.owners if owner.held]
        if held and (held[0].folder == self.run_dir or (held[0].folder.parent == self.run_dir
                                                         and held[0].folder.name.startswith("run-"))):
            if held[0].folder != self.run_dir:  # still ours (a learn() without finish() in between)
                self.run_dir, self._shared_writer = held[0].folder, None
            return
        self._release_folders()
        run_owner = claim_folder(self.run_dir, self.owner, self.folder_in_use)
        self.owners.append(run_owner)
        if run_owner.folder != self.run_dir:  # a sub-folder: the landscapes get their own event file there
            taken, self.run_dir, self._shared_writer = self.run_dir, run_owner.folder, None
            if self.save_dir is not None and self.save_dir.resolve().is_relative_to(taken.resolve()):
                # a save_dir inside the folder in use moves along (the other run owns all of that folder)
                self.save_dir = self.run_dir / self.save_dir.resolve().relative_to(taken.resolve())
            if self.verbose:
                print(f"{self.owner}: the folder is in use by another run; writing into {self.run_dir}")
        if self.save_dir is None:
            self.save_dir = self.run_dir / "landscapes"
        if not self.save_dir.resolve().is_relative_to(self.run_dir.resolve()):
            save_owner = claim_folder(self.save_dir, self.owner, self.folder_in_use)
            self.owners.append(save_owner)
            self.save_dir = save_owner.folder

    def _release_folders(self) -> None:
        owners, self.owners = self.owners, []
        for owner in owners:
            owner.release()

    # -- one due slice, in the training thread ---------------------------------------------------------
    def _path_point(self, force: bool = False) -> None:
        """With ``path=True``: the policy's parameters now, when due every ``path_every`` (or ``force``)."""
        if self.path is not None and (force or self.path.trigger.due(self.num_timesteps)):
            assert self.objective is not None  # attached before training
            with isolated_global_state():
                center = self.objective.snapshot()
            self.path.add(self.num_timesteps, center)

    def _tell_cadence(self, start_slice: bool, stacklevel: int) -> None:
        """One line, once per run, when ``every_timesteps`` gives no slice before this stretch of training ends."""
        end, start = self._learn_end, int(self.num_timesteps)
        if self._cadence_told or end is None or end <= start or (self.trigger.next_at or 0) < end:
            return
        self._cadence_told = True
        ends = [name for name, on in (("start", start_slice), ("end", self.at_end)) if on]
        taken = f"only the {' and '.join(ends)} slice{'s are' if len(ends) > 1 else ' is'} taken" if ends \
            else "no slice is taken"
        message = (f"{self.owner}: every_timesteps={self.every_timesteps:,} gives no slice between steps "
                   f"{start:,} and {end:,} of this {self.stretch}; {taken} (a smaller every_timesteps gives more)")
        warnings.warn(message, LandscapeWarning, stacklevel=stacklevel)
        if self.verbose:
            print(message)

    def _draw_plane(self, center: np.ndarray) -> Plane:
        return make_plane("random", center, seed=self.seed, normalization=self.normalization, shapes=self._shapes(),
                          bias=self.bias)

    def _shapes(self) -> list[tuple[int, ...]] | None:
        assert self.objective is not None
        return normalization_shapes(self.objective, self.normalization)

    def _spec(self) -> SliceSpec:
        assert self.plane is not None
        return SliceSpec(plane=self.plane, extent=self.extent, resolution=self.resolution,
                         max_eval_seconds=self.max_eval_seconds, renormalize=self.renormalize,
                         normalization=self.normalization, bias=self.bias, seed=self.seed, shapes=self._shapes(),
                         directions=self.directions, hessian_options=self.hessian_options, health=self.health)

    def _count_due(self, step: int) -> bool:
        """One more slice was due, at ``step``."""
        self.due += 1
        self._last_due_step = step
        return True

    def _slice_due(self, end: bool = False) -> None:
        """A slice is due at ``num_timesteps``: snapshot, check, save the files, queue or take it.

        ``end``: the end slice. It is not skipped for ``max_overhead``, waits for room in a full queue whatever
        ``on_full`` says, and is not taken (nor counted as skipped) when the policy is the last slice's: that
        slice is the landscape at the end already.
        """
        assert self.objective is not None and self.save_dir is not None
        step, t0, forecast = int(self.num_timesteps), time.perf_counter(), None
        counted = False
        try:
            if not end and self._last_digest and self.budget.over(t0):
                counted = self._count_due(step)
                self.faults.skip(step, "overhead", f"max_overhead={self.max_overhead}")
                return
            with isolated_global_state():
                state = self.objective.snapshot_state()
            digest = state_digest(state)
            if end and digest == self._last_digest:
                return
            counted = self._count_due(step)
            if digest == self._last_digest:
                self.faults.skip(step, "duplicate")
                return
            if not self.runner.make_room(step, self.finish_timeout, wait=end):
                return
            self._last_digest = digest
            if self.path is not None:
                self.path.add(step, state["center"])
            with isolated_global_state():
                job = save_snapshot_job(self.model, self.objective.env_id, step, state, self.save_dir, self.make_env,
                                        logger_settings(self), save_model=self.save_model, algorithm=self.algorithm)
            starts = self.runner.start_seconds
            self.runner.take(job)  # what the budget expects the next slice to cost leaves out a worker's start:
            forecast = time.perf_counter() - t0 - (self.runner.start_seconds - starts)
        except Exception as err:  # the snapshot or its files: logged, training goes on (or raised again)
            if not counted:
                self._count_due(step)
            self.faults.error(step, err)
        finally:
            self.budget.spent(time.perf_counter() - t0, forecast)
