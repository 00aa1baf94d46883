"""The chunk store under faults: corrupt and changed files, leftovers, concurrent writers, kills and retries.

The values every test compares against come from the same grid evaluated without a store (no files involved).
Concurrent writers are real processes (``multiprocessing`` with fork, ``subprocess`` for SIGKILL).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.grid.chunk_store import ChunkStore, atomic_write_bytes, fingerprint
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.base import Objective
from landscape_gym.objectives.pendulum import PendulumTrajectory

RES, BATCH = 8, 4  # 64 points in 16 chunks of 4


class SlowSphere(Objective):
    """``-|x|² - 1`` after ``delay`` seconds per batch; ``fail_after`` batches, then it raises."""

    def __init__(self, dim: int = 3, delay: float = 0.0, fail_after: int | None = None):
        super().__init__(dim=dim, center=np.zeros(dim), sense="max", name="slow-sphere", label="return")
        self.delay, self.fail_after, self.calls = delay, fail_after, 0

    def _evaluate(self, X):
        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise RuntimeError("killed")
        time.sleep(self.delay)
        return -(X**2).sum(axis=1) - 1.0


def reference(seed: int = 0) -> np.ndarray:
    f = SlowSphere()
    return evaluate(f, random_plane(f.center, seed=seed), resolution=RES, batch_size=BATCH).values


def run(store, seed=0, **kwargs):
    f = SlowSphere(**{k: kwargs.pop(k) for k in ("delay", "fail_after") if k in kwargs})
    return evaluate(f, random_plane(f.center, seed=seed), resolution=RES, batch_size=BATCH, chunk_dir=store,
                    **kwargs)


def fresh_store(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a fresh store warns about nothing
        first = run(tmp_path)
    np.testing.assert_array_equal(first.values, reference())
    return tmp_path


# -- corrupt, truncated and changed files --------------------------------------------------------------------
def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[:40])


def _replace_values(path: Path) -> None:  # a valid .npy of the right shape and dtype, other numbers
    np.save(path, np.full(BATCH, 7.0))


def _garbage(path: Path) -> None:
    path.write_bytes(b"\x00\xffnot a chunk")


@pytest.mark.parametrize("damage,reason", [
    (_truncate, "checksum"),
    (_replace_values, "checksum"),
    (_garbage, "checksum"),
    (lambda p: p.unlink(), "No such file"),
    (lambda p: p.with_suffix(".json").unlink(), "checksum record is missing"),
    (lambda p: p.with_suffix(".json").write_text("{trunc"), "JSONDecodeError"),
])
def test_a_bad_chunk_is_named_and_computed_again(tmp_path, damage, reason):
    store = fresh_store(tmp_path)
    bad = store / "chunk-000005.npy"
    damage(bad)
    with pytest.warns(UserWarning, match=rf"chunk file {bad}.*{reason}"):
        again = run(store)
    assert again.metadata["n_evaluated_now"] == BATCH  # that chunk alone
    np.testing.assert_array_equal(again.values, reference())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert run(store).metadata["n_evaluated_now"] == 0  # and it is trusted once rewritten


def test_a_chunk_of_the_wrong_shape_with_a_matching_checksum_is_not_trusted(tmp_path):
    store = fresh_store(tmp_path)
    bad = store / "chunk-000002.npy"
    np.save(bad, np.zeros(BATCH + 1))
    record = json.loads(bad.with_suffix(".json").read_text())
    record["sha256"] = hashlib.sha256(bad.read_bytes()).hexdigest()
    bad.with_suffix(".json").write_text(json.dumps(record))
    with pytest.warns(UserWarning, match=r"chunk-000002.npy.*shape \(5,\)"):
        again = run(store)
    np.testing.assert_array_equal(again.values, reference())


def test_a_chunk_copied_from_another_landscape_is_not_trusted(tmp_path):
    a, b = fresh_store(tmp_path / "a"), tmp_path / "b"
    run(b, seed=1)
    for suffix in (".npy", ".json"):
        (a / f"chunk-000003{suffix}").write_bytes((b / f"chunk-000003{suffix}").read_bytes())
    with pytest.warns(UserWarning, match="another landscape"):
        again = run(a)
    np.testing.assert_array_equal(again.values, reference())


@pytest.mark.parametrize("content", [b"", b'{"format": "landscape-gym/chunk-store-v2", "fing', b"\x00\x01", b"[1, 2]"])
def test_a_corrupt_manifest_starts_the_store_anew(tmp_path, content):
    store = fresh_store(tmp_path)
    (store / "manifest.json").write_bytes(content)
    with pytest.warns(UserWarning, match=rf"manifest {store / 'manifest.json'} is unreadable"):
        again = run(store)
    assert again.metadata["n_evaluated_now"] == RES * RES  # nothing could be attributed
    np.testing.assert_array_equal(again.values, reference())
    assert json.loads((store / "manifest.json").read_text())["fingerprint"]


def test_a_different_landscape_is_refused_and_the_store_kept(tmp_path):
    store = fresh_store(tmp_path)
    with pytest.raises(ValueError, match="holds chunks of a different landscape"):
        run(store, seed=1)
    assert run(store).metadata["n_evaluated_now"] == 0


def test_a_store_taken_over_while_running_is_not_written(tmp_path):
    class TakeOver(SlowSphere):
        def _evaluate(self, X):
            if self.calls == 2:  # another process restarts the store for another landscape
                doc = json.loads((tmp_path / "manifest.json").read_text())
                atomic_write_bytes(tmp_path / "manifest.json", json.dumps({**doc, "fingerprint": "0" * 64}).encode())
            return super()._evaluate(X)

    f = TakeOver()
    with pytest.raises(RuntimeError, match="taken over by another landscape"):
        evaluate(f, random_plane(f.center, seed=0), resolution=RES, batch_size=BATCH, chunk_dir=tmp_path)
    assert sorted(p.name for p in tmp_path.glob("chunk-*.npy")) == ["chunk-000000.npy", "chunk-000001.npy"]


def test_a_file_where_the_folder_should_be(tmp_path):
    (tmp_path / "store").write_text("x")
    with pytest.raises(ValueError, match="`chunk_dir` should be a folder"):
        run(tmp_path / "store")


# -- leftovers of killed writes ------------------------------------------------------------------------------
KILLED_WRITER = textwrap.dedent("""
    import os, sys
    from landscape_gym.grid import chunk_store
    os.replace = lambda *a: os._exit(0)  # killed after the temporary file is written, before it is renamed
    chunk_store.atomic_write_bytes(sys.argv[1], b"x" * 1000)
""")


def test_temp_files_of_killed_writers_are_removed_when_the_store_opens(tmp_path):
    store = fresh_store(tmp_path)
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(store / "chunk-000001.npy")])
    assert writer.wait(timeout=60) == 0
    (left,) = store.glob(".chunk-000001.npy.*.tmp")
    host, pid = left.name[len(".chunk-000001.npy."):].split(".")[0].rsplit("-", 1)
    assert int(pid) == writer.pid  # the temporary name carries the writer's pid
    live = store / f".chunk-000002.npy.{host}-{os.getpid()}.abc123.tmp"  # a write of this (live) process
    old = store / ".chunk-000003.npy.oldname.tmp"  # a name without host and pid: removed by age only
    young = store / ".chunk-000004.npy.youngname.tmp"
    for f in (live, old, young):
        f.write_bytes(b"")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    assert run(store).metadata["n_evaluated_now"] == 0
    assert not left.exists() and not old.exists()
    assert live.exists() and young.exists()  # their writers may still be writing


# -- resume ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["inprocess", "processes"])
def test_an_interrupted_run_resumes_exactly(tmp_path, backend):
    with pytest.raises(RuntimeError, match="killed"):
        run(tmp_path, fail_after=5, backend=backend, workers=2)
    finished = len(list(tmp_path.glob("chunk-*.json")))
    assert (finished == 5) if backend == "inprocess" else (0 < finished < 16)
    again = run(tmp_path, backend=backend, workers=2)
    assert again.metadata["n_evaluated_now"] == RES * RES - finished * BATCH
    np.testing.assert_array_equal(again.values, reference())


def test_retrying_with_the_same_objective_instance_resumes(tmp_path):
    class Flaky(PendulumTrajectory):  # the real objective, interrupted after 3 batches
        fail = True
        calls = 0

        def _evaluate(self, X):
            type(self).calls += 1
            if self.fail and self.calls > 3:
                raise KeyboardInterrupt
            return super()._evaluate(X)

    f = Flaky(20)
    plane = random_plane(f.center, seed=0)
    full = evaluate(PendulumTrajectory(20), plane, 0.5, 6, batch_size=5).values
    with pytest.raises(KeyboardInterrupt):
        evaluate(f, plane, 0.5, 6, batch_size=5, chunk_dir=tmp_path)
    Flaky.fail = False
    again = evaluate(f, plane, 0.5, 6, batch_size=5, chunk_dir=tmp_path)  # not "a different landscape"
    assert again.metadata["n_evaluated_now"] == 36 - 3 * 5
    np.testing.assert_array_equal(again.values, full)


SIGKILLED = textwrap.dedent("""
    import sys, time, numpy as np
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.objectives.base import Objective

    class SlowSphere(Objective):
        def __init__(self, dim=3):
            super().__init__(dim=dim, center=np.zeros(dim), sense="max", name="slow-sphere", label="return")
        def _evaluate(self, X):
            time.sleep(0.4)  # slow enough that the poller, late under load, still kills it mid-grid
            return -(X**2).sum(axis=1) - 1.0

    f = SlowSphere()
    evaluate(f, random_plane(f.center, seed=0), resolution=8, batch_size=4, chunk_dir=sys.argv[1],
             backend=sys.argv[2], workers=2)
""")


@pytest.mark.parametrize("backend", ["inprocess", "processes"])
def test_a_sigkilled_run_resumes_exactly_and_its_claims_are_taken_over(tmp_path, backend):
    proc = subprocess.Popen([sys.executable, "-c", SIGKILLED, str(tmp_path), backend])
    deadline = time.monotonic() + 60

    def mid_chunk() -> bool:  # 4 chunks done and one claimed (not the instant between a chunk and the next claim)
        try:
            claims = json.loads((tmp_path / "claims.json").read_text())
        except (FileNotFoundError, ValueError):
            return False
        in_flight = [c for c in claims if not (tmp_path / f"chunk-{int(c):06d}.json").exists()]
        return len(list(tmp_path.glob("chunk-*.json"))) >= 4 and bool(in_flight)

    while not mid_chunk() and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    finished = len(list(tmp_path.glob("chunk-*.json")))
    assert 4 <= finished < 16
    assert json.loads((tmp_path / "claims.json").read_text())  # the dead run's claims are still there
    again = run(tmp_path)
    assert again.metadata["n_evaluated_now"] == RES * RES - finished * BATCH
    np.testing.assert_array_equal(again.values, reference())


# -- concurrent writers ----------------------------------------------------------------------------------------
def _writer(store: str, seed: int, delay: float, out: str, backend: str) -> None:
    try:
        ls = run(store, seed=seed, delay=delay, backend=backend, workers=2)
        result = {"ok": True, "values": ls.values.tolist(), "n_evaluated_now": ls.metadata["n_evaluated_now"]}
    except ValueError as err:
        result = {"ok": False, "error": str(err)}
    Path(out).write_text(json.dumps(result))


def _start(tmp_path, name, seed, delay=0.1, backend="inprocess"):
    ctx = multiprocessing.get_context("fork")
    out = str(tmp_path / f"{name}.json")
    p = ctx.Process(target=_writer, args=(str(tmp_path / "store"), seed, delay, out, backend))
    p.start()
    return p


def _result(tmp_path, name, proc):
    proc.join(timeout=120)
    assert proc.exitcode == 0
    doc = json.loads((tmp_path / f"{name}.json").read_text())
    if doc["ok"]:
        doc["values"] = np.array(doc["values"], dtype=float)
    return doc


def _wait_for_chunks(tmp_path, k):
    deadline = time.monotonic() + 60
    while len(list((tmp_path / "store").glob("chunk-*.json"))) < k and time.monotonic() < deadline:
        time.sleep(0.01)


@pytest.mark.parametrize("backends", [("inprocess", "inprocess"), ("inprocess", "processes"),
                                      ("processes", "inprocess")])
def test_two_processes_on_the_same_landscape_share_the_work(tmp_path, backends):
    first = _start(tmp_path, "first", seed=0, backend=backends[0])
    _wait_for_chunks(tmp_path, 1)
    second = _start(tmp_path, "second", seed=0, backend=backends[1])
    a, b = _result(tmp_path, "first", first), _result(tmp_path, "second", second)
    np.testing.assert_array_equal(a["values"], reference())
    np.testing.assert_array_equal(b["values"], reference())
    assert a["n_evaluated_now"] + b["n_evaluated_now"] == RES * RES  # every chunk computed once
    assert a["n_evaluated_now"] > 0 and b["n_evaluated_now"] > 0


@pytest.mark.parametrize("seeds", [(0, 1), (1, 0)])
def test_a_second_process_with_another_landscape_is_refused(tmp_path, seeds):
    first = _start(tmp_path, "first", seed=seeds[0])
    _wait_for_chunks(tmp_path, 1)
    second = _start(tmp_path, "second", seed=seeds[1])
    b = _result(tmp_path, "second", second)
    a = _result(tmp_path, "first", first)
    assert not b["ok"] and "different landscape" in b["error"]
    np.testing.assert_array_equal(a["values"], reference(seeds[0]))
    again = run(tmp_path / "store", seed=seeds[0])
    assert again.metadata["n_evaluated_now"] == 0
    np.testing.assert_array_equal(again.values, reference(seeds[0]))


def test_two_landscapes_started_together_never_mix(tmp_path):
    procs = {"p0": _start(tmp_path, "p0", seed=0, delay=0.02), "p1": _start(tmp_path, "p1", seed=1, delay=0.02)}
    results = {name: _result(tmp_path, name, p) for name, p in procs.items()}
    winners = [name for name, r in results.items() if r["ok"]]
    assert len(winners) == 1  # one owns the store, the other is refused
    seed = int(winners[0][1])
    np.testing.assert_array_equal(results[winners[0]]["values"], reference(seed))
    again = run(tmp_path / "store", seed=seed)
    assert again.metadata["n_evaluated_now"] == 0
    np.testing.assert_array_equal(again.values, reference(seed))


def test_store_api_claims_and_records(tmp_path):
    fp = fingerprint([np.arange(3.0)], {"x": 1})
    assert fp != fingerprint([np.arange(3.0)], {"x": 2}) and fp != fingerprint([np.arange(1.0, 4.0)], {"x": 1})
    with ChunkStore.open(tmp_path, fp, chunk_sizes=[2, 1]) as store:
        assert store.claim(1) == "claimed"
        store.write(1, np.array([3.0]))
        with pytest.raises(ValueError, match=r"chunk 0 should have shape \(2,\)"):
            store.write(0, np.zeros(3))
        assert store.claim(0) == "claimed"
    assert json.loads((tmp_path / "claims.json").read_text()) == {}  # given back on exit
    record = json.loads((tmp_path / "chunk-000001.json").read_text())
    assert record["sha256"] == hashlib.sha256((tmp_path / "chunk-000001.npy").read_bytes()).hexdigest()
    assert record["shape"] == [1] and record["dtype"] == "<f8" and record["fingerprint"] == fp


def _hold_lock(folder: str, seconds: float, ready: str) -> None:
    from filelock import FileLock

    with FileLock(os.path.join(folder, ".lock")):
        Path(ready).touch()
        time.sleep(seconds)


def test_a_lock_held_too_long_gives_an_error_naming_the_store(tmp_path):
    store = fresh_store(tmp_path / "store")
    holder = multiprocessing.get_context("fork").Process(target=_hold_lock,
                                                         args=(str(store), 5.0, str(tmp_path / "ready")))
    holder.start()
    try:
        while not (tmp_path / "ready").exists():
            time.sleep(0.01)
        with pytest.raises(TimeoutError, match=f"could not lock the chunk store {store}"):
            with ChunkStore.open(store, "x" * 64, chunk_sizes=[1], lock_timeout=0.2):
                pass
    finally:
        holder.kill()
        holder.join()
    assert run(store).metadata["n_evaluated_now"] == 0  # the kernel released the dead holder's lock


def test_metadata_that_is_not_json_is_named(tmp_path):
    class Odd(SlowSphere):
        def metadata(self):
            return {**super().metadata(), "tags": {1, 2}}

    f = Odd()
    with pytest.raises(TypeError, match=r"`objective.metadata\(\)` should be plain JSON"):
        evaluate(f, random_plane(f.center, seed=0), resolution=3, chunk_dir=tmp_path)
    assert f.calls == 0
