"""A landscape of a saved checkpoint, computed offline: ``landscape-gym-slice PATH --resolution 101``.

Holds:

- :class:`Checkpoint`, :func:`open_checkpoint`: a file a run wrote (an SB3 ``model.zip``, the final one or a
  snapshot under ``landscapes/step-*/``, CMA-ES's ``trajectory.npz``, or a CMA-ES snapshot folder
  ``landscapes/generation-<n>/``) opened as an objective centred at it. Inside
  a ``landscape-gym`` run folder the env, wrappers and horizon come from the run's ``.hydra/`` (found in a parent
  folder by :func:`find_run_config`), composed again with the shipped configs and the overrides given, validated,
  and built by :func:`~landscape_gym.cli.run_env.env_factory_from_config` as in the run; the directions' seed and
  normalization are read as the run read them (:mod:`landscape_gym.cli.train_common`). A snapshot folder of a drop-in
  :class:`~landscape_gym.callbacks.LandscapeCallback` (``step-<N>/`` with ``model.zip`` and ``snapshot.json``, no
  ``.hydra/``) rebuilds its eval env from the snapshot's record
  (:func:`~landscape_gym.envs.factory.as_env_factory`), with the settings the callback used. ``landscape-gym-lines``
  (:mod:`landscape_gym.cli.lines`) opens its checkpoints the same way.
- :func:`check_model_algorithm`: a ``model.zip`` is refused unless SB3 saved in it a model of the algorithm its
  ``snapshot.json`` (or its run's ``algo``) names; the algorithm a slice records is the file's.
- :func:`slice_checkpoint`, :func:`slice_snapshot`: a slice of one, on random directions or on the plane of the two
  extreme Hessian eigenvectors (``plane="hessian"``), saved as ``<out>/landscape.npz`` + ``.json`` and
  ``landscape.png`` (contour and surface; ``--blur 1`` as the paper's supplement). A snapshot folder (SB3's
  ``step-<N>/``, the CMA-ES hook's ``generation-<n>/``) is sliced by default on the plane its slice was logged on
  (``plane.npz``, :func:`~landscape_gym.callbacks.slice_spec.load_plane_record`: the same center and directions,
  not drawn again) with the evaluation settings of its ``snapshot.json``: at the logged resolution it reproduces
  the logged values, at ``k·(n-1)+1`` points per axis the logged grid is every k-th point. ``new_plane=True``
  (``--new-plane``) draws a fresh plane at the snapshot instead.
- :func:`main`: the command line. Options and ``key=value`` overrides may come in any order
  (``parse_intermixed_args``). A bad option, a misspelt override, a missing, truncated or foreign file is one line
  on stderr naming the option, key or path (exit code 1); ``HYDRA_FULL_ERROR=1`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.cli.choices import Normalization
from landscape_gym.cli.config import PLANES
from landscape_gym.cli.console import OneLineParser
from landscape_gym.cli.run_env import env_factory_from_config, horizon_steps_of
from landscape_gym.cli.train_common import (
    policy_objective,
    save_landscape,
    slice_normalization,
    slice_plane,
    slice_seed,
)
from landscape_gym.common.validation import check_bool, check_choice, check_int, check_number, check_seed
from landscape_gym.grid.slicing import policy_landscape as policy_landscape  # deprecated, still importable here
from landscape_gym.grid.slicing import take_slice
from landscape_gym.grid.slicing import trajectory_landscape as trajectory_landscape  # deprecated, as above

__all__ = ["Checkpoint", "check_model_algorithm", "find_run_config", "main", "open_checkpoint", "slice_checkpoint",
           "slice_snapshot"]

COMMAND = "landscape-gym-slice"
CENTER_NAME = "checkpoint"
"""The center name of an offline slice (``metadata["center"]``): the saved parameters it is taken around."""


def find_run_config(path: str | Path) -> Path:
    """The ``.hydra/config.yaml`` of the run that wrote ``path`` (searched in its folder and the parents)."""
    p = Path(path).resolve()
    for folder in [p, *p.parents] if p.is_dir() else list(p.parents):
        candidate = folder / ".hydra" / "config.yaml"
        if candidate.exists():
            return candidate
    raise FileNotFoundError(
        f"no .hydra/config.yaml above {path} and no snapshot.json beside it: give a file inside a landscape-gym run "
        "dir or a LandscapeCallback snapshot folder (they say which env, wrappers and horizon it was trained on)"
    )


def _load_run_config(path: Path, overrides: list[str]) -> Any:
    """The run's config composed again (its own overrides, then ``overrides``), validated, as dataclasses."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from landscape_gym.cli.config import register_configs, validate

    saved = path.parent / "overrides.yaml"
    try:
        run_overrides = list(OmegaConf.load(saved)) if saved.exists() else []
    except Exception as e:
        raise ValueError(f"{saved} cannot be read as the run's overrides ({' '.join(str(e).split())})") from None
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="landscape_gym.conf", version_base="1.3"):
            cfg = compose("config", overrides=[*run_overrides, *overrides])
    except (HydraException, OmegaConfBaseException) as e:
        given = ", ".join(overrides) or "none"
        raise ValueError(f"the overrides ({given}) do not compose with the run's config: "
                         f"{' '.join(_messages(e))}") from None
    finally:
        GlobalHydra.instance().clear()
    validate(cfg)
    return OmegaConf.to_object(cfg)


def _messages(e: BaseException | None) -> list[str]:
    """The messages of an exception and its causes (Hydra's says which override, OmegaConf's which key)."""
    out: list[str] = []
    while e is not None:
        lines = [ln for ln in str(e).splitlines() if not ln.strip().startswith(("reference_type", "object_type"))]
        text = " ".join(" ".join(lines).split())
        if text and text not in out:
            out.append(text)
        e = e.__cause__ or e.__context__
    return out


def _check_file(path: Path) -> Path:
    """``path`` exists, is a file, and is what its suffix says (a zip archive for ``.zip`` and ``.npz``)."""
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    if path.is_dir():  # a snapshot folder or a run folder: its model.zip, CMA-ES's trajectory.npz or mean
        for name in ("model.zip", "trajectory.npz", *(("center.npy",) if (path / "snapshot.json").is_file() else ())):
            if (path / name).is_file():
                return _check_file(path / name)
        raise ValueError(f"{path} is a folder without a model.zip or trajectory.npz: give a model.zip, a "
                         "trajectory.npz, a run folder or a snapshot folder (step-<N>/)")
    if path.suffix == ".npy" and path.name == "center.npy" and (path.parent / "snapshot.json").is_file():
        return path  # the mean of a CMA-ES snapshot folder (np.save files are no zip archives)
    if path.suffix not in (".zip", ".npz"):
        raise ValueError(f"{path}: give an SB3 model .zip, a trajectory .npz or a snapshot folder")
    if not zipfile.is_zipfile(path):  # np.savez files are zip archives too
        raise ValueError(f"{path} is not a zip archive (truncated, or another kind of file): not a "
                         f"{'model.zip' if path.suffix == '.zip' else 'trajectory.npz'} written by a run")
    return path


def _saved_data(path: Path) -> dict[str, Any] | None:
    """The ``data`` JSON of an SB3 ``model.zip`` (its attributes and policy class), or None where there is none."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return None
    return data if isinstance(data, dict) else None


def check_model_algorithm(path: str | Path, algorithm: str, source: str) -> str:
    """The SB3 algorithm of the ``model.zip`` at ``path``, refused unless it is the ``algorithm`` ``source`` names.

    The algorithm is read from what SB3 saved in the file (:func:`~landscape_gym.cli.algos.saved_algorithms`), not
    from ``algorithm``: SB3 loads an A2C model as PPO without a word (both save an actor-critic policy), and a slice
    would then record the wrong algorithm. ``source`` says where ``algorithm`` comes from (``"snapshot.json"``,
    ``"the run's algo"``). Raises ``ValueError`` naming both algorithms and the file; returns ``algorithm`` (upper
    case). A file whose ``data`` cannot be read is left to the loader, which names it.
    """
    from landscape_gym.cli.algos import saved_algorithms

    name = str(algorithm).upper()
    data = _saved_data(Path(path))
    if data is None:
        return name
    found = saved_algorithms(data)
    if name not in found:
        real = " or ".join(found) if found else "an algorithm whose actor slices cannot read"
        raise ValueError(f"{path} holds a model of {real}, but {source} says {name}: give the model.zip saved with "
                         "it, or correct the algorithm it names")
    return name


def _load_model(path: Path, algorithm: str, env: Any = None) -> Any:
    """The SB3 model of ``algorithm`` ("PPO", "ppo", ...) in ``path``; a file SB3 cannot read names the path."""
    import stable_baselines3

    from landscape_gym.objectives.sb3_actor import SUPPORTED_ALGORITHMS

    name = str(algorithm).upper()
    cls = getattr(stable_baselines3, name, None)
    if name not in SUPPORTED_ALGORITHMS or cls is None:
        raise ValueError(f"{path} is a model of {algorithm!r}; slices read the actor of "
                         f"{', '.join(a for a in SUPPORTED_ALGORITHMS if hasattr(stable_baselines3, a))}")
    try:
        return cls.load(path, env=env, device="cpu")
    except Exception as e:  # a zip of something else: SB3's own KeyError / BadZipFile / pickle errors name no file
        raise ValueError(f"{path} could not be loaded as an SB3 {name} model ({' '.join(str(e).split())})") from None


def _check_model_env(path: Path, model: Any, make: Any, env_source: str) -> None:
    """Refuse a model trained on another env than ``make``'s (``env_source``: where that env comes from, in words):
    its saved observation and action spaces must be the env's, or the slice would be of some other task."""
    from landscape_gym.objectives.sb3_actor import same_space

    env = make()
    try:
        obs, act = env.observation_space, env.action_space
    finally:
        env.close()
    model_obs, model_act = model.observation_space, model.action_space
    obs_ok = type(obs) is type(model_obs) and getattr(obs, "shape", None) == getattr(model_obs, "shape", None)
    if not (obs_ok and same_space(act, model_act)):
        raise ValueError(f"{path} is a model of an env with {model_obs} observations and {model_act} actions, but "
                         f"{env_source} has {obs} and {act}: give a checkpoint of a run on that env")


@dataclass
class Checkpoint:
    """A saved checkpoint opened as an objective on the env it was trained on, with the run's slice settings.

    ``path``: the ``model.zip`` or ``trajectory.npz``; ``objective``: an
    :class:`~landscape_gym.objectives.policy.SB3PolicyObjective` or a
    :class:`~landscape_gym.objectives.trajectory.TrajectoryObjective` centred at its parameters; ``kind``:
    ``"policy"`` or ``"trajectory"``; ``algorithm``: the SB3 class name (``"PPO"``) or ``"cmaes"``; ``title``: its
    name in figure titles; ``extent``, ``seed``, ``normalization``: the run's slice half-width, direction seed and
    normalization (``"auto"`` resolved). For a snapshot folder: ``snapshot`` (its ``snapshot.json``), ``logged``
    (the plane its slice was logged on, when asked for and found), ``run`` (the run in words, ``"PPO
    Pendulum-v1"``), ``where`` (``"step 39,321"``, ``"generation 10 (step 12,345)"``) and ``center_name`` (what
    the logged slice calls its center). Made by :func:`open_checkpoint`; close it (or use ``with``).
    """

    path: Path
    objective: Any
    kind: str
    algorithm: str
    title: str
    extent: float
    seed: int
    normalization: str
    snapshot: dict[str, Any] | None = None
    logged: Any = None
    run: str = ""
    where: str = ""
    center_name: str = "checkpoint"

    @property
    def metadata(self) -> dict[str, Any]:
        """What a slice of it records about it (``kind``, and the algorithm of a policy)."""
        return {"kind": "policy", "algorithm": self.algorithm} if self.kind == "policy" else {"kind": "trajectory"}

    def batch_size(self, resolution: int) -> int:
        """Grid points per objective call: a row for a policy, the whole grid for a trajectory."""
        return resolution if self.kind == "policy" else resolution * resolution

    def vector_of(self, path: str | Path) -> np.ndarray:
        """The parameter vector of another checkpoint of the same kind (e.g. a later one of the same run)."""
        path = _check_file(Path(path))
        if path.suffix != self.path.suffix:
            raise ValueError(f"{path} and {self.path} are checkpoints of two kinds (an SB3 model.zip and a "
                             "trajectory.npz): give two of one kind")
        if self.kind == "trajectory":
            return _read_trajectory(path, None)[0]
        from landscape_gym.objectives.sb3_actor import inspect_actor

        algorithm = check_model_algorithm(path, self.algorithm, f"the first checkpoint ({self.path})")
        return inspect_actor(_load_model(path, algorithm)).parameters()

    def close(self) -> None:
        """Close the objective (its env copies)."""
        self.objective.close()

    def __enter__(self) -> Checkpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _read_trajectory(path: Path, horizon: int | None) -> tuple[np.ndarray, int | None]:
    """The action sequence ``x`` of a ``trajectory.npz`` and its horizon (default ``horizon``)."""
    try:
        with np.load(path) as z:
            if "x" not in z.files:
                raise ValueError(f"{path} is not a trajectory file (no array 'x'); give a trajectory.npz or model.zip")
            return z["x"], int(z["horizon_steps"]) if "horizon_steps" in z.files else horizon
    except (OSError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path} cannot be read as a trajectory.npz ({e})") from None


def _trajectory_objective(path: Path, cfg: Any, horizon: int | None, x: np.ndarray | None = None) -> Any:
    """The objective of the run that wrote the ``trajectory.npz`` at ``path``, centred at its ``x`` (or at ``x``,
    on ``horizon`` steps, when given: a CMA-ES snapshot's mean)."""
    from landscape_gym.cli.train_cmaes import spline_knots_of
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    if x is None:
        x, horizon = _read_trajectory(path, horizon)
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=horizon, seed=cfg.seed)
    f = TrajectoryObjective(make, horizon_steps=horizon, parameterization=str(cfg.algo.parameterization),
                            n_knots=spline_knots_of(cfg, make, horizon), engine=str(cfg.algo.engine), threads=1,
                            seed=cfg.seed)
    if x.shape != (f.dim,):
        f.close()
        raise ValueError(f"{path}: x has shape {x.shape} but the run's objective takes ({f.dim},)")
    f.center = np.asarray(x, dtype=np.float64)
    return f


def _step_words(doc: dict[str, Any]) -> str:
    """Where in training a snapshot was taken, in words: ``"step 39,321"``, ``"generation 10 (step 12,345)"``."""
    if doc.get("algorithm") == "cmaes":
        kind = str(doc.get("step_kind", "generation")).replace("_", " ")
        gen = f"generation {int(doc.get('generation', 0)):,}"
        return gen if kind == "generation" else f"{gen} ({kind} {int(doc.get('step', 0)):,})"
    return f"step {int(doc['timesteps']):,}"


def _snapshot_fields(folder: Path, doc: dict[str, Any], run: str, center_name: str,
                     logged_plane: bool) -> dict[str, Any]:
    """The :class:`Checkpoint` fields of a snapshot folder: its document, its logged plane (when asked for), the
    run and the step in words, what the logged slice calls its center."""
    from landscape_gym.callbacks.slice_spec import load_plane_record

    logged = load_plane_record(folder) if logged_plane else None
    return {"snapshot": doc, "logged": logged, "run": run, "where": _step_words(doc), "center_name": center_name}


def _open_snapshot(path: Path, extent: float | None, episodes: int | None, seed: int | None,
                   normalization: str | None, logged_plane: bool = False) -> Checkpoint:
    """The ``model.zip`` of a callback snapshot folder, on the eval env and settings of its ``snapshot.json``."""
    from landscape_gym.callbacks.snapshot import load_snapshot_document
    from landscape_gym.envs.factory import as_env_factory

    doc = load_snapshot_document(path.parent)
    ls_doc = dict(doc["landscape"])
    try:
        make = as_env_factory(doc["eval_env"], name=f"eval_env of {path.parent / 'snapshot.json'}")
    except (ValueError, TypeError) as e:
        raise ValueError(f"{path.parent / 'snapshot.json'}: its eval env cannot be rebuilt ({e})") from None
    algorithm = check_model_algorithm(path, doc["algorithm"], f"{path.parent / 'snapshot.json'}")
    fields = _snapshot_fields(path.parent, doc, f"{algorithm} {getattr(make, 'id', None) or 'eval env'}", "policy",
                              logged_plane)
    _refuse_new_plane_options(fields["logged"], path.parent, seed, normalization)
    model = _load_model(path, algorithm)
    _check_model_env(path, model, make, f"the eval env of {path.parent / 'snapshot.json'}")
    vn = path.parent / "vecnormalize.pkl"
    if vn.exists():
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        model.set_env(VecNormalize.load(str(vn), DummyVecEnv([make])))
    seed = int(ls_doc.get("seed", 0)) if seed is None else seed
    f = policy_objective(model, make, n_episodes=episodes or int(ls_doc.get("n_episodes", 1)),
                          deterministic=bool(ls_doc.get("deterministic", True)), seed=seed,
                          max_steps=ls_doc.get("max_steps"))
    title = f"{fields['run']}, {fields['where']}"
    return Checkpoint(path=path, objective=f, kind="policy", algorithm=algorithm, title=title,
                      extent=float(ls_doc.get("extent", 1.0) if extent is None else extent), seed=seed,
                      normalization=slice_normalization(normalization or ls_doc.get("normalization", "filter"),
                                                        policy=True), **fields)


def _refuse_new_plane_options(logged: Any, folder: Path, seed: int | None, normalization: str | None) -> None:
    """``--seed`` and ``--normalization`` draw directions: refused where the snapshot's logged plane is used."""
    if logged is None:
        return
    given = [name for name, value in (("--seed", seed), ("--normalization", normalization)) if value is not None]
    if given:
        raise ValueError(f"{' and '.join(given)} draw new directions, but {folder} is sliced on the plane its slice "
                         f"was logged on ({logged.source}): add --new-plane for a fresh plane, or leave "
                         f"{' and '.join(given)} out")


def _open_run_checkpoint(path: Path, run_config: Path, overrides: list[str], extent: float | None,
                         episodes: int | None, seed: int | None, normalization: str | None,
                         logged_plane: bool = False) -> Checkpoint:
    """A checkpoint inside a ``landscape-gym`` run folder, on the run's config composed again with ``overrides``.

    A snapshot's ``model.zip`` (``snapshot.json`` beside it) is evaluated as its logged slice was: the episodes,
    seed, horizon and determinism of its ``snapshot.json``, not the final slice's; with ``logged_plane`` its
    logged plane is read too."""
    from landscape_gym.callbacks.snapshot import load_snapshot_document

    cfg = _load_run_config(run_config, overrides)
    horizon = horizon_steps_of(cfg)
    settings = {"extent": float(cfg.landscape.extent if extent is None else extent),
                "seed": slice_seed(cfg) if seed is None else seed}
    norm = normalization or cfg.landscape.normalization
    if path.suffix != ".zip":
        return Checkpoint(path=path, objective=_trajectory_objective(path, cfg, horizon), kind="trajectory",
                          algorithm="cmaes", title=f"CMA-ES {cfg.env.id} ({path.name})",
                          normalization=slice_normalization(norm, policy=False), **settings)
    if str(cfg.algo.name) == "cmaes":
        raise ValueError(f"{path} is an SB3 zip but its run trained 'cmaes'")
    algorithm = check_model_algorithm(path, str(cfg.algo.name), f"its run's config ({run_config}: algo)")
    doc = load_snapshot_document(path.parent) if (path.parent / "snapshot.json").is_file() else None
    fields: dict[str, Any] = {}
    n_episodes = episodes or cfg.landscape.final_episodes or cfg.landscape.episodes
    deterministic, max_steps = cfg.landscape.deterministic, horizon
    if doc is not None:  # a snapshot: evaluated as its slice was during training
        fields = _snapshot_fields(path.parent, doc, f"{algorithm} {cfg.env.id}", "policy", logged_plane)
        _refuse_new_plane_options(fields["logged"], path.parent, seed, normalization)
        ls_doc = doc["landscape"]
        n_episodes = episodes or int(ls_doc.get("n_episodes", cfg.landscape.episodes))
        deterministic = bool(ls_doc.get("deterministic", deterministic))
        max_steps = ls_doc.get("max_steps") or horizon
        if seed is None:
            settings["seed"] = int(ls_doc.get("seed", settings["seed"]))
    model = _load_model(path, algorithm)
    make = env_factory_from_config(cfg.env, cfg.wrappers, max_episode_steps=horizon, seed=cfg.seed)
    given = f" with {', '.join(overrides)}" if overrides else ""
    _check_model_env(path, model, make, f"its run's env (env.id={cfg.env.id} in {run_config}{given})")
    f = policy_objective(model, make, n_episodes=n_episodes, deterministic=deterministic, max_steps=max_steps,
                          seed=settings["seed"])
    title = f"{fields['run']}, {fields['where']}" if fields else f"{algorithm} {cfg.env.id} ({path.name})"
    return Checkpoint(path=path, objective=f, kind="policy", algorithm=algorithm, title=title,
                      normalization=slice_normalization(norm, policy=True), **settings, **fields)


def _open_cmaes_snapshot(path: Path, run_config: Path | None, overrides: list[str], extent: float | None,
                         seed: int | None, normalization: str | None, logged_plane: bool) -> Checkpoint:
    """The mean (``center.npy``) of a CMA-ES hook's snapshot folder as a trajectory objective: on the run's config
    inside a ``landscape-gym`` run folder, else rebuilt from the objective ``snapshot.json`` describes."""
    from landscape_gym.callbacks.snapshot import load_snapshot_document

    folder = path.parent
    doc = load_snapshot_document(folder)
    if doc["algorithm"] != "cmaes":
        raise ValueError(f"{path} is a CMA-ES mean, but {folder / 'snapshot.json'} says {doc['algorithm']!r}")
    try:
        x = np.asarray(np.load(path, allow_pickle=False), dtype=np.float64)
    except (OSError, ValueError, EOFError) as e:
        raise ValueError(f"{path} cannot be read as the CMA-ES mean of a snapshot ({e})") from None
    described = doc.get("objective") or {}
    what = described.get("env_id") or described.get("name") or "objective"
    fields = _snapshot_fields(folder, doc, f"CMA-ES {what}", "cmaes_mean", logged_plane)
    _refuse_new_plane_options(fields["logged"], folder, seed, normalization)
    ls_doc = doc["landscape"]
    if run_config is not None:
        cfg = _load_run_config(run_config, overrides)
        horizon = described.get("horizon_steps") or horizon_steps_of(cfg)
        f = _trajectory_objective(path, cfg, int(horizon), x=x)
        default_seed = slice_seed(cfg)
    else:
        if overrides:
            raise ValueError(f"overrides ({', '.join(overrides)}) change a run's config; {folder} is a snapshot "
                             "folder without one: use --extent, --seed, --normalization")
        f = _rebuilt_trajectory_objective(folder, described, x)
        default_seed = int(ls_doc.get("seed", 0))
    ext = ls_doc.get("extent", 1.0)
    return Checkpoint(path=path, objective=f, kind="trajectory", algorithm="cmaes",
                      title=f"{fields['run']}, {fields['where']}",
                      extent=float(ext[0] if isinstance(ext, list) else ext) if extent is None else extent,
                      seed=default_seed if seed is None else seed,
                      normalization=slice_normalization(normalization or ls_doc.get("normalization", "unit"),
                                                        policy=False), **fields)


def _rebuilt_trajectory_objective(folder: Path, described: dict[str, Any], x: np.ndarray) -> Any:
    """The :class:`~landscape_gym.objectives.trajectory.TrajectoryObjective` ``snapshot.json`` describes (its env,
    horizon, parameterization, knots, engine and seed), centred at ``x``; another objective cannot be rebuilt."""
    from landscape_gym.envs.factory import as_env_factory
    from landscape_gym.objectives.trajectory import TrajectoryObjective

    where = folder / "snapshot.json"
    if described.get("class") != "TrajectoryObjective" or not described.get("env"):
        raise ValueError(f"{where}: its objective ({described.get('class') or 'unknown'}) cannot be rebuilt from "
                         "the file (only a TrajectoryObjective on a described env can): slice it in Python with "
                         "load_plane_record and take_slice, or give a snapshot inside a landscape-gym run folder")
    try:
        make = as_env_factory(described["env"], name=f"objective env of {where}")
        f = TrajectoryObjective(make, horizon_steps=int(described["horizon_steps"]),
                                parameterization=str(described["parameterization"]),
                                n_knots=described.get("n_knots"), engine=str(described.get("engine", "auto")),
                                threads=1, seed=int(described.get("seed", 0)),
                                clip_actions=bool(described.get("clip_actions", False)))
    except (KeyError, ValueError, TypeError) as e:
        raise ValueError(f"{where}: its objective cannot be rebuilt ({e})") from None
    if x.shape != (f.dim,):
        f.close()
        raise ValueError(f"{folder / 'center.npy'}: shape {x.shape}, but the objective of {where} takes ({f.dim},)")
    f.center = x
    return f


def open_checkpoint(path: str | Path, *, overrides: list[str] | None = None, extent: float | None = None,
                    episodes: int | None = None, seed: int | None = None, normalization: str | None = None,
                    snapshot: bool | None = None, logged_plane: bool = False) -> Checkpoint:
    """The checkpoint at ``path`` (``model.zip``, a snapshot folder, ``trajectory.npz``) as a :class:`Checkpoint`.

    Inside a run folder the env, wrappers and horizon come from the run's ``.hydra/`` composed again with
    ``overrides``; without one, a ``snapshot.json`` beside the model gives them (``snapshot=True``: always read
    it). ``extent``, ``episodes``, ``seed`` and ``normalization`` default to the run's (the snapshot's) settings;
    a snapshot is evaluated with the settings of its logged slice. ``logged_plane``: also read the plane a
    snapshot's slice was logged on (``Checkpoint.logged``; then ``seed`` and ``normalization``, which draw new
    directions, are refused).
    """
    from landscape_gym.common.threads import pin_threads

    path = _check_file(Path(path))
    run_config = None
    if not snapshot:
        try:
            run_config = find_run_config(path)
        except FileNotFoundError:
            if not (path.parent / "snapshot.json").exists():
                raise
    pin_threads(1)
    if path.suffix == ".npy":  # a CMA-ES snapshot folder's mean (_check_file)
        return _open_cmaes_snapshot(path, run_config, list(overrides or []), extent, seed, normalization,
                                    logged_plane)
    if run_config is not None:
        return _open_run_checkpoint(path, run_config, list(overrides or []), extent, episodes, seed, normalization,
                                    logged_plane)
    if overrides:
        raise ValueError(f"overrides ({', '.join(overrides)}) change a run's config; {path.parent} is a "
                         "snapshot folder without one: use --extent, --episodes, --seed, --normalization")
    return _open_snapshot(path, extent, episodes, seed, normalization, logged_plane)


def _check_options(resolution: int, extent: float | None, episodes: int | None, seed: int | None,
                   blur: float | None, plane: str = "random", hessian: dict[str, Any] | None = None) -> None:
    check_int(resolution, "--resolution", low=3)  # three points per axis: the least a κ_2D fit needs
    check_number(extent, "--extent", low=0, low_open=True, optional=True)
    check_int(episodes, "--episodes", low=1, optional=True)
    check_seed(seed, "--seed", optional=True)
    check_number(blur, "--blur", low=0, low_open=True, optional=True)
    check_choice(plane, "--plane", PLANES)
    hessian = hessian or {}
    check_int(hessian.get("maxiter"), "--hessian-maxiter", low=1, optional=True)
    check_number(hessian.get("tol"), "--hessian-tol", low=0, optional=True)


def _extent_words(extent: Any) -> str:
    """``"±1"``, or ``"±1 × ±2"`` for two half-widths."""
    ea, eb = (extent[0], extent[1]) if isinstance(extent, list | tuple) else (extent, extent)
    return f"±{ea:g}" if ea == eb else f"±{ea:g} × ±{eb:g}"


def _logged_slice(ck: Checkpoint, resolution: int, extent: float | None, progress: bool) -> Any:
    """The slice of a snapshot on the plane its slice was logged on (``ck.logged``), centred where it was."""
    rec = ck.logged
    center = np.asarray(ck.objective.center, dtype=np.float64)
    gap = float(np.max(np.abs(center - rec.plane.center))) if center.shape == rec.plane.center.shape else np.inf
    scale = float(np.max(np.abs(rec.plane.center), initial=0.0))
    if not gap <= 1e-6 * max(scale, 1.0):  # float32 torch weights read back as float64 agree exactly
        raise ValueError(f"{ck.path} is not the center of the plane logged in {ck.path.parent} ({rec.source}: "
                         f"largest difference {gap:.3g}): the folder holds files of two snapshots; add --new-plane "
                         "to slice the checkpoint on a fresh plane")
    ext: Any = rec.extent if extent is None else extent
    ext = ext if isinstance(ext, tuple) and ext[0] != ext[1] else float(ext[0] if isinstance(ext, tuple) else ext)
    meta = {**ck.metadata, "plane_source": "logged", "timesteps": (ck.snapshot or {}).get("timesteps"),
            "logged": {"source": rec.source, "step": rec.step, "run": ck.run, "extent": list(rec.extent),
                       "resolution": list(rec.resolution)}}
    if ck.snapshot and ck.snapshot.get("algorithm") == "cmaes":
        meta["generation"] = ck.snapshot.get("generation")
    return take_slice(ck.objective, rec.plane, extent=ext, resolution=resolution,
                      batch_size=ck.batch_size(resolution), progress=progress, center_name=ck.center_name,
                      metadata=meta).landscape, ext


def _slice_on_new_plane(ck: Checkpoint, plane: str, resolution: int, progress: bool,
                        hessian: dict[str, Any] | None, warn: Callable[[str], None] | None) -> Any:
    """The landscape of the slice of ``ck`` on a plane drawn at it
    (:func:`~landscape_gym.cli.train_common.slice_plane`)."""
    directions, meta = slice_plane(ck.objective, plane, seed=ck.seed, normalization=ck.normalization,
                                   hessian=hessian, warn=warn)
    return take_slice(ck.objective, directions, extent=ck.extent, resolution=resolution,
                      batch_size=ck.batch_size(resolution), progress=progress, center_name=CENTER_NAME,
                      metadata={**ck.metadata, "plane_source": "new", **meta}).landscape


def slice_checkpoint(path: str | Path, *, out: str | Path | None = None, resolution: int = 51,
                     extent: float | None = None, episodes: int | None = None, seed: int | None = None,
                     normalization: str | None = None, blur: float | None = None, progress: bool = True,
                     overrides: list[str] | None = None, plane: str = "random", hessian: dict[str, Any] | None = None,
                     warn: Callable[[str], None] | None = None, snapshot: bool | None = None,
                     diagnostics: bool = False, new_plane: bool = False) -> Path:
    """A slice by :func:`~landscape_gym.grid.slicing.take_slice` of the checkpoint at ``path`` on its logged plane or
    a new one, saved with its figure; returns the ``landscape.npz`` written under ``out``.

    A snapshot folder (``step-<N>/``, ``generation-<n>/``, or the ``model.zip`` in one) is sliced on the plane its
    slice was logged on (its ``plane.npz``, or the ``landscape.npz`` of a folder written before it), around the
    same center, over the logged extent (``extent`` widens or narrows it), with the evaluation settings of its
    ``snapshot.json``: at the logged resolution the values are the logged ones, and at ``k·(n-1)+1`` points per
    axis the logged grid is every k-th point (``metadata["plane_source"]`` is ``"logged"``). ``seed`` and
    ``normalization`` draw new directions and are refused there; ``new_plane=True`` (or a snapshot with no logged
    plane, said through ``warn``) draws a fresh random plane at the checkpoint instead.

    Otherwise ``extent``, ``episodes``, ``seed`` and ``normalization`` default to the run's landscape settings (a
    snapshot folder without a run config above it: its ``snapshot.json``'s). ``plane``
    (:data:`~landscape_gym.cli.config.PLANES`): random directions, or ``"hessian"``: the two extreme Hessian
    eigenvectors at the checkpoint (:func:`~landscape_gym.cli.train_common.slice_plane`; ``hessian``: ``maxiter``,
    ``tol``; its CurvatureWarnings go to ``warn``), with the eigenvalues and κ in ``metadata["hessian"]``. Output:
    ``<out>/landscape.npz``, ``.json``, ``.png`` (default ``out``: next to the checkpoint), and with ``diagnostics``
    ``landscape_diagnostics.png`` (the slice beside each point's episode length, terminated fraction and standard
    error). The figure's title names the run, the step and the plane (``"PPO HalfCheetah-v5, step 39,321, logged
    random plane, ±1"``).
    """
    _check_options(resolution, extent, episodes, seed, blur, plane, hessian)
    new_plane = check_bool(new_plane, "new_plane")
    logged_plane = plane == "random" and not new_plane
    with open_checkpoint(path, overrides=overrides, extent=extent, episodes=episodes, seed=seed,
                         normalization=normalization, snapshot=snapshot, logged_plane=logged_plane) as ck:
        if ck.logged is not None:
            ls, ext = _logged_slice(ck, resolution, extent, progress)
            plane_words = f"logged {ck.logged.plane.kind} plane"
        else:
            if logged_plane and ck.snapshot is not None and warn is not None:
                warn(f"{ck.path.parent} keeps no logged plane (no plane.npz or landscape.npz): a new random plane "
                     f"is drawn at the snapshot (seed {ck.seed}, {ck.normalization} normalization)")
            ls = _slice_on_new_plane(ck, plane, resolution, progress, hessian, warn)
            ext = ck.extent
            plane_words = ("Hessian plane" if plane == "hessian"
                           else f"new random plane (seed {ck.seed}, {ck.normalization})")
        suffix = "" if plane == "random" else f"_{plane}"
        suffix += "_new" if plane == "random" and ck.snapshot is not None and ck.logged is None else ""
        out = Path(out) if out is not None else ck.path.parent / f"offline_{ck.path.stem}_r{resolution}{suffix}"
        if ck.snapshot is not None:
            title = f"{ck.title}, {plane_words}, {_extent_words(ext)}"
        else:
            title = ck.title if plane == "random" else f"{ck.title}, Hessian plane"
        return save_landscape(ls, out / "landscape", blur, title, diagnostics=diagnostics)


def slice_snapshot(path: str | Path, **options: Any) -> Path:
    """A slice by :func:`~landscape_gym.grid.slicing.take_slice` of a callback snapshot folder's ``model.zip`` on
    its logged plane: :func:`slice_checkpoint` (``options``: its own but ``overrides``), on the eval env and settings
    of its ``snapshot.json`` (and ``vecnormalize.pkl``, if any)."""
    return slice_checkpoint(path, snapshot=True, **options)


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=COMMAND, description="A high-resolution landscape of a saved checkpoint of a run, or of a "
        "LandscapeCallback snapshot folder. Options and key=value overrides may come in any order.")
    parser.add_argument("checkpoint", help="model.zip (also landscapes/step-*/model.zip), a snapshot folder "
                        "(step-<N>/ or generation-<n>/ with snapshot.json) or trajectory.npz")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the run's config (e.g. landscape.episodes=10)")
    parser.add_argument("--out", help="output folder (default: next to the checkpoint)")
    parser.add_argument("--resolution", type=int, default=51, help="grid points per axis, >= 3 (default 51)")
    parser.add_argument("--extent", type=float, help="half-width in plane units (default: the run's)")
    parser.add_argument("--episodes", type=int, help="episodes per grid point (default: the run's)")
    parser.add_argument("--seed", type=int, help="seed of the directions (default: the run's; a snapshot: with "
                        "--new-plane only)")
    parser.add_argument("--new-plane", action="store_true", help="a snapshot folder: draw a fresh random plane at "
                        "the snapshot instead of slicing the plane its slice was logged on (the default)")
    parser.add_argument("--normalization", choices=[n.value for n in Normalization],
                        help="direction normalization (default: the run's)")
    parser.add_argument("--blur", type=float, help="Gaussian blur of the figure in grid cells (the paper: 1.0)")
    parser.add_argument("--plane", choices=PLANES, default="random", help="random: seeded random directions "
                        "(default); hessian: the two extreme Hessian eigenvectors at the checkpoint, unit length, so "
                        "--extent is a distance (costs Hessian-vector products: docs/cli.md)")
    parser.add_argument("--hessian-maxiter", type=int, help="Lanczos restarts of --plane hessian (default: ARPACK's)")
    parser.add_argument("--hessian-tol", type=float, help="Lanczos tolerance of --plane hessian (default 1e-4)")
    parser.add_argument("--diagnostics", action="store_true", help="also landscape_diagnostics.png: the slice beside "
                        "each point's mean episode length, terminated fraction and standard error")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> None:
    """``landscape-gym-slice PATH [--resolution N] [--extent E] [--plane P] [--blur S] [--out DIR] [k=v ...]``."""
    from landscape_gym.cli.console import one_line_errors, quiet_third_party_noise
    from landscape_gym.cli.train_common import hessian_text, interactive

    quiet_third_party_noise()
    args = _parser().parse_intermixed_args(argv)  # `--resolution 3 key=value` and `key=value --resolution 3`
    hessian = {k: v for k, v in (("maxiter", args.hessian_maxiter), ("tol", args.hessian_tol)) if v is not None}
    with one_line_errors(COMMAND, args.out):  # a full disk, a read-only --out, no permission: named by its path
        npz = slice_checkpoint(args.checkpoint, out=args.out, resolution=args.resolution, extent=args.extent,
                               episodes=args.episodes, seed=args.seed, normalization=args.normalization,
                               blur=args.blur, progress=not args.no_progress and interactive(),
                               overrides=args.overrides, plane=args.plane, hessian=hessian,
                               diagnostics=args.diagnostics, new_plane=args.new_plane,
                               warn=lambda text: print(f"{COMMAND}: warning: {text}", file=sys.stderr))
    summary = json.loads(npz.with_suffix(".json").read_text())["metadata"].get("hessian")
    if summary:
        print(hessian_text(summary))
    print(f"landscape: {npz} (+ .json), figure: {npz.with_suffix('.png')}")


if __name__ == "__main__":
    main()
