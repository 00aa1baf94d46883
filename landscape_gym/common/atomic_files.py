"""Files written whole or not at all: the one atomic writer every result file of the package goes through.

Holds:

- :func:`atomic_write_bytes`: write a file through a temporary file in the same folder, ``fsync`` and
  ``os.replace``, so a reader (or a rerun after a kill) sees the old file or the new one, never a part.
- :func:`atomic_write_files`: several files (a landscape's ``.npz`` and ``.json``) written so that either all of
  them are replaced or none: every temporary file is written before the first is moved into place.
- :func:`npz_bytes`, :func:`atomic_write_npz`: arrays as the bytes of an ``.npz`` file, and written so.
- :class:`WriteError`: the ``OSError`` these raise when the file system refuses a write (a full disk, a read-only
  file system, no permission). Its message names the path and what was being written; ``errno``, ``strerror``
  and ``filename`` are those of the failure, and a failure of a kind Python has a class for is an instance of
  that class too (:class:`WritePermissionError` is a ``PermissionError``, ...). When it is raised, the temporary
  files are removed and the folders the write created are removed again: nothing half-written is left.
- :data:`HOST`, :data:`TMP_NAME`: the temporary files are named ``.<name>.<host>-<pid>.<random>.tmp``, so the chunk
  store (:mod:`landscape_gym.grid.chunk_store`) can tell the leftover of a killed writer from a live one.
"""

from __future__ import annotations

import errno as errno_codes
import io
import os
import re
import socket
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_path

__all__ = ["HOST", "TMP_NAME", "WriteError", "WriteFileExistsError", "WriteFileNotFoundError",
           "WriteIsADirectoryError", "WriteNotADirectoryError", "WritePermissionError", "atomic_write_bytes",
           "atomic_write_files", "atomic_write_npz", "make_folder", "npz_bytes", "write_error"]

HOST = re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname()) or "host"
"""This machine's name as it appears in temporary file names."""
TMP_NAME = re.compile(r"\.(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)\.[A-Za-z0-9_]+\.tmp$")
"""Matches a temporary file name and captures its writer's host and pid."""


class WriteError(OSError):
    """A file (or folder) could not be written; the message names the path and what was being written.

    ``WriteError(errno, strerror, filename, what=..., action="write")``: ``what`` is the thing written, in words
    ("chunk 3 of the landscape", "the manifest of the chunk store", "slice.npz"); ``action`` is ``"write"`` for a
    file and ``"create"`` for a folder. Raised by :func:`write_error` from the ``OSError`` of the failure (its
    cause).

    Example:
        >>> import errno
        >>> err = WriteError(errno.ENOSPC, "No space left on device", "/d/ls.npz", what="ls.npz")
        >>> print(err)
        could not write ls.npz to /d/ls.npz: No space left on device (errno 28, ENOSPC); nothing was left half-written
        >>> isinstance(err, OSError), err.errno == errno.ENOSPC, err.filename
        (True, True, '/d/ls.npz')
    """

    def __init__(self, errno: int | None, strerror: str | None, filename: str | None = None, *,
                 what: str | None = None, action: str = "write") -> None:
        super().__init__(errno, strerror, filename)
        self.what = what if what is not None else (Path(filename).name if filename else "a file")
        """What was being written, in words."""
        self.action = action
        """``"write"`` (a file) or ``"create"`` (a folder)."""

    def __reduce__(self) -> tuple[Any, ...]:  # pickled whole (a worker process may raise it)
        return (_rebuild, (type(self), self.errno, self.strerror, self.filename, self.what, self.action))

    def __str__(self) -> str:
        code = errno_codes.errorcode.get(self.errno, "") if isinstance(self.errno, int) else ""
        why = self.strerror or f"the {self.action} failed"
        if self.errno is not None:
            why += f" (errno {self.errno}{', ' + code if code else ''})"
        where = "at" if self.action == "create" else "to"
        return f"could not {self.action} {self.what} {where} {self.filename}: {why}; nothing was left half-written"


def _rebuild(cls: type[WriteError], errno: int | None, strerror: str | None, filename: str | None,
             what: str, action: str) -> WriteError:
    return cls(errno, strerror, filename, what=what, action=action)


class WritePermissionError(WriteError, PermissionError):
    """A :class:`WriteError` for want of permission (``EACCES``, ``EPERM``): also a ``PermissionError``."""


class WriteFileNotFoundError(WriteError, FileNotFoundError):
    """A :class:`WriteError` because a folder of the path vanished (``ENOENT``): also a ``FileNotFoundError``."""


class WriteFileExistsError(WriteError, FileExistsError):
    """A :class:`WriteError` because a part of the path exists as a file (``EEXIST``): also a ``FileExistsError``."""


class WriteNotADirectoryError(WriteError, NotADirectoryError):
    """A :class:`WriteError` because a part of the path is a file (``ENOTDIR``): also a ``NotADirectoryError``."""


class WriteIsADirectoryError(WriteError, IsADirectoryError):
    """A :class:`WriteError` because the path is a folder (``EISDIR``): also an ``IsADirectoryError``."""


_KINDS: tuple[tuple[type[OSError], type[WriteError]], ...] = (
    (PermissionError, WritePermissionError), (FileNotFoundError, WriteFileNotFoundError),
    (FileExistsError, WriteFileExistsError), (NotADirectoryError, WriteNotADirectoryError),
    (IsADirectoryError, WriteIsADirectoryError),
)


def write_error(err: OSError, path: str | os.PathLike, what: str | None = None, action: str = "write") -> WriteError:
    """The :class:`WriteError` for the failure ``err`` while writing ``what`` to ``path`` (raise it ``from err``).

    An ``err`` that is a :class:`WriteError` already is given back as it is (it names the innermost path).
    """
    if isinstance(err, WriteError):
        return err
    cls = next((ours for theirs, ours in _KINDS if isinstance(err, theirs)), WriteError)
    return cls(err.errno, err.strerror or str(err), os.fspath(path), what=what, action=action)


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_FILE_MODE = _file_mode()


def make_folder(folder: str | os.PathLike, what: str | None = None) -> list[Path]:
    """Create ``folder`` and its missing parents; the folders it created, outermost first.

    A failure raises :class:`WriteError` naming the folder (``what``: default "the folder") after removing again
    the folders this call created.
    """
    folder = Path(folder)
    missing = [p for p in (folder, *folder.parents) if not p.exists()][::-1]
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        _remove_folders(missing)
        raise write_error(err, folder, what or "the folder", "create") from err
    return missing


def _remove_folders(created: Sequence[Path]) -> None:
    """Remove the folders of ``created`` (outermost first) again, innermost first, where they are empty."""
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            return


def _write_temp(path: Path, data: bytes, what: str) -> Path:
    """``data`` in a synced temporary file beside ``path`` (removed again, and WriteError, on failure)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{HOST}-{os.getpid()}.", suffix=".tmp")
    except OSError as err:
        raise write_error(err, path, what) from err
    try:
        os.fchmod(fd, _FILE_MODE)  # mkstemp makes 0600 files; results are as readable as any file the user writes
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise write_error(err, path, what) from err
        raise
    return Path(tmp)


def atomic_write_files(files: Sequence[tuple[str | os.PathLike, bytes, str | None]]) -> list[Path]:
    """Write each ``(path, data, what)`` whole, and either all of them or none (as far as a file system allows).

    Every file's data goes to a synced temporary file beside it first; only when all are written are they moved
    into place (``os.replace``, which needs no space), in the order given. A failure of any of the writes raises
    :class:`WriteError` naming that path and ``what`` (default: the file's name) and leaves no file replaced, no
    temporary file and no folder this call created. Returns the paths.

    Example:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as d:
        ...     paths = atomic_write_files([(Path(d) / "a.txt", b"a", None), (Path(d) / "b.txt", b"b", None)])
        ...     [p.read_text() for p in paths]
        ['a', 'b']
    """
    targets = []
    for p, data, what in files:
        path = check_path(p, "path", what="file path")
        targets.append((path, data, what if what is not None else path.name))
    created: list[Path] = []
    temps: list[Path] = []
    try:
        for path, _, what in targets:
            created += make_folder(path.parent, f"the folder for {what}")
        for path, data, what in targets:
            temps.append(_write_temp(path, data, what))
        for (path, _, what), tmp in zip(targets, temps, strict=True):
            try:
                os.replace(tmp, path)
            except OSError as err:
                raise write_error(err, path, what) from err
    except BaseException:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        _remove_folders(created)
        raise
    return [path for path, _, _ in targets]


def atomic_write_bytes(path: str | os.PathLike, data: bytes, what: str | None = None) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``.

    Readers see the old file or the new one, never a part. The temporary file is named
    ``.<name>.<host>-<pid>.<random>.tmp``, so :meth:`ChunkStore.open` can remove those of killed writers. A write
    the file system refuses raises :class:`WriteError` naming ``path`` and ``what`` (default: the file's name),
    with the temporary file removed.
    """
    atomic_write_files([(path, data, what)])


def npz_bytes(**arrays: Any) -> bytes:
    """The bytes of an ``.npz`` file of ``arrays`` (``np.savez``), made in memory: nothing is written yet."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def atomic_write_npz(path: str | os.PathLike, **arrays: Any) -> Path:
    """Write ``arrays`` as an ``.npz`` file at ``path``, whole or not at all (:func:`atomic_write_bytes`).

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = atomic_write_npz(Path(d) / "a.npz", x=np.arange(3))
    ...     np.load(out)["x"].tolist()
    [0, 1, 2]
    """
    atomic_write_bytes(path, npz_bytes(**arrays))
    return Path(path)
