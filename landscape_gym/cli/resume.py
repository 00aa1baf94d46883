"""Resuming a ``landscape-gym`` run: checkpoints written atomically into its run folder, and found again.

Holds:

- :data:`RUN_OUTPUTS`: what a run writes into its folder (cleared when a run starts over).
- :class:`ConfigError`: a bad setting found after composition (a run folder of another config, a budget below one
  CMA-ES generation); the command prints it as one line, like the errors of :func:`~landscape_gym.cli.config.validate`.
- :class:`RunFolder`: a run folder's checkpoints. :meth:`~RunFolder.prepare` decides, before anything runs,
  whether the run resumes (the last complete checkpoint, made by the same config) or starts over (the previous
  outputs cleared); :meth:`~RunFolder.save` writes one checkpoint atomically.
- :func:`run_fingerprint`: the part of a resolved config that a resumed run must share with the checkpointed one.
- :func:`drop_numbered_after`: remove what a killed run wrote after its checkpoint (it is made again, identically).
- :func:`global_rng_state`, :func:`restore_global_rng_state`: torch's, numpy's and Python's global generators.
- :func:`dumps_live`, :func:`loads_live`: pickle an env (or a vectorized env) *with its live state*.
- :func:`purging_writer`: a TensorBoard ``SummaryWriter`` whose first event hides the later steps of a killed run.
- :func:`trim_event_files`: remove from a TensorBoard run's event files what a killed run wrote after its checkpoint,
  and what its landscape worker wrote of the slices the resumed run takes again (any reader then sees each step once).

One live run per folder: :meth:`RunFolder.prepare` first locks the folder (``<run dir>/.landscape-gym.lock``,
:class:`~landscape_gym.callbacks.run_folder.FolderOwner`: ``filelock``'s ``flock``, released by the OS when the
process ends, SIGKILL included), so a second command started on the same ``hydra.run.dir`` stops with a
:class:`ConfigError` naming the folder and the holder's host and pid before it clears or resumes anything; a run
started after the holder died resumes as usual.

A checkpoint is a folder ``checkpoints/step-<N>/`` written under a temporary name and renamed into place, then
named by ``checkpoints/latest.json`` (written through a temporary file and ``os.replace``): a kill at any moment
leaves the previous checkpoint or the new one, never half of one. SB3's own ``CheckpointCallback`` is not used:
it saves every ``save_freq`` calls (not steps, not at a rollout boundary), without the random generators or the
envs' state, and not atomically, so a run resumed from it would not be the run that was killed.

Env state. Gymnasium's MuJoCo envs pickle through ``gymnasium.utils.EzPickle`` (their constructor arguments: an
unpickled env is a fresh one, back at its first state). :func:`dumps_live` pickles such objects by their
``__dict__`` instead (``MjModel``/``MjData`` pickle with their full state), so an unpickled env steps on exactly as
the original would have. An env that holds what cannot pickle (a renderer window, a subprocess) makes
:func:`dumps_live` raise; the caller then resumes with a fresh env.
"""

from __future__ import annotations

import copyreg
import io
import json
import os
import pickle
import random
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CHECKPOINTS",
    "RUN_OUTPUTS",
    "ConfigError",
    "RunFolder",
    "drop_numbered_after",
    "dumps_live",
    "global_rng_state",
    "loads_live",
    "purging_writer",
    "restore_global_rng_state",
    "run_fingerprint",
    "trim_event_files",
]

CHECKPOINTS = "checkpoints"
RUN_OUTPUTS: tuple[str, ...] = (
    CHECKPOINTS, "tb", "landscapes", "model.zip", "trajectory.npz", "trajectory.json", "curve.npz",
    "final_landscape.npz", "final_landscape.json", "final_landscape.png", "summary.json",
)
"""What a run writes into its folder; ``.hydra/`` and the log file (Hydra's, open while the run runs) stay."""
_OWNED: dict[str, Any] = {}  # run folders this process holds (resolved path -> FolderOwner)
_NOT_FINGERPRINTED = ("progress", "resume", "checkpoint_every", "hydra")  # change nothing that is computed


class ConfigError(ValueError):
    """A setting that cannot run, found after composition; its message names the key (printed as one line)."""


def run_fingerprint(resolved: Mapping[str, Any]) -> dict[str, Any]:
    """The resolved config without the keys that change how a run is shown, not what it computes."""
    return {k: v for k, v in resolved.items() if k not in _NOT_FINGERPRINTED}


def _differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        out = []
        for key in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(key), b.get(key), f"{prefix}{key}.")
        return out
    return [] if a == b else [f"{prefix[:-1]}: {a!r} in the folder, {b!r} now"]


def drop_numbered_after(folder: Path, prefix: str, last: int) -> list[Path]:
    """Remove ``folder/<prefix><n>*`` entries with ``n > last``; returns what was removed."""
    removed = []
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        digits = entry.name[len(prefix):].split(".")[0] if entry.name.startswith(prefix) else ""
        if digits.isdigit() and int(digits) > last:
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
            removed.append(entry)
    return removed


class RunFolder:
    """The checkpoints of one run folder (``<run dir>/checkpoints/``).

    Args:
        path: the run folder.
        fingerprint: :func:`run_fingerprint` of the run's resolved config; a checkpoint of another one is refused.
        keep: how many checkpoints stay on disk (the newest).
    """

    def __init__(self, path: str | os.PathLike, fingerprint: Mapping[str, Any], keep: int = 1) -> None:
        self.path = Path(path)
        self.fingerprint = json.loads(json.dumps(dict(fingerprint), default=str))
        self.keep = max(1, int(keep))
        self.owner: Any = None
        """The lock on the folder, taken by :meth:`prepare` (held until :meth:`release` or the process ends)."""

    def claim(self) -> None:
        """Own the folder for this process: at once, or a :class:`ConfigError` (one line from the command) naming the
        folder and the live run that holds it (host and pid)."""
        from landscape_gym.callbacks.run_folder import FolderInUseError, FolderOwner

        if self.owner is not None:
            return
        key = str(self.path.resolve())
        held = _OWNED.get(key)
        if held is not None and held.held:  # this process owns it already (runs one after the other in one process)
            self.owner = held
            return
        owner = FolderOwner(self.path, "landscape-gym")
        try:
            self.owner = _OWNED[key] = owner.acquire()
        except FolderInUseError:
            raise ConfigError(f"`hydra.run.dir` {self.path} is in use by a live run: {owner.holder()}; give "
                              "this run another hydra.run.dir, or wait for that run to end") from None

    def release(self) -> None:
        """Give the folder back (the OS does it too when the process ends)."""
        if self.owner is not None:
            _OWNED.pop(str(self.path.resolve()), None)
            self.owner.release()
            self.owner = None

    @property
    def checkpoints(self) -> Path:
        return self.path / CHECKPOINTS

    def latest(self) -> tuple[Path, dict[str, Any]] | None:
        """The newest complete checkpoint and its ``state.json``, or None."""
        try:
            name = json.loads((self.checkpoints / "latest.json").read_text())["folder"]
            folder = self.checkpoints / str(name)
            return folder, json.loads((folder / "state.json").read_text())
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def clear(self) -> None:
        """Remove every output of a previous run (:data:`RUN_OUTPUTS`) from the folder."""
        for name in RUN_OUTPUTS:
            target = self.path / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()

    def prepare(self, resume: bool) -> tuple[Path, dict[str, Any]] | None:
        """Before the run: the checkpoint to resume from, or None after clearing the previous outputs.

        With ``resume`` and a checkpoint of another config, raises :class:`ConfigError` naming the keys that
        differ. Without a checkpoint (none yet, or a run killed before its first one) or with ``resume=False``,
        the folder's previous outputs are removed, so nothing of an earlier attempt mixes into this run.
        First the folder is locked for this process (:meth:`claim`): a folder another live run holds raises
        :class:`ConfigError` naming it and the holder, and nothing is cleared.
        """
        self.claim()
        found = self.latest() if resume else None
        if found is None:
            self.clear()
            return None
        differs = _differences(found[1].get("config", {}), self.fingerprint)
        if differs:
            shown = "; ".join(differs[:3]) + ("; ..." if len(differs) > 3 else "")
            raise ConfigError(f"`hydra.run.dir` {self.path} holds a checkpoint of another config ({shown}): rerun "
                              "with the same overrides, give another hydra.run.dir, or resume=false to start over")
        return found

    def save(self, step: int, write: Callable[[Path], None], state: Mapping[str, Any]) -> Path:
        """Write checkpoint ``step``: ``write(folder)`` fills a temporary folder, then it is renamed into place.

        ``state`` (plain JSON) goes into its ``state.json`` with the step and the config's fingerprint.
        """
        self.checkpoints.mkdir(parents=True, exist_ok=True)
        name = f"step-{int(step):012d}"
        tmp = self.checkpoints / f".{name}.{os.getpid()}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        write(tmp)
        doc = {"format": 1, **dict(state), "step": int(step), "config": self.fingerprint}
        (tmp / "state.json").write_text(json.dumps(doc, indent=2, default=str))
        _fsync_tree(tmp)
        final = self.checkpoints / name
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
        from landscape_gym.common.atomic_files import atomic_write_bytes

        atomic_write_bytes(self.checkpoints / "latest.json", json.dumps({"folder": name}).encode())
        self._prune(keep_name=name)
        return final

    def _prune(self, keep_name: str) -> None:
        done = sorted(p for p in self.checkpoints.glob("step-*") if p.is_dir())
        for old in [p for p in done if p.name != keep_name][: max(0, len(done) - self.keep)]:
            shutil.rmtree(old, ignore_errors=True)
        for tmp in self.checkpoints.glob(".step-*.tmp"):  # left by a killed write
            shutil.rmtree(tmp, ignore_errors=True)


def _fsync_tree(folder: Path) -> None:
    for path in folder.rglob("*"):
        if path.is_file():
            with open(path, "rb") as fh:
                os.fsync(fh.fileno())


# -- random generators ------------------------------------------------------------------------------------------
def global_rng_state() -> dict[str, Any]:
    """The states of torch's, numpy's and Python's global generators (what SB3 draws actions and minibatches from)."""
    import torch

    # The legacy global numpy generator is what SB3 draws from (RolloutBuffer.get, ReplayBuffer.sample).
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),  # noqa: NPY002
            "python": random.getstate()}


def restore_global_rng_state(state: Mapping[str, Any]) -> None:
    """Set the generators to ``state`` (from :func:`global_rng_state`)."""
    import torch

    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    random.setstate(state["python"])


# -- live pickling ------------------------------------------------------------------------------------------------
def _set_dict(obj: Any, state: dict[str, Any]) -> None:
    obj.__dict__.update(state)


class _LivePickler(pickle.Pickler):
    """Pickles ``EzPickle`` objects (MuJoCo envs) by their ``__dict__``, so they keep their state."""

    def reducer_override(self, obj: Any) -> Any:
        from gymnasium.utils import EzPickle

        if isinstance(obj, EzPickle) and not isinstance(obj, type):
            # (reconstructor, args, state, listitems, dictitems, state_setter): the setter replaces
            # EzPickle.__setstate__, which would construct a fresh env from the constructor arguments.
            return copyreg._reconstructor, (type(obj), object, None), dict(obj.__dict__), None, None, _set_dict
        return NotImplemented


def dumps_live(obj: Any) -> bytes:
    """``obj`` pickled with the live state of the envs in it (see the module docstring)."""
    buf = io.BytesIO()
    _LivePickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def loads_live(data: bytes) -> Any:
    """What :func:`dumps_live` pickled."""
    return pickle.loads(data)


# -- TensorBoard ----------------------------------------------------------------------------------------------------
def purging_writer(log_dir: str | os.PathLike, after_step: int) -> Any:
    """A ``SummaryWriter`` on ``log_dir`` whose first event hides the folder's events with a step > ``after_step``.

    ``purge_step`` (torch's ``SummaryWriter``) writes a ``SessionLog.START`` event at that step; TensorBoard then
    drops the events of earlier files with a step >= it (``EventAccumulator._CheckForRestartAndMaybePurge``), so
    what a killed run logged after its checkpoint does not show beside what the resumed run logs again.
    """
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(log_dir=str(log_dir), purge_step=int(after_step) + 1)


def trim_event_files(log_dir: str | os.PathLike, after_step: int, *, worker_from: int | None = None,
                     worker_suffix: str | None = None) -> int:
    """Remove from the event files in ``log_dir`` every event with a step > ``after_step`` and, from the files whose
    name ends with ``worker_suffix`` (the landscape worker's), every event with a step >= ``worker_from``; returns
    how many were removed.

    What a run killed after its checkpoint at ``after_step`` wrote later is written again by the resumed run, and
    the slices its worker had in flight at the checkpoint (the earliest at ``worker_from``) are taken again: without
    the old copies every reader (TensorBoard's Rust data server, ``EventAccumulator``, :mod:`landscape_gym.runs.data`)
    sees each step once. File-version records stay; a record cut short by the kill ends the file. Each file is
    rewritten through a temporary file and ``os.replace`` (a kill during it leaves the old file or the new one).
    """
    from tensorboard.backend.event_processing.event_file_loader import RawEventFileLoader
    from tensorboard.compat.proto import event_pb2
    from tensorboard.summary.writer.record_writer import RecordWriter

    from landscape_gym.callbacks.background import WORKER_EVENTS_SUFFIX

    suffix = WORKER_EVENTS_SUFFIX if worker_suffix is None else worker_suffix
    folder, removed = Path(log_dir), 0
    if not folder.is_dir():
        return 0
    for path in sorted(folder.glob("events.out.tfevents.*")):
        if not path.is_file() or path.name.endswith(".tmp"):
            continue
        first = worker_from if (worker_from is not None and path.name.endswith(suffix)) else None
        kept, dropped = [], 0
        for record in RawEventFileLoader(str(path)).Load():
            event = event_pb2.Event.FromString(record)
            late = event.step > after_step or (first is not None and event.step >= first)
            if late and event.WhichOneof("what") != "file_version":
                dropped += 1
            else:
                kept.append(record)
        if not dropped:
            continue
        tmp = path.with_name(f".trimming-{os.getpid()}.tmp")  # no "tfevents" in it: never read as events
        with open(tmp, "wb") as fh:
            out = RecordWriter(fh)
            for record in kept:
                out.write(record)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        removed += dropped
    return removed
