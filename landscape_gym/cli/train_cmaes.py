"""CMA-ES trajectory optimization on the run's env, with landscapes logged as it optimizes.

Holds:

- :func:`train_cmaes`: an open-loop :class:`~landscape_gym.objectives.trajectory.TrajectoryObjective` from the
  fixed initial state (``algo/cmaes``), CMA-ES on it (:func:`~landscape_gym.cmaes.run_cmaes`) with the
  :class:`~landscape_gym.callbacks.CMAESLandscapeHook` (slices at the same cadence in simulated steps as the SB3
  runs) and the training curves in TensorBoard, then ``trajectory.npz``/``.json``, ``curve.npz`` and the final
  slice around the best sequence. The summary entries it returns name the method as run (``variant``,
  ``parameterization``, ``n_knots``, ``knots_per_second``, ``sigma0``), so a sweep's aggregation needs no config.
  A spline's knots come from ``algo.n_knots`` or, for one config over every horizon, ``algo.knots_per_second``
  (:meth:`~landscape_gym.cli.config.CMAESConfig.spline_knots`). The hook follows ``landscape.plane`` (``"random"``:
  one seeded plane for the run; ``"hessian"``: the extreme Hessian eigenvectors at each slice's mean),
  ``landscape.health`` (probes logged with every slice) and ``landscape.path`` (the mean of every generation kept,
  its PCA and random planes sliced at the end into ``landscapes/path_*``).

Resume. After the generation that crosses each ``checkpoint_every`` simulated steps (default: the slice cadence)
and at the end, the loop's :class:`~landscape_gym.cmaes.RunState` (the pycma strategy with its private sample
stream, the best point, the counters and the history) is pickled with the landscape hook's plane, slices and path into
``checkpoints/step-<N>/run_state.pkl``. A rerun goes on from it: the generations after it are those of the
uninterrupted run, bit for bit (the objective is deterministic; ``tests/test_resume.py`` kills a run and compares).
"""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.cli.config import CMAESConfig, Config
from landscape_gym.cli.resume import ConfigError, RunFolder, drop_numbered_after, purging_writer
from landscape_gym.cli.train_common import (
    Progress,
    hessian_text,
    horizon_text,
    interactive,
    load_complete_landscape,
    log,
    log_final,
    log_results,
    save_curve,
    save_landscape,
    slice_every,
    slice_normalization,
    slice_plane,
    slice_seed,
)
from landscape_gym.envs.factory import EnvFactory
from landscape_gym.grid.slicing import EmptySliceError, take_slice

__all__ = ["train_cmaes"]


def _trajectory_length(make: EnvFactory, horizon: int | None) -> int:
    """``horizon``, or the env's own time limit: a trajectory needs a length."""
    if horizon is None:
        probe = make()
        horizon = getattr(probe.spec, "max_episode_steps", None)
        probe.close()
        if horizon is None:
            raise ValueError("CMA-ES needs a trajectory length: set horizon_s or horizon_steps")
    return int(horizon)


def _horizon_seconds(cfg: Config, make: EnvFactory, horizon: int) -> float:
    """The trajectory's length in seconds: ``horizon_s`` as given, else ``horizon`` control steps of the env's
    control step (``env.step_seconds``, ``1 / env.control_hz``, or the env's own ``dt``)."""
    if cfg.horizon_steps is None and cfg.horizon_s is not None:
        return float(cfg.horizon_s)
    dt = cfg.env.step_seconds or (1.0 / cfg.env.control_hz if cfg.env.control_hz else None)
    if dt is None:
        probe = make()
        dt = getattr(probe.unwrapped, "dt", None)
        probe.close()
    if dt is None:
        raise ValueError(f"`algo.knots_per_second` needs the control step of {cfg.env.id!r}: set env.step_seconds, "
                         "or give `algo.n_knots` instead")
    return horizon * float(dt)


def spline_knots_of(cfg: Config, make: EnvFactory, horizon: int) -> int | None:
    """The run's spline knot count (``algo.n_knots``, or ``algo.knots_per_second`` over the horizon); None: actions.

    The training loop and the offline slice of a run's ``trajectory.npz`` both use it, so they build one objective.
    """
    try:  # a ConfigError: the command prints it as one line
        seconds = _horizon_seconds(cfg, make, horizon) if cfg.algo.knots_per_second is not None else 0.0
        return CMAESConfig.spline_knots(cfg.algo, seconds, horizon)
    except ValueError as e:
        raise ConfigError(str(e)) from e


def _check_budget(total: int, popsize: int, horizon: int) -> None:
    if popsize * horizon > total:
        raise ConfigError(
            f"`total_timesteps`={total} is less than one CMA-ES generation of full-length episodes "
            f"(`algo.popsize`={popsize} x {horizon} steps = {popsize * horizon}); raise it (or `budgets.cmaes`) "
            "or lower `algo.popsize`"
        )


def _charts(writer: Any, progress: Progress, hook: Any) -> Any:
    """A CMA-ES hook writing the training curves (``charts/*``) against simulated steps, next to the landscapes,
    and showing the progress (best return, generation, slices so far)."""

    def charts(state: Any) -> None:
        for name, value in (("best_return", state.best_value), ("mean_return", float(np.nanmean(
                state.population_values))), ("sigma", state.sigma), ("generation", state.generation)):
            writer.writer.add_scalar(f"charts/{name}", value, state.simulated_steps)
        progress.update(state.simulated_steps, best=f"{state.best_value:.4g}", generation=state.generation,
                        slices=len(hook.logged))

    return charts


def _save_trajectory(run_dir: Path, result: Any, horizon: int, objective: Any) -> None:
    from landscape_gym.common.atomic_files import atomic_write_bytes, atomic_write_npz

    atomic_write_npz(run_dir / "trajectory.npz", x=result.xbest, xmean=result.xmean, fbest=result.fbest,
                     horizon_steps=horizon, **{f"history_{k}": v for k, v in result.history.items()})
    atomic_write_bytes(run_dir / "trajectory.json", json.dumps(objective.metadata(), indent=2, default=str).encode())


def _checkpointer(folder: RunFolder, every: int, after: int, hook: Any, writer: Any = None) -> Any:
    """``checkpoint(run_state)`` for :func:`~landscape_gym.cmaes.run_cmaes`: pickles it when ``every`` is crossed.

    Nothing holds a checkpoint back: the hook slices in the loop's thread, before the generation's checkpoint, so
    a checkpoint holds every slice due up to it (there is no worker with slices in flight). The TensorBoard
    writer is flushed first, so a kill after the checkpoint loses none of the events up to it.
    """
    from landscape_gym.common.triggers import EveryN

    trigger = EveryN(every)
    trigger.resume(after)

    def checkpoint(run_state: Any) -> None:
        if trigger.due(run_state.simulated_steps):
            if writer is not None:
                writer.flush()
            _save(folder, run_state.simulated_steps, {"run_state": run_state, "hook": hook.state_dict()})

    return checkpoint


def _save(folder: RunFolder, steps: int, blob: dict[str, Any], final: bool = False) -> None:
    data = pickle.dumps(blob)  # now: the strategy in it changes at the next generation
    folder.save(steps, lambda tmp: (tmp / "run_state.pkl").write_bytes(data), {"kind": "cmaes", "final": final})


def _hook(cfg: Config, run_dir: Path, writer: Any, restored: dict[str, Any], objective: Any, done: int = 0) -> Any:
    """The landscape hook of ``cfg.landscape`` (``plane``, ``health``, ``path`` included), with the state restored
    (``done``: the simulated steps of the checkpoint it comes from)."""
    from landscape_gym.callbacks import CMAESLandscapeHook

    ls_cfg = cfg.landscape
    hook = CMAESLandscapeHook(
        writer=writer, every_steps=slice_every(cfg),  # in simulated steps: the same cadence as SB3's timesteps
        resolution=ls_cfg.resolution, extent=ls_cfg.extent, plane=str(ls_cfg.plane),
        health=tuple(str(name) for name in ls_cfg.health), path=bool(ls_cfg.path),
        normalization=slice_normalization(ls_cfg.normalization, policy=False), seed=slice_seed(cfg),
        step="simulated_steps", save_dir=run_dir / "landscapes", max_eval_seconds=ls_cfg.max_eval_seconds,
    )
    if restored:  # the plane drawn at the first slice, the cadence, the slices and the path so far
        hook.load_state_dict(restored)
        if restored.get("next_at") is None:  # a checkpoint of an earlier version: on from its step
            hook.trigger.resume(done)
    hook.objective = objective  # the path is sliced on it at the end, also when a finished run is resumed
    return hook


def _hparams(cfg: Config, hook: Any, horizon: int, popsize: int, dim: int) -> dict[str, Any]:
    """The HParams entry of a CMA-ES run: its settings, and the landscape's under the names an SB3 run gives them
    (``landscape/<name>``, :func:`~landscape_gym.callbacks.snapshot.logger_hparams`), so that a sweep of both
    shows one column per setting."""
    algo = cfg.algo
    assert isinstance(algo, CMAESConfig)
    landscape = {"resolution": "x".join(map(str, hook.resolution)), "extent": str(hook.extent),
                 "normalization": hook.normalization, "seed": hook.seed, "n_episodes": 1, "deterministic": True,
                 "directions": hook.plane_kind, "health": ",".join(hook.health) or "grid", "max_steps": horizon,
                 "path": bool(hook.keep_path), "every_timesteps": slice_every(cfg), "dim": dim}
    return {"algorithm": "CMA-ES", "env_id": cfg.env.id, "horizon_s": cfg.horizon_s or math.nan,
            "horizon_steps": horizon, "sigma0": algo.sigma0, "popsize": popsize, "dim": dim, "seed": cfg.seed,
            "parameterization": str(algo.parameterization), "variant": str(algo.variant),
            "total_timesteps": cfg.total_timesteps, **{f"landscape/{k}": v for k, v in landscape.items()}}


def _writer(cfg: Config, tb_dir: Path, resumed_at: int | None) -> tuple[Any, Any]:
    """The run's TensorBoard writer, and the ``SummaryWriter`` to close at the end (resumed: a purging one)."""
    from landscape_gym.callbacks import LandscapeTensorBoardWriter

    limits = cfg.landscape.color_limits
    limits = tuple(limits) if isinstance(limits, list) else limits
    if resumed_at is None:
        writer = LandscapeTensorBoardWriter(tb_dir, color_limits=limits)
        return writer, None
    summary_writer = purging_writer(tb_dir, resumed_at)
    return LandscapeTensorBoardWriter(writer=summary_writer, color_limits=limits), summary_writer


def train_cmaes(cfg: Config, make: EnvFactory, horizon: int | None, run_dir: Path, folder: RunFolder,
                resume: tuple[Path, dict[str, Any]] | None = None) -> dict[str, Any]:
    """CMA-ES trajectory optimization with the :class:`~landscape_gym.callbacks.CMAESLandscapeHook`.

    Args:
        cfg: the run's config (``cfg.algo`` a :class:`~landscape_gym.cli.config.CMAESConfig`).
        make: the run's env factory (a fixed initial state: the determinism wrapper).
        horizon: the trajectory length in control steps; ``None``: the env's own time limit.
        run_dir: where everything is written (``tb/``, ``landscapes/``, ``trajectory.*``, ``final_landscape.*``).
        folder: the run folder's checkpoints.
        resume: the checkpoint to go on from.

    Returns the summary entries.
    """
    from landscape_gym.cmaes import run_cmaes
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    algo, ls_cfg = cfg.algo, cfg.landscape
    assert isinstance(algo, CMAESConfig)
    horizon = _trajectory_length(make, horizon)
    n_knots = spline_knots_of(cfg, make, horizon)
    objective = TrajectoryObjective(
        make, horizon_steps=horizon, parameterization=str(algo.parameterization), n_knots=n_knots,
        engine=str(algo.engine), threads=cfg.threads, seed=cfg.seed,
    )
    popsize = algo.popsize or 4 + int(3 * math.log(objective.dim))
    _check_budget(cfg.total_timesteps, popsize, horizon)
    blob = pickle.loads((resume[0] / "run_state.pkl").read_bytes()) if resume else {}
    state, done = blob.get("run_state"), int(resume[1]["step"]) if resume else 0
    if resume:
        drop_numbered_after(run_dir / "landscapes", "generation-", state.generation)  # made again, identically
    writer, summary_writer = _writer(cfg, run_dir / "tb" / f"{algo.name}_1", done if resume else None)
    # At generation 1, then each time the simulated steps cross a multiple of the cadence; the path holds every
    # generation.
    hook = _hook(cfg, run_dir, writer, blob.get("hook", {}), objective, done)
    if resume is None:
        writer.log_hparams(_hparams(cfg, hook, horizon, popsize, objective.dim))
    result = blob.get("result")
    if result is None:
        progress = Progress(cfg.total_timesteps, f"CMA-ES on {cfg.env.id}", initial=done, enabled=cfg.progress)
        result = run_cmaes(objective, sigma0=algo.sigma0, popsize=popsize, seed=cfg.seed, variant=str(algo.variant),
                           max_simulated_steps=cfg.total_timesteps, hooks=[hook, _charts(writer, progress, hook)],
                           progress=False, resume=state,
                           checkpoint=_checkpointer(folder, cfg.checkpoint_every or slice_every(cfg), done, hook,
                                                    writer))
        progress.close()
        _save(folder, result.simulated_steps, {"result": result, "hook": hook.state_dict()}, final=True)
    save_curve(run_dir / "curve.npz", [*result.history["simulated_steps"].tolist(), cfg.total_timesteps],
               [*result.history["best"].tolist(), result.fbest])
    if cfg.save_model:
        _save_trajectory(run_dir, result, horizon, objective)

    out: dict[str, Any] = {"best_return": result.fbest, "simulated_steps": result.simulated_steps,
                           "generations": result.generations, "dim": objective.dim, "popsize": popsize,
                           "engine": objective.engine, "stop": {k: str(v) for k, v in result.stop.items()},
                           "landscape_slices": len(hook.logged), "tensorboard": writer.log_dir,
                           "variant": str(algo.variant), "parameterization": str(algo.parameterization),
                           "n_knots": n_knots, "knots_per_second": algo.knots_per_second, "sigma0": algo.sigma0}
    if ls_cfg.final_resolution:
        out.update(_final_slice(cfg, objective, result, horizon, run_dir, writer))
    log_results(writer, {"best_return": result.fbest}, int(result.simulated_steps))
    hook.close()
    writer.close()  # closes the writer it made; a shared (purging) one is only flushed, and closed here
    if summary_writer is not None:
        summary_writer.close()
    objective.close()
    return out


def _final_slice(cfg: Config, objective: Any, result: Any, horizon: int, run_dir: Path,
                 writer: Any) -> dict[str, Any]:
    """The finer slice around the best sequence (kept when a complete one is on disk), in TensorBoard too."""
    ls_cfg = cfg.landscape
    stem = run_dir / "final_landscape"
    ls = load_complete_landscape(stem)
    if ls is None:  # a random plane, or the Hessian's extreme eigenvectors at the optimum (landscape.plane)
        try:
            plane, meta = slice_plane(objective, ls_cfg.plane, center=result.xbest, seed=slice_seed(cfg),
                                      normalization=slice_normalization(ls_cfg.normalization, policy=False),
                                      warn=log.warning)
            ls = take_slice(objective, plane, extent=ls_cfg.extent, resolution=ls_cfg.final_resolution,
                            batch_size=ls_cfg.final_resolution ** 2, progress=cfg.progress and interactive(),
                            center_name="best solution found", metadata={"kind": "trajectory", **meta}).landscape
        except EmptySliceError as err:  # the best sequence is saved: the run's results stand without its slice
            log.warning("final slice skipped: %s", err)
            return {"final_landscape": None, "final_landscape_error": str(err)}
        if "hessian" in ls.metadata:
            log.info("final slice: %s", hessian_text(ls.metadata["hessian"]))
        title = f"CMA-ES {cfg.env.id}, horizon {horizon_text(cfg, horizon)}"
        log_final(writer, ls, int(result.simulated_steps), title)
        save_landscape(ls, stem, ls_cfg.blur, title, diagnostics=ls_cfg.diagnostics)
    return {"final_landscape": str(stem.with_suffix(".npz")), "final_center_return": ls.center_value}
