"""The chunk store of a landscape grid: finished chunks on disk that a rerun can trust.

Holds:

- :func:`fingerprint`: the SHA-256 of arrays and a JSON description (what a store's values depend on).
- :class:`ChunkStore`: one folder holding the finished chunks of one landscape, opened with
  :meth:`ChunkStore.open`. The guarantees:

  * **One landscape per folder.** ``manifest.json`` records the landscape's fingerprint. Opening checks it and
    writes it as one step under an advisory lock, so two processes can never both pass the check with different
    landscapes: the second one is refused. The lock is :mod:`filelock`'s (a ``flock`` on Linux, a Windows lock
    there): well kept, cross-platform, and a kernel lock that is released when its holder dies, which a lock file
    written by hand is not. Every chunk write re-checks the manifest under the same lock, and every chunk
    carries the fingerprint in its own record too.
  * **Shared work.** Processes on the same landscape claim chunks (``claims.json``, under the lock) before they
    evaluate them; a chunk claimed by a live process is waited for, not computed twice. A claim of a process
    that is gone (killed) is taken over.
  * **Checked files.** ``chunk-<index>.npy`` holds the values (``(size,)``, or ``(size, columns)`` rows of a
    value and its per-point statistics) and ``chunk-<index>.json`` the SHA-256 of its bytes, its shape and dtype.
    A chunk whose files are missing, truncated, corrupt or changed (checksum mismatch) is named in a warning,
    removed and computed again. A corrupt manifest is named in a warning and the store starts
    anew (its chunks cannot be attributed to a landscape).
  * **No leftovers.** Temporary files of killed writes are removed when a store is opened (when their writer is
    gone, or after an hour).
  * **File-system failures say where.** A write the file system refuses (a full disk, a read-only file system, no
    permission) raises :class:`~landscape_gym.common.atomic_files.WriteError`, an ``OSError`` with the errno of the
    failure, whose message names the path and what was being written ("chunk 3 of the landscape", "the manifest
    of the chunk store", "the lock file of the chunk store"). Nothing half-written is left: a chunk's values
    whose checksum record could not be written are removed again, and temporary files are removed.
  * **A complete store opens read-only.** Where the folder cannot be written (a read-only file system or
    mount, a folder of another user), a store whose every chunk is finished and checks out is read without the
    lock; one that is not complete is refused with a :class:`~landscape_gym.common.atomic_files.WriteError` naming the
    folder and how many chunks it lacks.

Liveness is judged by pid on the same host (a claim or temporary file of another host counts as live for an
hour), so a store shared over a network file system between machines stays correct but may compute a chunk twice.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import re
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock, Timeout

from landscape_gym.common.atomic_files import HOST as _HOST
from landscape_gym.common.atomic_files import TMP_NAME as _TMP_NAME
from landscape_gym.common.atomic_files import WriteError, atomic_write_bytes, make_folder, write_error
from landscape_gym.common.validation import check_path

__all__ = ["STORE_FORMAT", "ChunkStore", "atomic_write_bytes", "fingerprint"]

STORE_FORMAT = "landscape-gym/chunk-store-v2"
"""The manifest's ``format``; a store of another format is started anew."""

STALE_SECONDS = 3600.0
"""Age after which a temporary file or a claim whose writer cannot be checked (another host) counts as left over."""

_CHUNK_FILE = re.compile(r"chunk-\d+\.(npy|json)$")
_UNWRITABLE = (errno.EROFS, errno.EACCES, errno.EPERM)
"""The errno of a folder that cannot be written at all (rather than a full disk or a failing device)."""


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def fingerprint(arrays: Sequence[np.ndarray], description: dict[str, Any]) -> str:
    """SHA-256 (hex) of the float64 bytes of ``arrays`` and of ``description`` as sorted JSON."""
    h = hashlib.sha256(STORE_FORMAT.encode())
    for arr in arrays:
        a = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(description, sort_keys=True, default=_json_default).encode())
    return h.hexdigest()


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` of this host runs (a zombie, killed but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rpartition(")")[2].split()[:1] != ["Z"]


def _read_json(path: Path) -> Any:
    """The JSON document in ``path``; ``None`` if the file is missing; ``ValueError`` if it is not JSON."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    try:
        return json.loads(raw.decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{type(err).__name__}: {err}") from err


def _npy_bytes(values: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, values, allow_pickle=False)
    return buf.getvalue()


class ChunkStore:
    """The finished chunks of one landscape in ``folder`` (see the module docstring for the guarantees).

    Open it with :meth:`ChunkStore.open` (a context manager that gives back this process's claims on exit), then
    :meth:`load_finished`, :meth:`claim` each chunk before evaluating it, :meth:`write` it when done, and
    :meth:`read` the chunks other processes claimed.

    Example:
        >>> import tempfile, numpy as np
        >>> folder = tempfile.mkdtemp()
        >>> with ChunkStore.open(folder, fingerprint([np.arange(3.0)], {}), chunk_sizes=[2, 1]) as store:
        ...     store.claim(0), store.claim(0)
        ...     store.write(0, np.array([1.0, 2.0]))
        ('claimed', 'claimed')
        >>> with ChunkStore.open(folder, fingerprint([np.arange(3.0)], {}), chunk_sizes=[2, 1]) as store:
        ...     {c: v.tolist() for c, v in store.load_finished().items()}, store.claim(0), store.claim(1)
        ({0: [1.0, 2.0]}, 'done', 'claimed')
    """

    def __init__(self, folder: Path, fingerprint: str, chunk_sizes: Sequence[int], lock_timeout: float,
                 columns: int = 1) -> None:
        self.folder = folder
        """The store's folder."""
        self.fingerprint = fingerprint
        """The landscape's fingerprint (:func:`fingerprint`)."""
        self.chunk_sizes = [int(s) for s in chunk_sizes]
        """Number of values of each chunk."""
        self.columns = int(columns)
        """Columns of a chunk's rows: 1 (values alone, shape ``(size,)``) or ``1 + m`` (a value and ``m``
        statistics per point, shape ``(size, columns)``; a chunk of values alone is accepted too)."""
        self._lock = FileLock(str(folder / ".lock"), timeout=lock_timeout)
        self._token = f"{os.getpid()}-{time.time_ns()}"
        self._claimed: set[int] = set()
        self.read_only = False
        """Whether the store was opened read-only: complete, in a folder that cannot be written (:meth:`open`)."""

    # -- opening -------------------------------------------------------------------------------------------
    @classmethod
    @contextmanager
    def open(cls, folder: str | os.PathLike, fingerprint: str, chunk_sizes: Sequence[int], *,
             description: dict[str, Any] | None = None, lock_timeout: float = 120.0,
             columns: int = 1) -> Iterator[ChunkStore]:
        """Open (or create) the store of the landscape ``fingerprint`` in ``folder``.

        Under the lock: removes leftover temporary files, then reads the manifest; writes it if there is none
        (or it is corrupt: a warning, and the store's chunks are removed); raises ``ValueError`` if it belongs to
        a different landscape. ``description`` (plain JSON) goes into a new manifest for people to read.
        ``columns``: see :attr:`columns`. On exit, this process's unfinished claims are given back.

        A folder that cannot be written (its lock file cannot be opened: a read-only file system, no permission)
        is opened read-only (:attr:`read_only`) when the store there is complete, and refused with a
        :class:`~landscape_gym.common.atomic_files.WriteError` naming the folder otherwise.
        """
        if isinstance(columns, bool) or not isinstance(columns, int) or columns < 1:
            raise ValueError(f"`columns` should be an int >= 1. Received {columns!r}")
        path = check_path(folder, "chunk_dir", what="folder")
        if path.exists() and not path.is_dir():
            raise ValueError(f"`chunk_dir` should be a folder. Received {str(path)!r}, which is a file")
        if not path.is_dir():
            make_folder(path, "the chunk store's folder")
        store = cls(path, fingerprint, chunk_sizes, lock_timeout, columns)
        try:
            with store._locked():
                store._remove_leftover_temp_files()
                store._check_or_write_manifest(description or {})
        except WriteError as err:
            if err.errno not in _UNWRITABLE or Path(err.filename or "") != store._lock_path:
                raise
            store._open_read_only(err)
        try:
            yield store
        finally:
            store._give_back_claims()

    @property
    def _lock_path(self) -> Path:
        return self.folder / ".lock"

    @contextmanager
    def _locked(self) -> Iterator[None]:
        if self.read_only:  # a complete store is never written again: see _open_read_only
            yield
            return
        try:
            self._lock.acquire()
        except Timeout as err:
            raise TimeoutError(f"could not lock the chunk store {self.folder} (held by another process for more "
                               f"than {self._lock.timeout} s)") from err
        except OSError as err:  # filelock's own, from opening the lock file for writing
            raise write_error(err, self._lock_path, "the lock file of the chunk store") from err
        try:
            yield
        finally:
            self._lock.release()

    def _open_read_only(self, err: WriteError) -> None:
        """Read the store without the lock if it is complete; else raise ``err`` saying how much is missing.

        Reading without the lock is safe because a complete store is never written again: every chunk has its
        checksum record, so no process claims, writes or removes one (chunks are written only after a claim, and
        a claim is refused for a chunk whose record exists), and the manifest is written only where there is none
        or it is unreadable, which a complete store's is not. A process on another landscape is refused, not let
        in. Every file is replaced whole (:mod:`landscape_gym.common.atomic_files`), so even a concurrent writer could
        not show a part of one. A chunk that fails its check here is not removed (the folder cannot be written):
        the store counts as incomplete.
        """
        self.read_only = True
        try:
            doc = _read_json(self.folder / "manifest.json")
        except (OSError, ValueError):
            doc = None
        if isinstance(doc, dict) and isinstance(doc.get("fingerprint"), str) and doc["fingerprint"] != self.fingerprint:
            self._refuse_other_landscape(doc["fingerprint"])
        finished = 0
        if isinstance(doc, dict) and doc.get("fingerprint") == self.fingerprint:
            finished = sum(self._validated(index, remove=False) is not None for index in range(len(self.chunk_sizes)))
        if finished < len(self.chunk_sizes):
            state = (f"{finished} of its {len(self.chunk_sizes)} chunks are finished" if doc is not None
                     else "it has no manifest of this landscape")
            raise type(err)(err.errno, err.strerror, err.filename,
                             what=f"the lock file of the chunk store (the folder cannot be written and the store "
                                  f"is not complete: {state}; give a `chunk_dir` that can be written)") from err

    def _remove_leftover_temp_files(self) -> None:
        now = time.time()
        for tmp in self.folder.glob(".*.tmp"):
            m = _TMP_NAME.search(tmp.name)
            try:
                age = now - tmp.stat().st_mtime
            except FileNotFoundError:
                continue
            gone = m is not None and m["host"] == _HOST and not _pid_alive(int(m["pid"]))
            if gone or age > STALE_SECONDS:
                try:
                    tmp.unlink(missing_ok=True)
                except OSError:  # not ours to remove (a folder of another user): harmless, it is never read
                    pass

    def _refuse_other_landscape(self, theirs: str) -> None:
        raise ValueError(
            f"`chunk_dir` {self.folder} holds chunks of a different landscape (fingerprint "
            f"{theirs[:16]}, this one {self.fingerprint[:16]}); use another folder or delete it")

    def _check_or_write_manifest(self, description: dict[str, Any]) -> None:
        manifest = self.folder / "manifest.json"
        try:
            doc = _read_json(manifest)
            if doc is not None and (not isinstance(doc, dict) or doc.get("format") != STORE_FORMAT
                                    or not isinstance(doc.get("fingerprint"), str)):
                raise ValueError(f"not a manifest of format {STORE_FORMAT}")
        except ValueError as err:
            warnings.warn(f"chunk store manifest {manifest} is unreadable ({err}); its chunks cannot be attributed "
                          "to a landscape, so they are removed and the store starts anew", stacklevel=4)
            doc = None
        if doc is not None:
            if doc["fingerprint"] != self.fingerprint:
                self._refuse_other_landscape(doc["fingerprint"])
            return
        for f in self.folder.iterdir():
            if _CHUNK_FILE.fullmatch(f.name) or f.name == "claims.json":
                f.unlink(missing_ok=True)
        doc = {"format": STORE_FORMAT, "fingerprint": self.fingerprint, "chunk_sizes": self.chunk_sizes,
               "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "landscape": description}
        atomic_write_bytes(manifest, json.dumps(doc, indent=1, default=_json_default).encode(),
                           "the manifest of the chunk store")

    def _recheck_manifest(self) -> None:
        """Raise unless the manifest on disk is still this landscape's (called under the lock)."""
        try:
            doc = _read_json(self.folder / "manifest.json")
        except ValueError:
            doc = None
        if not isinstance(doc, dict) or doc.get("fingerprint") != self.fingerprint:
            raise RuntimeError(f"the chunk store {self.folder} was removed or taken over by another landscape "
                               "while this one ran; nothing more is written there")

    # -- chunks --------------------------------------------------------------------------------------------
    def _paths(self, index: int) -> tuple[Path, Path]:
        stem = self.folder / f"chunk-{index:06d}"
        return stem.with_suffix(".npy"), stem.with_suffix(".json")

    def _validated(self, index: int, remove: bool = True) -> np.ndarray | None:
        """Chunk ``index`` if its files exist and check out; a bad one is named in a warning and removed (unless
        ``remove`` is False: the read-only check of a store)."""
        npy, record_path = self._paths(index)
        if not npy.exists() and not record_path.exists():
            return None
        shapes = self._shapes(index)
        try:
            record = _read_json(record_path)
            if not isinstance(record, dict):
                raise ValueError("its checksum record is missing" if record is None else "bad checksum record")
            if record.get("fingerprint") != self.fingerprint or record.get("index") != index:
                raise ValueError("its record belongs to another landscape or chunk")
            raw = npy.read_bytes()
            if hashlib.sha256(raw).hexdigest() != record.get("sha256"):
                raise ValueError("its bytes do not match the checksum recorded when it was written")
            values = np.load(io.BytesIO(raw), allow_pickle=False)
            if values.shape not in shapes or values.dtype != np.float64:
                raise ValueError(f"shape {values.shape} and dtype {values.dtype}, expected "
                                 f"{' or '.join(map(str, shapes))} float64")
        except (OSError, ValueError, EOFError) as err:
            if not remove:
                warnings.warn(f"chunk file {npy} is not trusted ({err})", stacklevel=3)
                return None
            warnings.warn(f"chunk file {npy} is not trusted ({err}); it is computed again", stacklevel=3)
            npy.unlink(missing_ok=True)
            record_path.unlink(missing_ok=True)
            return None
        return values

    def load_finished(self) -> dict[int, np.ndarray]:
        """The finished chunks that check out, by index (after re-checking the manifest under the lock)."""
        out = {}
        with self._locked():
            self._recheck_manifest()
            for index in range(len(self.chunk_sizes)):
                values = self._validated(index)
                if values is not None:
                    out[index] = values
        return out

    def read(self, index: int) -> np.ndarray | None:
        """Chunk ``index`` if it is finished and checks out, else ``None`` (a bad one is removed)."""
        with self._locked():
            self._recheck_manifest()
            return self._validated(index)

    def _claim_is_live(self, claim: Any) -> bool:
        if not isinstance(claim, dict):
            return False
        if claim.get("host") != _HOST:
            return time.time() - float(claim.get("time", 0.0)) < STALE_SECONDS
        pid = claim.get("pid")
        if pid == os.getpid():
            return claim.get("token") == self._token  # an earlier, interrupted call of this process is gone
        return isinstance(pid, int) and _pid_alive(pid)

    def _claims(self) -> dict[str, Any]:
        try:
            claims = _read_json(self.folder / "claims.json")
        except ValueError:
            claims = None
        return claims if isinstance(claims, dict) else {}

    def claim(self, index: int) -> str:
        """Claim chunk ``index`` for this process: ``"claimed"`` (evaluate it), ``"done"`` (finished on disk) or
        ``"busy"`` (a live process claimed it)."""
        with self._locked():
            self._recheck_manifest()
            if self._paths(index)[1].exists():
                return "done"
            claims = self._claims()
            if self._claim_is_live(claims.get(str(index))) and index not in self._claimed:
                return "busy"
            claims = {k: c for k, c in claims.items() if self._claim_is_live(c)}
            claims[str(index)] = {"pid": os.getpid(), "host": _HOST, "token": self._token, "time": time.time()}
            atomic_write_bytes(self.folder / "claims.json", json.dumps(claims).encode(),
                               "the claims file of the chunk store")
            self._claimed.add(index)
            return "claimed"

    def _shapes(self, index: int) -> list[tuple[int, ...]]:
        size = self.chunk_sizes[index]
        return [(size,)] if self.columns == 1 else [(size, self.columns), (size,)]

    def write(self, index: int, values: np.ndarray) -> None:
        """Store chunk ``index`` (``float64`` of its size, or its rows: :attr:`columns`): values, then checksum
        record, then the claim dropped.

        A write the file system refuses raises :class:`~landscape_gym.common.atomic_files.WriteError` naming the file
        and the chunk; the chunk's values are removed again when its record could not be written (no half chunk).
        """
        if self.read_only:
            raise RuntimeError(f"the chunk store {self.folder} was opened read-only (it is complete); nothing is "
                               "written there")
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.shape not in self._shapes(index):
            raise ValueError(f"chunk {index} should have shape {' or '.join(map(str, self._shapes(index)))}. "
                             f"Received {values.shape}")
        raw = _npy_bytes(values)
        record = {"format": STORE_FORMAT, "fingerprint": self.fingerprint, "index": index,
                  "sha256": hashlib.sha256(raw).hexdigest(), "shape": list(values.shape), "dtype": values.dtype.str}
        npy, record_path = self._paths(index)
        with self._locked():
            self._recheck_manifest()
            atomic_write_bytes(npy, raw, f"chunk {index} of the landscape")
            try:
                atomic_write_bytes(record_path, json.dumps(record).encode(),
                                   f"the checksum record of chunk {index} of the landscape")
            except BaseException:
                npy.unlink(missing_ok=True)  # values without a record would be distrusted and removed anyway
                raise
            self._drop_claims({index})

    def _drop_claims(self, indices: set[int]) -> None:
        claims = self._claims()
        kept = {k: c for k, c in claims.items()
                if not (int(k) in indices and isinstance(c, dict) and c.get("token") == self._token)}
        if kept != claims:
            atomic_write_bytes(self.folder / "claims.json", json.dumps(kept).encode(),
                               "the claims file of the chunk store")
        self._claimed -= indices

    def _give_back_claims(self) -> None:
        if not self._claimed:
            return
        try:
            with self._locked():
                self._drop_claims(set(self._claimed))
        except (OSError, TimeoutError):  # the store is gone or locked for good: the claims go stale on their own
            self._claimed.clear()

    # -- sharing the work ----------------------------------------------------------------------------------
    def _claim_each(self, chunks: list[int], points: Callable[[int], np.ndarray],
                 elsewhere: list[int]) -> Iterator[tuple[int, np.ndarray]]:
        # Claimed one by one as the backend asks for work, so two processes interleave.
        for c in chunks:
            if self.claim(c) == "claimed":
                yield c, points(c)
            else:
                elsewhere.append(c)

    def fill(self, points: Callable[[int], np.ndarray], run: Callable[[Iterator[tuple[int, np.ndarray]]], None],
             on_loaded: Callable[[int, np.ndarray], None], poll_seconds: float = 0.2) -> None:
        """Make every chunk finished: hand the stored ones to ``on_loaded(index, values)`` and evaluate the rest.

        ``run`` gets an iterator of ``(index, points(index))`` and must :meth:`write` each chunk it evaluates; a
        chunk is handed to it only after this process claimed it. Chunks finished or claimed by another live
        process are read from the store once done (polled every ``poll_seconds``), and evaluated here if that
        process is gone or its chunk does not check out.
        """
        finished = self.load_finished()
        for c, values in finished.items():
            on_loaded(c, values)
        pending = [c for c in range(len(self.chunk_sizes)) if c not in finished]
        while pending:
            elsewhere: list[int] = []
            run(self._claim_each(pending, points, elsewhere))
            waiting: list[int] = []
            for c in elsewhere:
                done = self.read(c)
                if done is None:
                    waiting.append(c)
                else:
                    on_loaded(c, done)
            if len(waiting) == len(pending):  # nothing moved: another process still works on these
                time.sleep(poll_seconds)
            pending = waiting
