"""File-system failures: a full disk, a read-only file system and a missing permission name the path and what was
being written, leave nothing half-written, and a complete chunk store still opens where it cannot be written.

The full disk is a small tmpfs and the read-only file system a read-only bind mount, both mounted and unmounted by
the test (they are skipped, with the reason, where mounting is not allowed: not root, or no mount command). Missing
permissions are injected (root may write anywhere), as are failures at one exact write.
"""

from __future__ import annotations

import errno
import os
import pickle
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.common import atomic_files
from landscape_gym.common.atomic_files import WriteError, WritePermissionError, atomic_write_bytes, atomic_write_files
from landscape_gym.grid import chunk_store
from landscape_gym.grid.chunk_store import ChunkStore
from landscape_gym.grid.landscape import Landscape, evaluate, load_landscape
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic

RES, BATCH = 64, 512  # 8 chunks of 512 values: 4 KiB and more each, so a 64 KiB disk fills up half-way


def _objective() -> IllConditionedQuadratic:
    return IllConditionedQuadratic(dim=4, k=1, eps=0.1)


def _grid(chunk_dir: Path | None = None) -> Landscape:
    f = _objective()
    return evaluate(f, random_plane(f.center, seed=0), 1.0, RES, batch_size=BATCH, chunk_dir=chunk_dir)


def _small() -> Landscape:
    """A 16 × 16 landscape: its .npz and its .json fit in a few pages of the small disk beside an earlier one."""
    f = _objective()
    return evaluate(f, random_plane(f.center, seed=0), 1.0, 16)


def _mount(*args: str) -> None:
    if os.geteuid() != 0:
        pytest.skip("mounting a file system needs root")
    if shutil.which("mount") is None:
        pytest.skip("no `mount` command")
    done = subprocess.run(["mount", *args], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"mounting is not allowed here: mount {' '.join(args)}: {done.stderr.strip()}")


def _umount(path: Path) -> None:
    subprocess.run(["umount", str(path)], check=True, capture_output=True)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 64 KiB tmpfs at ``tmp_path/disk``, unmounted after the test."""
    disk = tmp_path / "disk"
    disk.mkdir()
    _mount("-t", "tmpfs", "-o", "size=64k,mode=0755", "tmpfs", str(disk))
    try:
        yield disk
    finally:
        _umount(disk)


@pytest.fixture
def read_only_view(tmp_path: Path) -> Iterator[tuple[Path, Path]]:
    """``(folder, view)``: a writable folder and a read-only bind mount of it, unmounted after the test."""
    folder, view = tmp_path / "store", tmp_path / "view"
    folder.mkdir()
    view.mkdir()
    _mount("--bind", str(folder), str(view))
    try:
        done = subprocess.run(["mount", "-o", "remount,bind,ro", str(view)], capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"a read-only remount is not allowed here: {done.stderr.strip()}")
        yield folder, view
    finally:
        _umount(view)


def _fill(disk: Path, leave: int = 0) -> None:
    """Fill ``disk`` until ``leave`` bytes (whole pages) are free."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as fh:
        fh.write(b"\0" * max(free - leave, 0))


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _assert_whole_chunks(store: Path, reference: np.ndarray) -> int:
    """No temporary file, every chunk a checked pair whose values are the reference's; the number of chunks."""
    names = {p.name for p in store.iterdir()}
    assert not [n for n in names if n.endswith(".tmp")], names
    npys = sorted(n for n in names if n.startswith("chunk-") and n.endswith(".npy"))
    records = sorted(n for n in names if n.startswith("chunk-") and n.endswith(".json"))
    assert [n[:-4] for n in npys] == [n[:-5] for n in records], names  # no values without their record, nor back
    flat = reference.ravel()
    for name in npys:
        index = int(name[6:12])
        rows = np.load(store / name)
        np.testing.assert_array_equal(rows[:, 0] if rows.ndim == 2 else rows, flat[index * BATCH:(index + 1) * BATCH])
    return len(npys)


# -- the full disk -------------------------------------------------------------------------------------------------
def test_a_full_disk_during_a_grid_names_the_file_and_leaves_only_whole_chunks(small_disk, tmp_path):
    reference = _grid().values
    store = small_disk / "store"
    with pytest.raises(WriteError) as err:
        _grid(store)
    assert err.value.errno == errno.ENOSPC and isinstance(err.value, OSError)
    assert str(store) in err.value.filename
    message = str(err.value)
    assert message.startswith("could not write ") and "No space left on device (errno 28, ENOSPC)" in message
    assert err.value.filename in message
    assert any(what in message for what in ("of the landscape", "the claims file of the chunk store")), message
    finished = _assert_whole_chunks(store, reference)
    assert 1 <= finished < RES * RES // BATCH
    # a rerun on a disk with room resumes from the whole chunks and gives the grid of an uninterrupted run
    roomy = tmp_path / "roomy"
    shutil.copytree(store, roomy)
    again = _grid(roomy)
    assert again.metadata["n_evaluated_now"] == RES * RES - finished * BATCH
    np.testing.assert_array_equal(again.values, reference)


def test_a_full_disk_before_the_manifest_names_the_manifest(small_disk):
    store = small_disk / "store"
    store.mkdir()
    _fill(small_disk)
    with pytest.raises(WriteError, match=r"could not write the manifest of the chunk store to .*/store/manifest\.json"
                                         r": No space left on device") as err:
        _grid(store)
    assert err.value.errno == errno.ENOSPC
    assert sorted(p.name for p in store.iterdir()) == [".lock"]  # the lock file is empty: nothing else was made


def test_a_full_disk_in_landscape_save_writes_neither_file_and_keeps_the_earlier_landscape(small_disk):
    ls = _small()
    old = ls.save(small_disk / "ls")
    before = _contents(small_disk)
    newer = Landscape(values=ls.values + 1.0, alpha=ls.alpha, beta=ls.beta, plane=ls.plane)
    _fill(small_disk)
    with pytest.raises(WriteError, match=r"could not write the landscape's values ls\.npz to .*/disk/ls\.npz: No "
                                         r"space left on device") as err:
        newer.save(small_disk / "ls")
    assert err.value.errno == errno.ENOSPC
    (small_disk / "filler").unlink()
    assert _contents(small_disk) == before  # no temporary file; the earlier landscape as it was
    np.testing.assert_array_equal(load_landscape(old).values, ls.values)


def test_a_full_disk_at_the_second_file_of_a_landscape_replaces_neither(small_disk):
    ls = _small()
    old = ls.save(small_disk / "ls")
    before = _contents(small_disk)
    newer = Landscape(values=ls.values + 1.0, alpha=ls.alpha, beta=ls.beta, plane=ls.plane)
    npz_pages = -(-len(atomic_files.npz_bytes(values=newer.values, alpha=newer.alpha, beta=newer.beta,
                                              center=ls.plane.center, u=ls.plane.u, v=ls.plane.v)) // 4096)
    _fill(small_disk, leave=npz_pages * 4096)  # room for the new .npz, none for the .json
    with pytest.raises(WriteError, match=r"could not write the landscape's description ls\.json to .*/ls\.json"):
        newer.save(small_disk / "ls")
    (small_disk / "filler").unlink()
    assert _contents(small_disk) == before
    np.testing.assert_array_equal(load_landscape(old).values, ls.values)


def test_a_full_disk_removes_the_folders_the_write_made(small_disk):
    _fill(small_disk)
    with pytest.raises(WriteError, match=r"could not write the landscape's values ls\.npz to .*/a/b/ls\.npz"):
        _grid().save(small_disk / "a" / "b" / "ls")
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler"]


# -- a read-only file system ---------------------------------------------------------------------------------------
def test_a_complete_store_opens_read_only_and_gives_the_same_grid(read_only_view):
    folder, view = read_only_view
    written = _grid(folder)
    files = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()}
    again = _grid(view)
    assert again.metadata["n_evaluated_now"] == 0
    np.testing.assert_array_equal(again.values, written.values)
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.iterdir()} == files
    with ChunkStore.open(view, _fingerprint_of(folder), [BATCH] * 8) as store:
        assert store.read_only
        with pytest.raises(RuntimeError, match="opened read-only"):
            store.write(0, np.zeros(BATCH))


def _fingerprint_of(folder: Path) -> str:
    import json

    return json.loads((folder / "manifest.json").read_text())["fingerprint"]


def test_an_incomplete_store_on_a_read_only_file_system_is_refused_naming_it(read_only_view):
    folder, view = read_only_view
    _grid(folder)
    for name in ("chunk-000005.npy", "chunk-000005.json", "chunk-000006.npy", "chunk-000006.json"):
        (folder / name).unlink()
    files = _contents(folder)
    with pytest.raises(WriteError, match=r"could not write the lock file of the chunk store \(the folder cannot be "
                                         r"written and the store is not complete: 6 of its 8 chunks are finished; "
                                         r"give a `chunk_dir` that can be written\) to .*/view/\.lock: Read-only file "
                                         r"system \(errno 30, EROFS\)") as err:
        _grid(view)
    assert err.value.errno == errno.EROFS and err.value.filename == str(view / ".lock")
    assert _contents(folder) == files


def test_a_store_of_another_landscape_on_a_read_only_file_system_is_refused_as_such(read_only_view):
    folder, view = read_only_view
    _grid(folder)
    f = _objective()
    with pytest.raises(ValueError, match=r"`chunk_dir` .*/view holds chunks of a different landscape"):
        evaluate(f, random_plane(f.center, seed=1), 1.0, RES, batch_size=BATCH, chunk_dir=view)


def test_a_new_store_on_a_read_only_file_system_names_its_folder(read_only_view):
    _, view = read_only_view
    with pytest.raises(WriteError, match=r"could not create the chunk store's folder at .*/view/new: Read-only "
                                         r"file system"):
        _grid(view / "new")
    with pytest.raises(WriteError, match=r"could not write the lock file of the chunk store .*: 0 of its 8 chunks|"
                                         r"it has no manifest"):
        _grid(view)


def test_landscape_save_on_a_read_only_file_system(read_only_view):
    folder, view = read_only_view
    ls = _grid()
    ls.save(folder / "ls")
    np.testing.assert_array_equal(load_landscape(view / "ls").values, ls.values)  # reading needs no write
    with pytest.raises(WriteError, match=r"could not write the landscape's values other\.npz to .*/view/other\.npz: "
                                         r"Read-only file system \(errno 30, EROFS\)"):
        ls.save(view / "other")
    assert sorted(p.name for p in folder.iterdir()) == ["ls.json", "ls.npz"]


# -- permissions (injected: root may write anywhere) -----------------------------------------------------------------
class _DeniedLock:
    def __init__(self, path: str, timeout: float = -1) -> None:
        self.path, self.timeout = path, timeout

    def acquire(self) -> None:
        raise PermissionError(errno.EACCES, "Permission denied", self.path)

    def release(self) -> None:  # pragma: no cover - never acquired
        pass


def test_a_store_whose_lock_is_denied_opens_read_only_when_complete(tmp_path, monkeypatch):
    written = _grid(tmp_path)
    monkeypatch.setattr(chunk_store, "FileLock", _DeniedLock)
    again = _grid(tmp_path)
    assert again.metadata["n_evaluated_now"] == 0
    np.testing.assert_array_equal(again.values, written.values)
    (tmp_path / "chunk-000007.json").unlink()
    with pytest.warns(UserWarning, match=r"chunk-000007\.npy is not trusted \(its checksum record is missing\)$"), \
            pytest.raises(WritePermissionError, match=r"could not write the lock file of the chunk store \(.*7 of its "
                                                   r"8 chunks are finished.*\) to .*/\.lock: Permission denied "
                                                   r"\(errno 13, EACCES\)") as err:
        _grid(tmp_path)
    assert isinstance(err.value, PermissionError) and err.value.errno == errno.EACCES


def test_a_denied_replace_leaves_no_temporary_file(tmp_path, monkeypatch):
    def denied(src: str, dst: str) -> None:
        raise PermissionError(errno.EPERM, "Operation not permitted", dst)

    (tmp_path / "old.txt").write_bytes(b"old")
    monkeypatch.setattr(atomic_files.os, "replace", denied)
    with pytest.raises(WritePermissionError, match=r"could not write the summary to .*/old\.txt: Operation not "
                                                   r"permitted \(errno 1, EPERM\); nothing was left half-written"):
        atomic_write_bytes(tmp_path / "old.txt", b"new", "the summary")
    assert _contents(tmp_path) == {"old.txt": b"old"}


def test_a_failed_checksum_record_takes_its_chunk_values_with_it(tmp_path, monkeypatch):
    real = chunk_store.atomic_write_bytes

    def full_at_record_2(path: Path, data: bytes, what: str | None = None) -> None:
        if Path(path).name == "chunk-000002.json":
            raise atomic_files.write_error(OSError(errno.ENOSPC, "No space left on device"), path, what)
        real(path, data, what)

    monkeypatch.setattr(chunk_store, "atomic_write_bytes", full_at_record_2)
    with pytest.raises(WriteError, match=r"could not write the checksum record of chunk 2 of the landscape to "
                                         r".*/chunk-000002\.json: No space left on device"):
        _grid(tmp_path)
    assert _assert_whole_chunks(tmp_path, _grid().values) == 2
    assert not (tmp_path / "chunk-000002.npy").exists()


def test_write_error_keeps_errno_filename_and_pickles():
    err = atomic_files.write_error(PermissionError(errno.EACCES, "Permission denied"), "/data/x.npz", "x.npz")
    again = pickle.loads(pickle.dumps(err))
    assert type(again) is WritePermissionError and isinstance(again, PermissionError)
    assert (again.errno, again.strerror, again.filename, again.what) == (errno.EACCES, "Permission denied",
                                                                          "/data/x.npz", "x.npz")
    assert str(again) == str(err) == ("could not write x.npz to /data/x.npz: Permission denied (errno 13, EACCES); "
                                      "nothing was left half-written")
    plain = atomic_files.write_error(OSError(errno.EROFS, "Read-only file system"), "/ro/y")
    assert type(plain) is WriteError and plain.what == "y"


def test_atomic_write_files_writes_all_or_none(tmp_path, monkeypatch):
    real = atomic_files._write_temp
    calls = []

    def second_fails(path: Path, data: bytes, what: str) -> Path:
        calls.append(path.name)
        if len(calls) == 2:
            raise atomic_files.write_error(OSError(errno.EIO, "Input/output error"), path, what)
        return real(path, data, what)

    (tmp_path / "a").write_bytes(b"A0")
    monkeypatch.setattr(atomic_files, "_write_temp", second_fails)
    with pytest.raises(WriteError, match=r"could not write b to .*/b: Input/output error \(errno 5, EIO\)"):
        atomic_write_files([(tmp_path / "a", b"A1", None), (tmp_path / "b", b"B1", None)])
    assert _contents(tmp_path) == {"a": b"A0"}
