"""The files of one snapshot folder, ``<save_dir>/step-<N>/`` of the SB3 callback or ``<save_dir>/generation-<n>/``
of the CMA-ES hook, and its ``snapshot.json``.

Holds:

- :func:`snapshot_document`: what ``snapshot.json`` holds (format :data:`SNAPSHOT_FORMAT`): the algorithm, the
  timesteps, how to rebuild the evaluation env (:func:`landscape_gym.envs.factory.describe_env_factory`: an
  :class:`~landscape_gym.envs.factory.EnvFactory`'s ``to_dict()``, or ``{"factory": "module:qualname"}`` for a user
  callable) and the slice settings, so ``landscape-gym-slice`` can slice the snapshot again without a Hydra config.
- :func:`save_snapshot`: write ``actor_parameters.npy``, ``snapshot.json`` and (with ``save_model``)
  ``model.zip`` and ``vecnormalize.pkl``; each file through a temporary file and a rename.
- :func:`save_snapshot_job`: the logger's (or SB3 callback's) snapshot at a step, saved, as the job that slices it.
- :func:`cmaes_snapshot_document`, :func:`save_cmaes_snapshot`: the CMA-ES hook's snapshot of a generation
  (``snapshot.json`` with ``"algorithm": "cmaes"``, the generation, the step and the objective's description, and
  ``center.npy``, the CMA-ES mean the slice is centred on).
- :func:`load_snapshot_document`: read ``snapshot.json`` back, with its format checked.
- :func:`model_hparams`: the algorithm and its scalar hyperparameters (what the HParams tab shows of a run);
  :func:`logger_settings`, :func:`logger_hparams`: a logger's (or callback's) slice settings and HParams entries.

The plane of the slice (``plane.npz``/``.json``, :func:`~landscape_gym.callbacks.slice_spec.save_plane_record`)
and the landscape itself (``landscape.npz``/``.json``) are written next to them by whoever takes the slice.

Example:
    >>> doc = snapshot_document("PPO", 2048, "Pendulum-v1", resolution=(11, 11), extent=1.0,
    ...                         normalization="filter", bias="zero", seed=0, n_episodes=1, deterministic=True,
    ...                         max_steps=200)
    >>> doc["format"], doc["eval_env"]["env_id"], doc["landscape"]["resolution"]
    (1, 'Pendulum-v1', [11, 11])
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.envs.factory import as_env_factory, describe_env_factory
from landscape_gym.grid.landscape import atomic_write_bytes

from .slice_spec import SliceJob

__all__ = ["SNAPSHOT_FORMAT", "cmaes_snapshot_document", "logger_hparams", "logger_settings",
           "load_snapshot_document", "model_hparams", "save_cmaes_snapshot", "save_snapshot", "save_snapshot_job",
           "snapshot_document"]

SNAPSHOT_FORMAT = 1
"""The version of ``snapshot.json``'s layout."""

_HPARAM_ATTRIBUTES = (
    "learning_rate", "gamma", "gae_lambda", "n_steps", "batch_size", "n_epochs", "ent_coef", "vf_coef",
    "clip_range", "max_grad_norm", "buffer_size", "learning_starts", "tau", "gradient_steps", "policy_delay",
    "target_policy_noise", "use_sde", "seed", "n_envs",
)


def model_hparams(model: Any) -> dict[str, Any]:
    """``{"algorithm": ..., <hyperparameter>: value}`` for the SB3 attributes that are plain numbers or strings."""
    out: dict[str, Any] = {"algorithm": type(model).__name__}
    for name in _HPARAM_ATTRIBUTES:
        value = getattr(model, name, None)
        if isinstance(value, bool | int | float | str | np.integer | np.floating):
            out[name] = value
    return out


def logger_settings(cb: Any) -> dict[str, Any]:
    """A :class:`~landscape_gym.callbacks.LandscapeLogger`'s (or callback's) slice settings (``snapshot.json``'s
    ``landscape``)."""
    names = ("resolution", "extent", "normalization", "bias", "seed", "n_episodes", "deterministic", "directions",
             "health")
    return {**{name: getattr(cb, name) for name in names}, "max_steps": cb.objective.max_steps}


def logger_hparams(cb: Any) -> dict[str, Any]:
    """What the HParams tab shows of a :class:`~landscape_gym.callbacks.LandscapeLogger`'s run: the model's
    hyperparameters (an SB3 model's; else the algorithm's name), the env and the landscape settings
    (``landscape/<name>``), and the logger's ``hparams``."""
    shown = {**logger_settings(cb), "resolution": "x".join(map(str, cb.resolution)), "extent": str(cb.extent),
             "health": ",".join(cb.health) or "grid", "path": cb.path is not None, "mode": cb.mode,
             "every_timesteps": cb.every_timesteps, "dim": cb.objective.dim}
    trainer = model_hparams(cb.model) if cb.model is not None else {"algorithm": cb.algorithm}
    return {**trainer, "env_id": cb.objective.env_id, **{f"landscape/{k}": v for k, v in shown.items()},
            **cb.extra_hparams}


def save_snapshot_job(model: Any, env_id: str, step: int, state: dict[str, Any], save_dir: Path,
                      eval_env: str | Callable[[], Any], settings: dict[str, Any], *, save_model: bool,
                      algorithm: str | None = None) -> SliceJob:
    """Save the snapshot at ``step`` (``snapshot.json``, the parameters, and an SB3 ``model``'s ``model.zip``) under
    ``save_dir`` and return the :class:`~landscape_gym.callbacks.slice_spec.SliceJob` that slices it; ``settings``:
    those of :func:`snapshot_document`; ``algorithm``: what trains (default the model's class name)."""
    algorithm = algorithm or type(model).__name__
    job = SliceJob(step=step, state=state, folder=Path(save_dir) / f"step-{step:09d}",
                   title=f"{algorithm} {env_id} at {step} steps",
                   metadata={"timesteps": step, "algorithm": algorithm, "center": "policy",
                             "run": f"{algorithm} {env_id}"})
    save_snapshot(job.folder, state["center"], snapshot_document(algorithm, step, eval_env, **settings), model=model,
                  save_model=save_model)
    return job


def snapshot_document(algorithm: str, timesteps: int, eval_env: str | Callable[[], Any], *,
                      resolution: tuple[int, int], extent: float | tuple[float, float], normalization: str,
                      bias: str, seed: int, n_episodes: int, deterministic: bool, max_steps: int,
                      directions: str = "random", health: tuple[str, ...] = ()) -> dict[str, Any]:
    """The content of ``snapshot.json`` (plain JSON data)."""
    return {
        "format": SNAPSHOT_FORMAT, "algorithm": str(algorithm), "timesteps": int(timesteps),
        "eval_env": describe_env_factory(as_env_factory(eval_env)),
        "landscape": {
            "resolution": [int(r) for r in resolution],
            "extent": [float(e) for e in extent] if isinstance(extent, list | tuple) else float(extent),
            "normalization": str(normalization), "bias": str(bias), "seed": int(seed), "n_episodes": int(n_episodes),
            "deterministic": bool(deterministic), "max_steps": int(max_steps), "directions": str(directions),
            "health": [str(h) for h in health],
        },
    }


def save_snapshot(folder: str | os.PathLike, center: np.ndarray, document: dict[str, Any], *, model: Any = None,
                  save_model: bool = True) -> None:
    """Write a snapshot folder's files (the model needs to be the live one: call it in the training thread)."""
    folder = Path(folder)
    buf = io.BytesIO()
    np.save(buf, np.asarray(center, dtype=np.float64))
    atomic_write_bytes(folder / "actor_parameters.npy", buf.getvalue())
    # default=repr: an env kwarg that is not JSON (an object) is named rather than failing the snapshot
    atomic_write_bytes(folder / "snapshot.json", json.dumps(document, indent=2, default=repr).encode())
    if save_model and model is not None:
        model.save(folder / "model.zip")
        vec_normalize = model.get_vec_normalize_env()
        if vec_normalize is not None:
            vec_normalize.save(str(folder / "vecnormalize.pkl"))


def cmaes_snapshot_document(objective: Any, *, generation: int, step: int, step_kind: str, evaluations: int,
                            sigma: float, simulated_steps: int | None, settings: dict[str, Any]) -> dict[str, Any]:
    """The content of a CMA-ES snapshot's ``snapshot.json``: ``"algorithm": "cmaes"``, the generation, the
    TensorBoard ``step`` (``step_kind``: what it counts), the search state's scalars, the objective's description
    (``objective.metadata()``: for a trajectory objective its env, horizon and parameterization, which rebuild it
    without a run config) and the hook's slice ``settings``. ``timesteps`` is the simulated steps where the objective
    counts them, else the generation; ``eval_env`` the objective's env description, or None."""
    described = objective.metadata() if callable(getattr(objective, "metadata", None)) else {}
    return {
        "format": SNAPSHOT_FORMAT, "algorithm": "cmaes", "generation": int(generation), "step": int(step),
        "step_kind": str(step_kind), "timesteps": int(simulated_steps if simulated_steps is not None else generation),
        "evaluations": int(evaluations), "sigma": float(sigma), "center": "cmaes_mean",
        "objective": {"class": type(objective).__name__, "name": str(getattr(objective, "name", "")), **described},
        "eval_env": described.get("env"), "landscape": dict(settings),
    }


def save_cmaes_snapshot(folder: str | os.PathLike, mean: np.ndarray, document: dict[str, Any]) -> None:
    """Write a CMA-ES snapshot folder's ``center.npy`` (the mean, float64) and ``snapshot.json``."""
    folder = Path(folder)
    buf = io.BytesIO()
    np.save(buf, np.asarray(mean, dtype=np.float64))
    atomic_write_bytes(folder / "center.npy", buf.getvalue())
    atomic_write_bytes(folder / "snapshot.json", json.dumps(document, indent=2, default=repr).encode())


def load_snapshot_document(folder: str | os.PathLike) -> dict[str, Any]:
    """``<folder>/snapshot.json``, checked: a missing or unreadable file, or another format, is a ``ValueError``."""
    path = Path(folder) / "snapshot.json"
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist: not a snapshot folder of LandscapeCallback") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} cannot be read as JSON ({err})") from None
    if not isinstance(doc, dict) or doc.get("format") != SNAPSHOT_FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"{path} should have format {SNAPSHOT_FORMAT}. Received {found!r}")
    missing = {"algorithm", "timesteps", "eval_env", "landscape"} - set(doc)
    if missing:
        raise ValueError(f"{path} lacks {sorted(missing)}")
    return doc
