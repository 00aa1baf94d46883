"""A parent's death ends the pool workers of the ``"processes"`` backend (and the watchdog does it alone too).

A subprocess parent starts a landscape whose every chunk sleeps for a minute, records its workers' pids and is
SIGKILLed; its workers must be gone within a few seconds, not a minute later. Whether a pid still runs is read from
``/proc`` here (a zombie, dead but not yet reaped by its new parent, counts as gone).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

PARENT = textwrap.dedent("""
    import os, sys, time, numpy as np
    from landscape_gym.grid.planes import random_plane
    from landscape_gym.grid.landscape import evaluate
    from landscape_gym.objectives.base import Objective

    class Sleepy(Objective):
        def __init__(self):
            super().__init__(dim=3, center=np.zeros(3), sense="min", name="sleepy")
        def _evaluate(self, X):
            open(os.path.join(sys.argv[1], str(os.getpid())), "w").close()
            time.sleep(60)
            return (X**2).sum(axis=1)

    f = Sleepy()
    evaluate(f, random_plane(f.center, seed=0), resolution=4, batch_size=2, backend="processes", workers=2)
""")

WATCHED_CHILD = textwrap.dedent("""
    import multiprocessing, os, sys, time
    from landscape_gym.grid.execution import _watch_parent

    def child():
        _watch_parent(os.getppid(), interval=0.1)  # the watchdog alone, no death signal
        open(os.path.join(sys.argv[1], str(os.getpid())), "w").close()
        time.sleep(60)

    if __name__ == "__main__":
        multiprocessing.get_context("fork").Process(target=child).start()
        time.sleep(60)
""")


def running(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def kill_parent_and_watch(script: str, folder: Path, n_children: int) -> list[int]:
    parent = subprocess.Popen([sys.executable, "-c", script, str(folder)])
    try:
        deadline = time.monotonic() + 60
        while len(list(folder.iterdir())) < n_children and time.monotonic() < deadline:
            time.sleep(0.05)
        children = [int(p.name) for p in folder.iterdir()]
        assert len(children) == n_children and all(map(running, children))
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
    deadline = time.monotonic() + 5
    while any(map(running, children)) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = [pid for pid in children if running(pid)]
    for pid in alive:  # leave no sleeper behind if the test fails
        os.kill(pid, signal.SIGKILL)
    return alive


def test_pool_workers_die_with_their_parent(tmp_path):
    assert kill_parent_and_watch(PARENT, tmp_path, n_children=2) == []


def test_the_watchdog_alone_ends_a_worker_whose_parent_died(tmp_path):
    assert kill_parent_and_watch(WATCHED_CHILD, tmp_path, n_children=1) == []


def test_the_death_signal_is_set_in_a_worker():
    script = ("from landscape_gym.grid.execution import _set_parent_death_signal; import ctypes, ctypes.util; "
              "assert _set_parent_death_signal(); libc = ctypes.CDLL(ctypes.util.find_library('c')); "
              "sig = ctypes.c_int(); libc.prctl(2, ctypes.byref(sig), 0, 0, 0); print(sig.value)")  # PR_GET_PDEATHSIG
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True)
    assert int(out.stdout) == int(signal.SIGKILL)
