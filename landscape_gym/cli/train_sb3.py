"""PPO, A2C, SAC, TD3 or DDPG (Stable-Baselines3) on the run's env, with landscapes logged as it trains; resumable.

Holds:

- :func:`train_sb3`: the model with SB3's defaults (``algo/ppo``, ``a2c``, ``sac``, ``td3``, ``ddpg``:
  :mod:`landscape_gym.cli.algos`), a :class:`~landscape_gym.callbacks.LandscapeCallback` (slices during training),
  a best-return callback (``curve.npz``, ``charts/best_return``, the progress display) and a checkpoint callback,
  then ``model.zip`` and the final slice around the trained policy.
- :data:`CHECKPOINT_FILES`: what one checkpoint holds.

Checkpoints (``checkpoints/step-<N>/``, written by :class:`~landscape_gym.cli.resume.RunFolder`) are taken at the
first rollout start after every ``checkpoint_every`` steps (default: the slice cadence) and at the end. None waits for
the landscape worker: the slices it still has (``landscape.mode=async``) go into the checkpoint with the callback's
state and are taken again, first, by the resumed run, whose TensorBoard run is first cleared of what the killed run
wrote after the checkpoint and of what its worker wrote of those slices
(:func:`~landscape_gym.cli.resume.trim_event_files`); ``tests/test_async_checkpoint.py`` kills an async run at its
first checkpoint and finds the same parameters, slices and TensorBoard steps as without the kill. A rollout
start lies between two ``train()`` calls of SB3's loop (on- and off-policy alike), where the model's state is its
parameters and optimizer (``model.zip``), the replay buffer (``save_replay_buffer``), the training envs with their
live state and VecNormalize statistics (:func:`~landscape_gym.cli.resume.dumps_live`), the last observation
(kept by ``load(..., force_reset=False)``) and the global random generators that SB3 samples actions and
minibatches from (torch, numpy, python, and the action space's own). Restoring all of them and calling
``learn(rest, reset_num_timesteps=False)`` continues the run exactly: ``tests/test_resume.py`` kills a PPO run after
its first checkpoint and finds the resumed model's parameters equal, bit for bit, to an uninterrupted run's.

SB3 and torch are imported when the functions run.
"""

from __future__ import annotations

import logging
import math
import pickle
import warnings
from pathlib import Path
from typing import Any

from landscape_gym.cli.algos import SB3Config, sb3_class, sb3_kwargs
from landscape_gym.cli.config import Config
from landscape_gym.cli.resume import (
    RunFolder,
    drop_numbered_after,
    dumps_live,
    global_rng_state,
    loads_live,
    restore_global_rng_state,
    trim_event_files,
)
from landscape_gym.cli.train_common import (
    Progress,
    horizon_text,
    load_complete_landscape,
    log_final,
    log_results,
    save_curve,
    save_landscape,
    slice_every,
    slice_normalization,
    slice_seed,
)
from landscape_gym.envs.factory import EnvFactory

__all__ = ["CHECKPOINT_FILES", "train_sb3"]

log = logging.getLogger("landscape_gym.cli.run")

CHECKPOINT_FILES: dict[str, str] = {
    "model.zip": "SB3's save: parameters, optimizer states, counters, the last observation",
    "replay_buffer.pkl": "SB3's save_replay_buffer (SAC, TD3, DDPG)",
    "env_state.pkl": "the training VecEnv with its envs' live state (and VecNormalize statistics, if any)",
    "state.pkl": "random generators, pending logger values, the callbacks' state (curve, landscape plane, history)",
    "state.json": "step, config fingerprint",
}


def _make_venv(make: EnvFactory, n_envs: int) -> Any:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: Monitor(make()) for _ in range(n_envs)])


def _logger(folder: Path, resumed_at: int | None, pending: dict[str, Any] | None,
            redo_from: int | None = None) -> Any:
    """SB3's logger on ``folder`` (the run's one TensorBoard run). Resumed: what the killed run wrote after the
    checkpoint, and what its landscape worker wrote from step ``redo_from`` on (the slices in flight at the
    checkpoint, taken again), is first removed from the event files (:func:`~landscape_gym.cli.resume
    .trim_event_files`), so each step is in the run once whatever reads it."""
    from stable_baselines3.common.logger import Logger, TensorBoardOutputFormat

    if resumed_at is not None:
        trim_event_files(folder, resumed_at, worker_from=redo_from)
    fmt = TensorBoardOutputFormat(str(folder))
    logger = Logger(folder=str(folder), output_formats=[fmt])
    for name, values in (pending or {}).items():  # recorded before the checkpoint, dumped at the next rollout end
        getattr(logger, name).update(values)
    return logger


def _callback_state(curve: Any, landscape: Any) -> dict[str, Any]:
    """What the callbacks hold that a resumed run needs: the curve so far, the landscape callback's state."""
    return {"curve": {"best": curve.best, "steps": list(curve.steps), "values": list(curve.values)},
            "landscape": landscape.state_dict()}


def _slices_text(landscape: Any) -> str:
    """Slices done so far, and the ones still in the background worker: ``"2"``, ``"2 (+1 in the worker)"``."""
    pending = int(getattr(getattr(landscape, "runner", None), "pending", 0) or 0)
    return f"{len(landscape.snapshots)}" + (f" (+{pending} in the worker)" if pending else "")


def _redo_from(callbacks: dict[str, Any]) -> int | None:
    """The step of the earliest slice a checkpoint held in flight (taken again on resume), or None."""
    steps = [int(job["step"]) for job in (callbacks.get("landscape") or {}).get("in_flight", [])]
    return min(steps) if steps else None


def _flush_tensorboard(model: Any) -> None:
    """What SB3's TensorBoard writer holds goes to disk (before a checkpoint: a kill after it loses nothing)."""
    from stable_baselines3.common.logger import TensorBoardOutputFormat

    for fmt in getattr(model.logger, "output_formats", []):
        if isinstance(fmt, TensorBoardOutputFormat):
            fmt.writer.flush()


def _save(folder: RunFolder, model: Any, curve: Any, landscape: Any, *, final: bool = False) -> None:
    """One checkpoint at ``model.num_timesteps`` (``final``: the model only, training is over); the landscape
    callback's slices still in its worker go into it (``state_dict``'s ``in_flight``), to be taken again on resume."""
    _flush_tensorboard(model)

    def write(tmp: Path) -> None:
        model.save(tmp / "model.zip")
        extra: dict[str, Any] = {"callbacks": _callback_state(curve, landscape)}
        if not final:
            if getattr(model, "replay_buffer", None) is not None:
                model.save_replay_buffer(tmp / "replay_buffer.pkl")
            try:
                (tmp / "env_state.pkl").write_bytes(dumps_live(model.get_env()))
            except Exception as e:  # an env that cannot pickle: the resumed run starts its envs afresh
                warnings.warn(f"the training envs could not be saved with their state ({e}); a resumed run resets "
                              "them and is not the same run as an uninterrupted one", RuntimeWarning, stacklevel=2)
            lg = model.logger
            extra.update(rng=global_rng_state(), action_space=getattr(model.action_space, "_np_random", None),
                         pending={"name_to_value": dict(lg.name_to_value), "name_to_count": dict(lg.name_to_count),
                                  "name_to_excluded": dict(lg.name_to_excluded)})
        (tmp / "state.pkl").write_bytes(pickle.dumps(extra))

    folder.save(int(model.num_timesteps), write, {"kind": "sb3", "final": final})


def _load(cfg: Config, make: EnvFactory, ckpt: Path) -> tuple[Any, Any, dict[str, Any]]:
    """The model, its training VecEnv and the saved extras of checkpoint ``ckpt``."""
    algo = cfg.algo
    extra = pickle.loads((ckpt / "state.pkl").read_bytes())
    venv = None
    if (ckpt / "env_state.pkl").exists():
        try:
            venv = loads_live((ckpt / "env_state.pkl").read_bytes())
        except Exception as e:
            warnings.warn(f"{ckpt / 'env_state.pkl'} could not be read ({e}); the envs start afresh", RuntimeWarning,
                          stacklevel=2)
    exact = venv is not None
    venv = venv if exact else _make_venv(make, algo.n_envs)
    model = sb3_class(algo.name).load(ckpt / "model.zip", env=venv, device=cfg.device, force_reset=not exact)
    if (ckpt / "replay_buffer.pkl").exists():
        model.load_replay_buffer(ckpt / "replay_buffer.pkl")
    if "rng" in extra:  # last: load() seeds the global generators with the model's seed
        restore_global_rng_state(extra["rng"])
        if extra.get("action_space") is not None:
            model.action_space._np_random = extra["action_space"]
    return model, venv, extra


def _best_return_callback(curve_path: Path, cfg: Config, restored: dict[str, Any] | None, desc: str) -> Any:
    """An SB3 callback: best training-episode return so far vs steps (``curve.npz``, ``charts/best_return``) and the
    progress display (with the number of slices so far)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class BestReturn(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            r = restored or {}
            self.best, self.steps, self.values = r.get("best", -math.inf), list(r.get("steps", [])), list(
                r.get("values", []))
            self.slices = lambda: 0
            self.bar: Progress | None = None

        def _on_training_start(self) -> None:
            self.bar = Progress(cfg.total_timesteps, desc, initial=int(self.num_timesteps), enabled=cfg.progress)

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None and float(ep["r"]) > self.best:
                    self.best = float(ep["r"])
                    self.steps.append(int(self.num_timesteps))
                    self.values.append(self.best)
                    self.logger.record("charts/best_return", self.best)
            if self.bar is not None:
                best = f"{self.best:.4g}" if self.values else "-"
                self.bar.update(int(self.num_timesteps), best=best, slices=self.slices())
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()
            # What is recorded since SB3's last dump (A2C dumps every 100 updates, SAC every 4 episodes) goes to
            # TensorBoard too, at the last step.
            self.logger.dump(self.num_timesteps)
            save_curve(curve_path, [*self.steps, int(self.num_timesteps)],
                       [*self.values, self.best if self.values else math.nan])

    return BestReturn()


def _checkpoint_callback(every: int, start: int, save: Any) -> Any:
    """An SB3 callback that calls ``save()`` at the first rollout start after each multiple of ``every`` steps (it
    never waits for the landscape worker: the slices in flight go into the checkpoint)."""
    from stable_baselines3.common.callbacks import BaseCallback

    from landscape_gym.common.triggers import EveryN

    class Checkpoint(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.trigger = EveryN(every)
            self.trigger.resume(start)

        def _on_rollout_start(self) -> None:  # between two train() calls: the state is complete here
            if self.trigger.due(self.num_timesteps):
                save()

        def _on_step(self) -> bool:
            return True

    return Checkpoint()


def _landscape_callback(cfg: Config, make: EnvFactory, horizon: int | None, run_dir: Path, restored: dict) -> Any:
    from landscape_gym.callbacks import LandscapeCallback

    ls_cfg = cfg.landscape
    optional = {k: getattr(ls_cfg, k) for k in ("mode", "color_limits", "on_error") if getattr(ls_cfg, k) is not None}
    if isinstance(optional.get("color_limits"), list):
        optional["color_limits"] = tuple(optional["color_limits"])
    cb = LandscapeCallback(
        make, every_timesteps=slice_every(cfg), resolution=ls_cfg.resolution, extent=ls_cfg.extent,
        n_episodes=ls_cfg.episodes, deterministic=ls_cfg.deterministic, max_steps=horizon,
        normalization=slice_normalization(ls_cfg.normalization, policy=True), seed=slice_seed(cfg),
        save_dir=run_dir / "landscapes", save_model=cfg.save_model, max_overhead=ls_cfg.max_overhead,
        max_eval_seconds=ls_cfg.max_eval_seconds, directions=str(ls_cfg.plane),
        health=tuple(str(h) for h in ls_cfg.health), path=bool(ls_cfg.path), **optional,
        hparams={"horizon_s": cfg.horizon_s or math.nan, "horizon_steps": horizon or math.nan,
                 "total_timesteps": cfg.total_timesteps},
    )
    state = restored.get("landscape")
    if state is not None and "runner" in restored:  # a checkpoint of the callback's attributes, before state_dict
        state = {"plane": state.get("plane"), "last_digest": state.get("_last_digest"), **restored["runner"]}
    if state is not None:
        cb.load_state_dict(state)
    return cb


def train_sb3(cfg: Config, make: EnvFactory, horizon: int | None, run_dir: Path, folder: RunFolder,
              resume: tuple[Path, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Train ``cfg.algo`` with the :class:`~landscape_gym.callbacks.LandscapeCallback`; returns the summary entries.

    Args:
        cfg: the run's config (``cfg.algo`` one of the configs of :mod:`landscape_gym.cli.algos`).
        make: the run's env factory (training copies, and the callback's own evaluation copies).
        horizon: the episode length in control steps (the env's own time limit when not set).
        run_dir: where everything is written (``tb/``, ``landscapes/``, ``checkpoints/``, ``model.zip``, ...).
        folder: the run folder's checkpoints.
        resume: the checkpoint to go on from (:meth:`RunFolder.prepare <landscape_gym.cli.resume.RunFolder.prepare>`).
    """
    algo: SB3Config = cfg.algo
    tb_dir = run_dir / "tb" / f"{algo.name}_1"
    if resume is None:
        venv = _make_venv(make, algo.n_envs)
        model = sb3_class(algo.name)(env=venv, seed=cfg.seed, device=cfg.device, verbose=0, **sb3_kwargs(algo))
        extra: dict[str, Any] = {}
    else:
        model, venv, extra = _load(cfg, make, resume[0])
        drop_numbered_after(run_dir / "landscapes", "step-", int(model.num_timesteps))  # made again, identically
        log.info("resuming at step %d of %d from %s", model.num_timesteps, cfg.total_timesteps, resume[0])
    callbacks = extra.get("callbacks", {})
    desc = f"{algo.name.upper()} on {cfg.env.id}"
    curve = _best_return_callback(run_dir / "curve.npz", cfg, callbacks.get("curve"), desc)
    landscape = _landscape_callback(cfg, make, horizon, run_dir, callbacks)
    curve.slices = lambda: _slices_text(landscape)
    rest = cfg.total_timesteps - int(model.num_timesteps)
    if rest > 0:
        done = int(model.num_timesteps)
        model.set_logger(_logger(tb_dir, done if resume else None, extra.get("pending"), _redo_from(callbacks)))
        ckpt = _checkpoint_callback(cfg.checkpoint_every or slice_every(cfg), done,
                                    lambda: _save(folder, model, curve, landscape))
        model.learn(rest, callback=[curve, landscape, ckpt], reset_num_timesteps=resume is None)
        _save(folder, model, curve, landscape, final=True)
    if cfg.save_model:
        _atomic_model_save(model, run_dir / "model.zip")
    out: dict[str, Any] = {"best_return": curve.best, "simulated_steps": int(model.num_timesteps),
                           "landscape_slices": len(landscape.snapshots), "tensorboard": str(tb_dir)}
    writer = getattr(landscape, "writer", None) or tb_dir
    out.update(_final_slice(cfg, model, make, horizon, run_dir, writer))
    if math.isfinite(curve.best):  # the HParams tab's metric beside the final slice's
        log_results(writer, {"best_return": curve.best}, int(model.num_timesteps))
    if rest > 0:
        model.logger.close()
    venv.close()
    return out


def _atomic_model_save(model: Any, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp.zip")
    model.save(tmp)
    tmp.replace(path)


def _final_slice(cfg: Config, model: Any, make: EnvFactory, horizon: int | None, run_dir: Path,
                 writer: Any) -> dict[str, Any]:
    """The finer slice around the trained policy on ``landscape.plane`` (kept when a complete one is on disk), in
    TensorBoard too; a Hessian plane's eigenvalues and κ go to the log.

    ``writer`` is the callback's :class:`~landscape_gym.callbacks.LandscapeTensorBoardWriter` (its colour scale
    goes on to the final slice) or, when training did not run in this process, the TensorBoard folder.
    """
    from landscape_gym.cli.train_common import hessian_text, interactive, policy_objective, slice_plane
    from landscape_gym.grid.slicing import EmptySliceError, take_slice

    ls_cfg = cfg.landscape
    if not ls_cfg.final_resolution:
        return {}
    stem = run_dir / "final_landscape"
    ls = load_complete_landscape(stem)
    if ls is None:
        f = policy_objective(model, make, n_episodes=ls_cfg.final_episodes or ls_cfg.episodes, max_steps=horizon,
                             deterministic=ls_cfg.deterministic, seed=slice_seed(cfg))
        try:
            directions, meta = slice_plane(f, ls_cfg.plane, seed=slice_seed(cfg), warn=log.warning,
                                           normalization=slice_normalization(ls_cfg.normalization, policy=True))
            ls = take_slice(f, directions, extent=ls_cfg.extent, resolution=ls_cfg.final_resolution,
                            batch_size=ls_cfg.final_resolution, progress=cfg.progress and interactive(),
                            center_name="trained policy",
                            metadata={"kind": "policy", "algorithm": type(model).__name__, **meta}).landscape
        except EmptySliceError as err:  # the trained model is saved: the run's results stand without its slice
            log.warning("final slice skipped: %s", err)
            return {"final_landscape": None, "final_landscape_error": str(err)}
        finally:
            f.close()
        if "hessian" in ls.metadata:
            log.info("final slice: %s", hessian_text(ls.metadata["hessian"]))
        plane = "" if ls_cfg.plane == "random" else ", Hessian plane"
        title = f"{cfg.algo.name.upper()} {cfg.env.id}, horizon {horizon_text(cfg, horizon)}{plane}"
        log_final(writer, ls, int(model.num_timesteps), title, cfg.landscape.color_limits)
        save_landscape(ls, stem, ls_cfg.blur, title, diagnostics=ls_cfg.diagnostics)
    return {"final_landscape": str(stem.with_suffix(".npz")), "final_center_return": ls.center_value}
