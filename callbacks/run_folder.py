"""Where an SB3 run's landscapes go in TensorBoard: SB3's own run folder when the model logs there, else ``log_dir``.

Holds :func:`find_run_folder`: the run folder and SB3's ``SummaryWriter`` (to share) from a model's logger,
:func:`make_writer`: the training process's :class:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter`
on that folder, and the one live owner of a folder: :class:`FolderOwner` (an OS-released lock with the holder's host
and pid beside it), :func:`claim_folder` (refuse a folder in use, or take a sub-folder of it: :data:`FOLDER_IN_USE`),
:class:`FolderInUseError`; :func:`check_folder`: a path argument checked by name.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path
from typing import Any

from landscape_gym.common.atomic_files import atomic_write_bytes
from landscape_gym.plotting.color_scale import RunColorLimits

from .tensorboard import LandscapeTensorBoardWriter

__all__ = ["FOLDER_IN_USE", "FolderInUseError", "FolderOwner", "check_folder", "claim_folder", "find_run_folder",
           "make_writer"]


def find_run_folder(logger: Any, log_dir: Path | None) -> tuple[Path, Any]:
    """``(run folder, SB3's SummaryWriter or None)``: SB3's TensorBoard output when the logger has one, else
    ``log_dir`` (``ValueError`` when there is neither)."""
    from stable_baselines3.common.logger import TensorBoardOutputFormat

    tb = next((f for f in logger.output_formats if isinstance(f, TensorBoardOutputFormat)), None)
    if tb is None:
        if log_dir is None:
            raise ValueError("LandscapeCallback needs a TensorBoard folder: train with `tensorboard_log=...` or give "
                             "`log_dir`")
        return Path(log_dir), None
    return Path(tb.writer.get_logdir()), tb.writer


def make_writer(run_dir: Path, sb3_writer: Any, color_scale: RunColorLimits, *,
                layout: bool) -> LandscapeTensorBoardWriter:
    """A writer sharing SB3's ``SummaryWriter`` when there is one, else with its own event file in ``run_dir``."""
    target = {"writer": sb3_writer} if sb3_writer is not None else {"log_dir": run_dir}
    return LandscapeTensorBoardWriter(**target, color_limits=color_scale, layout=layout)


# -- one live owner per folder ------------------------------------------------------------------------------------
FOLDER_IN_USE: tuple[str, ...] = ("raise", "subfolder")
"""What a run does with a folder another live run owns: refuse it (:class:`FolderInUseError`), or take the first
free ``run-<k>`` sub-folder (k = 2, 3, ...) of it."""

LOCK_NAME = ".landscape-gym.lock"
"""The lock file of an owned folder (``filelock``'s ``flock`` on Linux: the OS releases it when its process ends,
killed or not; the file itself stays)."""
OWNER_NAME = ".landscape-gym.owner.json"
"""Who holds the lock (host, pid, since when): read to name the holder in the error (the lock file is truncated by
every process that tries the lock, so the holder is written beside it)."""


class FolderInUseError(RuntimeError):
    """A folder another live run owns: its message names the folder and the holder (host and pid)."""


def check_folder(value: Any, name: str, *, optional: bool = True) -> Path | None:
    """``value`` as a :class:`~pathlib.Path` (a non-empty ``str`` or ``os.PathLike``); None passes when ``optional``.

    Example:
        >>> check_folder("runs/a", "log_dir")
        PosixPath('runs/a')
        >>> check_folder("", "log_dir")
        Traceback (most recent call last):
        ...
        ValueError: `log_dir` should be a folder path (a non-empty str or os.PathLike). Received ''
    """
    if value is None and optional:
        return None
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str) or not value.strip() or "\0" in value:
        raise ValueError(f"`{name}` should be a folder path (a non-empty str or os.PathLike). Received {value!r}")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise ValueError(f"`{name}` should be a folder path; {str(path)!r} is a file")
    return path


class FolderOwner:
    """The claim of one live run on a folder: an OS-released lock (``filelock``) and the holder's name beside it.

    Args:
        folder: the folder to own (made if needed).
        who: what claims it, for the messages (``"LandscapeCallback"``).

    :meth:`acquire` takes it without waiting (a folder held by another live process raises
    :class:`FolderInUseError` naming the holder); a process that died, even by SIGKILL, holds nothing. A lock is
    held by one process: a second claim on the same folder in the same process is refused too (only one of two
    callbacks may write a folder). :meth:`release` gives it back (also at exit, by the OS).
    """

    def __init__(self, folder: str | os.PathLike, who: str) -> None:
        self.folder = Path(folder)
        self.who = str(who)
        self._lock: Any = None

    @property
    def held(self) -> bool:
        return self._lock is not None and self._lock.is_locked

    def holder(self, wait: float = 1.0) -> str:
        """The holder as written by it (``"pid 123 on host h (since 2026-...)"``).

        A holder writes its name just after it takes the lock, so a run that lost the race by a moment waits up to
        ``wait`` seconds for the name; "another process" when none is written by then."""
        deadline = time.monotonic() + wait
        while True:
            try:
                doc = json.loads((self.folder / OWNER_NAME).read_text())
                return f"pid {int(doc['pid'])} on host {doc['host']} ({doc['who']}, since {doc['since']})"
            except (OSError, ValueError, KeyError, TypeError):
                if time.monotonic() >= deadline:
                    return "another process (its name was not written yet)"
                time.sleep(0.01)

    def acquire(self) -> FolderOwner:
        """Take the folder (at once, or :class:`FolderInUseError`); returns ``self``."""
        from filelock import FileLock, Timeout

        if self.held:
            return self
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise OSError(f"{self.who}: cannot make the folder {self.folder} ({err.strerror or err})") from err
        # fallback_to_soft=False: never a marker file that a killed run would leave locked.
        lock = FileLock(str(self.folder / LOCK_NAME), timeout=0, fallback_to_soft=False)
        try:
            lock.acquire()
        except Timeout:
            raise FolderInUseError(
                f"{self.who}: the folder {self.folder} is in use by a live run: {self.holder()}. Give this run "
                "another folder, wait for that run to end, or pass folder_in_use='subfolder' to write into a "
                "sub-folder of it") from None
        except OSError as err:
            raise OSError(f"{self.who}: cannot lock the folder {self.folder} ({err.strerror or err}: "
                          f"{self.folder / LOCK_NAME})") from err
        except NotImplementedError as err:  # a file system without flock (some network mounts)
            raise OSError(f"{self.who}: cannot lock the folder {self.folder}: its file system has no OS file locks "
                          f"({err}); give a folder on a local disk") from err
        self._lock = lock
        doc = {"pid": os.getpid(), "host": socket.gethostname(), "who": self.who,
               "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        try:
            atomic_write_bytes(self.folder / OWNER_NAME, json.dumps(doc).encode())
        except OSError:  # the lock holds without the name: a second run's error says less, nothing else changes
            pass
        return self

    def release(self) -> None:
        """Give the folder back (the lock file stays: removing it would let two runs lock two different files)."""
        lock, self._lock = self._lock, None
        if lock is None:
            return
        try:
            (self.folder / OWNER_NAME).unlink(missing_ok=True)
        except OSError:
            pass
        lock.release()


def claim_folder(folder: str | os.PathLike, who: str, folder_in_use: str = "raise") -> FolderOwner:
    """Own ``folder`` for this run (``folder_in_use="raise"``), or with ``"subfolder"``, when a live run owns it,
    the first ``run-<k>`` sub-folder no live run owns (k = 2, 3, ...); ``owner.folder`` says which was taken."""
    folder = Path(folder)
    try:
        return FolderOwner(folder, who).acquire()
    except FolderInUseError:
        if folder_in_use != "subfolder":
            raise
    for k in range(2, 10_000):
        try:
            return FolderOwner(folder / f"run-{k}", who).acquire()
        except FolderInUseError:
            continue
    raise FolderInUseError(f"{who}: every sub-folder run-2 ... run-9999 of {folder} is in use by a live run")
