"""The ``landscape-gym`` command: train an SB3 algorithm or CMA-ES on any Gymnasium env and log landscapes as it goes.

    landscape-gym algo=sac env=hopper horizon_s=5                      # one run
    landscape-gym -m algo=ppo,sac,cmaes horizon_s=1,5,10,20 seed=0,1,2 hydra/launcher=local2   # a sweep
    landscape-gym experiment=pendulum_study                             # the paper's pendulum figures
    landscape-gym --cfg job                                             # print the composed config
    landscape-gym algo=td3 hydra.run.dir=outputs/my_run                 # rerun it to resume (resume=false: over)

Everything a run writes goes into its Hydra run dir:

=========================  ===================================================================================
``tb/<algo>_1/``           TensorBoard: training curves, ``charts/best_return``, ``landscape/*`` (slice image,
                           mesh, center/best value, κ_2D, optimum count) at every logged slice, the final slice
``landscapes/``            every logged slice (``.npz`` + ``.json``) with its snapshot (model or CMA mean)
``checkpoints/``           the last checkpoint (what a rerun resumes from: :mod:`landscape_gym.cli.resume`)
``final_landscape.*``      a finer slice around the trained policy / best trajectory (npz, json, png)
``model.zip``              the trained SB3 model (``trajectory.npz``: CMA-ES's best action sequence)
``curve.npz``              best return so far against simulated steps (Fig. 17/18)
``summary.json``           what ran, how long, the final numbers
``app.log``                the run's log (its last lines: where everything is)
``.hydra/``                the composed config (``config.yaml``), overrides, and ``resolved_config.yaml`` here
=========================  ===================================================================================

:func:`train` reads top to bottom: threads, budget, env factory (the wrapper stack is spelled out as data by
:func:`~landscape_gym.cli.run_env.env_factory_from_config`), the optimizer with its landscape callback or hook
(:func:`~landscape_gym.cli.train_sb3.train_sb3`, :func:`~landscape_gym.cli.train_cmaes.train_cmaes`), the summary.
:func:`main` is the console command; ``_run`` is the Hydra task: it validates the composed config (a bad value is
one line on stderr and exit code 1, before anything runs), decides whether the run folder resumes
(:class:`~landscape_gym.cli.resume.RunFolder`), trains and reports (logged: the console and ``app.log``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from landscape_gym.cli.config import Config, register_configs, validate
from landscape_gym.cli.console import (
    composed,
    fail,
    file_system_message,
    one_line_compose_errors,
    quiet_third_party_noise,
    refused_by_file_system,
)
from landscape_gym.cli.resume import ConfigError, RunFolder, run_fingerprint
from landscape_gym.cli.run_env import env_factory_from_config, horizon_steps_of
from landscape_gym.cli.train_cmaes import train_cmaes
from landscape_gym.cli.train_sb3 import train_sb3

__all__ = ["CONFIG_NAME", "CONFIG_PATH", "main", "train"]

CONFIG_PATH = "pkg://landscape_gym.conf"
CONFIG_NAME = "config"

log = logging.getLogger("landscape_gym.cli.run")


def train(cfg: Config, run_dir: Path, folder: RunFolder | None = None) -> dict[str, Any]:
    """One run: train ``cfg.algo`` on ``cfg.env`` with landscapes, write everything into ``run_dir``.

    ``folder`` holds the run's checkpoints (default: ``run_dir``'s, resuming as ``cfg.resume`` says).
    """
    import torch  # noqa: F401  (imported first: pin_threads limits torch's threads when it is loaded)

    from landscape_gym.common.threads import pin_threads

    # One thread per process: torch's default thread count made PPO 8x slower on this project's 2-core
    # machines (the threads of parallel jobs fight over the cores); parallelism comes from the launcher.
    pin_threads(cfg.threads)
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    if cfg.run == "pendulum_study":
        from landscape_gym.studies.pendulum import run_pendulum_study

        summary = run_pendulum_study(run_dir, resolution=cfg.pendulum_study.resolution,
                                     horizons=tuple(cfg.pendulum_study.horizons), progress=cfg.progress)
        return {"run": "pendulum_study", "seconds": time.perf_counter() - t0, "kappa": summary.get("kappa")}

    # One budget unit for every method: simulated control steps.
    cfg.total_timesteps = int(cfg.budgets.get(cfg.algo.name, cfg.total_timesteps))
    # Resume from the folder's last checkpoint, or start over with the folder cleared.
    if folder is None:
        from omegaconf import OmegaConf

        folder = RunFolder(run_dir, run_fingerprint(OmegaConf.to_container(OmegaConf.structured(cfg))))
    resume = folder.prepare(cfg.resume)
    # The env: the base env at its control rate and horizon, then the wrapper stack, as one picklable factory.
    horizon = horizon_steps_of(cfg)
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=horizon, seed=cfg.seed)
    if horizon is None:  # the env's own time limit: the real one goes into titles and the summary
        horizon = _own_time_limit(make)
    # The optimizer with its landscapes, the final slice around its result.
    train_algo = train_cmaes if cfg.algo.name == "cmaes" else train_sb3
    out = train_algo(cfg, make, horizon, run_dir, folder, resume)
    return {"run": "train", "algo": str(cfg.algo.name), "env": cfg.env.name, "env_id": cfg.env.id,
            "horizon_s": cfg.horizon_s, "horizon_steps": horizon, "seed": cfg.seed,
            "total_timesteps": cfg.total_timesteps, "resumed_from": None if resume is None else str(resume[0]),
            "seconds": time.perf_counter() - t0, **out}


def _own_time_limit(make: Any) -> int | None:
    probe = make()
    try:
        return getattr(probe.spec, "max_episode_steps", None)
    finally:
        probe.close()


# -- the command --------------------------------------------------------------------------------------------
def _report(summary: dict[str, Any], run_dir: Path, tb_root: Path) -> None:
    """The run's last lines, logged: on the console and in ``app.log``."""
    log.info("landscape-gym: done in %.1f s", summary["seconds"])
    if summary["run"] == "train":
        log.info("  %s on %s, horizon %s steps: best return %.4g after %d simulated steps, %d landscape slices "
                 "logged%s", summary["algo"], summary["env_id"], summary["horizon_steps"], summary["best_return"],
                 summary["simulated_steps"], summary["landscape_slices"],
                 ", resumed" if summary.get("resumed_from") else "")
    log.info("  results: %s", run_dir)
    if summary["run"] != "train":
        log.info("    %d figures (*.png), summary.json, landscapes/", len(list(run_dir.glob("*.png"))))
        return
    for name in ("final_landscape.png", "landscapes", "model.zip", "trajectory.npz", "curve.npz", "summary.json"):
        if (run_dir / name).exists():
            log.info("    %s", name)
    log.info("  view them: tensorboard --logdir %s", tb_root)


def _run(cfg_node: Any) -> dict[str, Any]:
    """The Hydra task: a user's error at any stage is one line on stderr and exit code 1 (:func:`_one_line_errors`)."""
    from hydra.core.hydra_config import HydraConfig

    composed()  # the config is composed: stderr goes through from here on
    quiet_third_party_noise()  # again in a launcher's job process (joblib, Slurm, Ray), where main() did not run
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    with _one_line_errors(run_dir):
        return _checked_run(cfg_node, run_dir)


@contextlib.contextmanager
def _one_line_errors(run_dir: Path) -> Iterator[None]:
    """The errors a user causes, whenever they come, as one line and exit code 1
    (:func:`~landscape_gym.cli.console.fail`; ``HYDRA_FULL_ERROR=1``: raised, traceback and all).

    They are a :class:`~landscape_gym.cli.resume.ConfigError` (a setting found wrong after composition: a run folder
    of another config, ...) and an ``OSError`` of the file system
    (:func:`~landscape_gym.cli.console.refused_by_file_system`: a full disk, a read-only folder, no permission),
    named by its path. Anything else (a bug) keeps its traceback
    (Hydra prints it: ``hydra/_internal/utils.py::run_and_report``).
    """
    try:
        yield
    except ConfigError as e:
        fail("landscape-gym", e)
    except OSError as e:
        if not refused_by_file_system(e):
            raise
        fail("landscape-gym", e, message=file_system_message(e, run_dir))


def _checked_run(cfg_node: Any, run_dir: Path) -> dict[str, Any]:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from omegaconf import OmegaConf
    from omegaconf.errors import MissingMandatoryValue

    try:
        # ranges, budgets, cross-field rules, the env id and the horizon, then the env made once with its wrappers
        # and its action space against the algorithm: before anything is trained
        validate(cfg_node)
    except (ValueError, TypeError) as e:
        fail("landscape-gym", e)
    except MissingMandatoryValue as e:  # a ??? of the config (env=gym without env.id)
        fail("landscape-gym", e, message=f"`{e.full_key}` is required and has no value: give {e.full_key}=...")
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    tb_root = Path(hc.sweep.dir) if multirun else run_dir
    (run_dir / ".hydra").mkdir(parents=True, exist_ok=True)
    (run_dir / ".hydra" / "resolved_config.yaml").write_text(OmegaConf.to_yaml(cfg_node, resolve=True))
    folder = RunFolder(run_dir, run_fingerprint(OmegaConf.to_container(cfg_node, resolve=True)))
    cfg: Config = OmegaConf.to_object(cfg_node)  # dataclass instances from here on
    summary = train(cfg, run_dir, folder)
    summary["run_dir"] = str(run_dir)
    if cfg.run == "train":  # the pendulum study writes its own summary.json
        from landscape_gym.common.atomic_files import atomic_write_bytes

        atomic_write_bytes(run_dir / "summary.json", json.dumps(summary, indent=2, default=str).encode())
    _report(summary, run_dir, tb_root)
    return summary


def main() -> None:
    """Entry point of the ``landscape-gym`` console command (a Hydra app)."""
    import hydra

    quiet_third_party_noise()
    register_configs()
    with one_line_compose_errors("landscape-gym"):
        hydra.main(config_path=CONFIG_PATH, config_name=CONFIG_NAME, version_base="1.3")(_run)()


if __name__ == "__main__":
    main()
