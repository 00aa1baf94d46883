"""The landscape worker: slices evaluated, rendered and written in a background process, off the training thread.

Holds:

- :data:`MODES`, :data:`ON_FULL`: the choices of the SB3 callback's ``mode`` and ``on_full``.
- :class:`~landscape_gym.callbacks.slice_spec.SliceSpec` and :class:`~landscape_gym.callbacks.slice_spec.SliceJob`
  (re-exported): a run's slice settings and one snapshot to slice, the same in both processes.
- :class:`WorkerSetup`: what the worker gets once (its objective copy, the spec, the TensorBoard folder).
- :class:`SliceWorker`: the training process's handle on the worker: ``submit`` never blocks (a sender thread),
  ``results`` collects what is done (in FIFO order), death is detected (end of file on the socket).
- :data:`WORKER_PRIORITIES`, :func:`default_worker_priority`, :func:`lower_priority`: the worker's CPU priority
  (by default the lowest there is, so that training keeps its cores when every core is busy).
- :func:`serve`: the worker's main loop; :func:`record_history`, :func:`state_digest`: the run's scalar history
  file and the hash that detects an unchanged snapshot.

How the worker is started, and why not ``multiprocessing``: the worker is a fresh interpreter
(``subprocess.Popen`` of ``sys.executable``: fork + exec at once, so none of torch's threads or locks are
inherited; forking a process that runs torch can deadlock). ``multiprocessing``'s ``spawn`` does the same but
re-runs the parent's ``__main__`` module in the child, so a training script without an
``if __name__ == "__main__":`` guard would train a second model there. Instead, the objective copy is sent with
``cloudpickle`` (which Gymnasium and SB3 already depend on), which carries lambdas and functions of ``__main__``
by value, and the messages travel over a ``socket.socketpair`` wrapped in ``multiprocessing.connection
.Connection`` (length-prefixed pickles, the object ``multiprocessing.Pipe`` returns). The child gets the
parent's ``sys.path``, runs single-threaded (:func:`landscape_gym.common.threads.mark_worker`, so the MuJoCo engine
uses one physics thread), ignores SIGINT (a Ctrl-C of training reaches the whole process group; the worker ends
when its parent does), and exits when the socket closes or its parent dies.

CPU priority: the worker competes with training for the cores, and where no core is idle (``SubprocVecEnv`` with
one env per core) every second it takes is a second training waits. So the worker lowers its own priority before
it does anything else (:func:`lower_priority`, ``priority="idle"`` by default): on Linux it switches every thread
of the process to the ``SCHED_IDLE`` policy, which sched(7) describes as "intended for running jobs at extremely
low priority (lower even than a +19 nice value with the SCHED_OTHER or SCHED_BATCH policies)", and sets nice 19
as well (what it keeps should the policy ever be reset). A nice value alone is weaker: the CFS weight of nice 19 is
15 against 1024 for nice 0 (``sched_prio_to_weight`` in ``kernel/sched/core.c``), so a nice-19 worker still gets
about 1.4 % of a core it shares with a training process, and nice values count only between the processes of one
autogroup. Both settings are per thread on Linux (sched(7): ``nice(2)`` "set a new nice value for the calling
thread", ``sched_setscheduler(2)`` "of a specified thread"), hence every thread of ``/proc/self/task``; threads
started later inherit them from the thread that starts them. Elsewhere (macOS) the process gets nice 19. Nothing
else changes: the worker still takes every idle cycle, so with a spare core slices come as fast as before; with
none they wait for the gaps in training (PPO's updates leave the env processes' cores idle) and come later, but
in the order they were submitted (one worker, one FIFO queue). ``priority="normal"`` (or the environment variable
:data:`WORKER_PRIORITY_ENV`) keeps training's priority.

TensorBoard: the worker writes its own event file in the run folder. TensorBoard's default loader (the Rust
data server, ``--load_fast=auto``) reads every event file of a run at each reload (``RunLoader::reload_files``
in ``tensorboard/data/server/run.rs``), so the worker's tags appear beside SB3's while training runs. The legacy
Python loader (``--load_fast=false``, ``EventAccumulator``) reads a run's files one after the other and, once it
has moved to the newer file, no longer reads the older one (``DirectoryWatcher``): read after training it sees
both files in full. The worker's event files end in :data:`WORKER_EVENTS_SUFFIX`, so a resumed run knows which
events a killed worker wrote (:func:`landscape_gym.cli.resume.trim_event_files` drops those of the slices it takes
again).
"""

from __future__ import annotations

import hashlib
import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import traceback
import weakref
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.atomic_files import atomic_write_npz
from landscape_gym.common.validation import check_choice

from .slice_spec import SliceJob, SliceSpec

__all__ = ["MODES", "ON_FULL", "WORKER_EVENTS_SUFFIX", "WORKER_PRIORITIES", "WORKER_PRIORITY_ENV", "SliceJob",
           "SliceSpec", "SliceWorker", "WorkerSetup", "default_worker_priority", "lower_priority", "record_history",
           "serve", "state_digest"]

MODES: tuple[str, ...] = ("async", "sync")
"""``"async"``: slices in a background worker process; ``"sync"``: in the training thread (exact timing)."""
ON_FULL: tuple[str, ...] = ("wait", "skip")
"""What a due slice does when ``max_backlog`` slices already wait: training waits for room, or the slice is skipped."""

WORKER_EVENTS_SUFFIX = ".landscape-worker"
"""The end of the name of every event file a worker writes (``events.out.tfevents.<time>.<host>.<pid>.<n>`` + it)."""

WORKER_PRIORITIES: tuple[str, ...] = ("idle", "low", "normal")
"""The worker's CPU priority: ``"idle"`` (default): Linux's ``SCHED_IDLE`` policy and nice 19 (elsewhere nice 19),
it runs only where a core would otherwise be idle; ``"low"``: nice 19 alone; ``"normal"``: training's own."""

WORKER_PRIORITY_ENV = "LANDSCAPE_GYM_WORKER_PRIORITY"
"""The environment variable that chooses the priority of the workers a process starts (one of
:data:`WORKER_PRIORITIES`; unset: ``"idle"``)."""

_NICEST = 19  # the highest nice value, the lowest priority (setpriority(2): "in the range -20 to 19")

_BOOTSTRAP = ("import json, sys; sys.path[:] = json.loads(sys.argv[2]); "
              "from landscape_gym.callbacks.background import serve; "
              "serve(int(sys.argv[1]), int(sys.argv[3]), sys.argv[4])")


@dataclass
class WorkerSetup:
    """What the worker process gets once, when it starts."""

    objective: Any
    """A copy of the objective with ``apply_snapshot_state`` (``SB3PolicyObjective`` pickles as one)."""
    spec: SliceSpec
    log_dir: str
    """The TensorBoard run folder the worker writes its own event file into."""
    writer_options: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the worker's ``LandscapeTensorBoardWriter`` (``color_limits``, ``layout``)."""
    history_path: Path | None = None
    history: dict[str, list[float]] = field(default_factory=dict)
    """The scalars of the slices taken before this worker started (continued in ``history_path``)."""
    hparams: dict[str, Any] | None = None
    """Written to the HParams tab when the worker starts (the first worker of a run only)."""


def state_digest(state: Any) -> str:
    """A hash of a snapshot state (nested dicts, tuples and arrays): equal states, equal digests.

    Example:
        >>> a = {"center": np.arange(3.0), "obs_stats": None}
        >>> state_digest(a) == state_digest({"center": np.arange(3.0), "obs_stats": None})
        True
        >>> state_digest(a) == state_digest({"center": np.arange(3.0) + 1e-12, "obs_stats": None})
        False
    """
    h = hashlib.blake2b(digest_size=16)  # stdlib, and faster than sha256 on the few 100 kB of a snapshot

    def feed(x: Any) -> None:
        if x is None:
            h.update(b"<none>")
        elif isinstance(x, dict):
            for key in sorted(x):
                h.update(str(key).encode())
                feed(x[key])
        elif isinstance(x, list | tuple):
            h.update(b"<seq>")
            for item in x:
                feed(item)
        else:
            arr = np.ascontiguousarray(x)
            h.update(f"{arr.dtype}{arr.shape}".encode())
            h.update(arr.tobytes())

    feed(state)
    return h.hexdigest()


def record_history(history: dict[str, list[float]], step: int, scalars: dict[str, float],
                   path: Path | None = None) -> None:
    """Append one slice's scalars to ``history`` and, with ``path``, rewrite the ``landscapes.npz`` there."""
    history.setdefault("timesteps", []).append(float(step))
    for key, value in scalars.items():
        history.setdefault(key, []).append(float(value))
    if path is not None:
        atomic_write_npz(path, **{k: np.asarray(v) for k, v in history.items()})


# -- the worker's CPU priority -----------------------------------------------------------------------------------
def default_worker_priority() -> str:
    """The priority of a worker started without one: :data:`WORKER_PRIORITY_ENV` if set, else ``"idle"``."""
    value = os.environ.get(WORKER_PRIORITY_ENV)
    if value is None or value == "":
        return "idle"
    return check_choice(value, WORKER_PRIORITY_ENV, WORKER_PRIORITIES)


def _threads() -> list[int]:
    """The ids of this process's threads (Linux: ``/proc/self/task``), or ``[0]`` (the calling thread) elsewhere."""
    try:
        return [int(tid) for tid in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def lower_priority(priority: str = "idle") -> dict[str, int | None]:
    """Lower this process's CPU priority to ``priority`` (one of :data:`WORKER_PRIORITIES`), every thread of it.

    Returns what the calling thread has afterwards: ``{"policy": os.sched_getscheduler(0) or None, "nice": ...}``.
    Lowering a priority needs no privilege; where the platform refuses (a seccomp filter, no such call) the
    worker warns and runs on at the priority it has. ``"normal"`` changes nothing. Raising it back is not
    possible without privilege: call it only in a process of its own (the worker does, first thing).
    """
    priority = check_choice(priority, "priority", WORKER_PRIORITIES)
    if priority != "normal":
        idle = priority == "idle" and hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_IDLE")
        failed: list[str] = []
        for tid in _threads():
            try:
                os.setpriority(os.PRIO_PROCESS, tid, _NICEST)
            except (OSError, AttributeError) as err:
                failed.append(f"nice {_NICEST} ({type(err).__name__}: {err})")
            if idle:
                try:
                    os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
                except OSError as err:
                    failed.append(f"SCHED_IDLE ({type(err).__name__}: {err})")
        if failed:
            import warnings

            warnings.warn(f"the landscape worker could not lower its CPU priority to {priority!r}: "
                          f"{'; '.join(sorted(set(failed)))}", RuntimeWarning, stacklevel=2)
    policy = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else None
    nice = os.getpriority(os.PRIO_PROCESS, 0) if hasattr(os, "getpriority") else None
    return {"policy": policy, "nice": nice}


# -- the training process's side ---------------------------------------------------------------------------------
def _send_loop(conn: Connection, outbox: queue.Queue) -> None:
    while True:
        msg = outbox.get()
        if msg is None:
            return
        try:
            conn.send(msg)
        except (OSError, ValueError):  # the worker is gone (or the socket closed): results() reports it
            return


def _stop(process: subprocess.Popen, conn: Connection, outbox: queue.Queue) -> None:
    """Close the socket (the worker exits at its end of file) and reap the process, killing it if it lingers."""
    outbox.put(None)  # ends the sender thread
    try:
        conn.close()
    except OSError:
        pass
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


class SliceWorker:
    """The handle on one worker process: started with a pickled :class:`WorkerSetup`.

    ``priority`` is the worker's CPU priority, one of :data:`WORKER_PRIORITIES` (default
    :func:`default_worker_priority`: ``"idle"`` unless :data:`WORKER_PRIORITY_ENV` says otherwise); the worker
    sets it on all its threads before it sets up. ``pending`` holds the steps submitted and not yet answered,
    oldest first. ``dead`` turns True when the socket closes (the process exited or was killed); ``returncode``
    then says how.
    """

    def __init__(self, setup: bytes, priority: str | None = None) -> None:
        self.priority = default_worker_priority() if priority is None else check_choice(
            priority, "priority", WORKER_PRIORITIES)
        ours, theirs = socket.socketpair()
        self.process = subprocess.Popen(
            [sys.executable, "-c", _BOOTSTRAP, str(theirs.fileno()), json.dumps(sys.path), str(os.getpid()),
             self.priority],
            pass_fds=(theirs.fileno(),),
        )
        theirs.close()
        self.conn = Connection(ours.detach())
        self.pending: deque[int] = deque()
        self.dead = False
        self._outbox: queue.Queue = queue.Queue()
        # Sends go through a thread: a large message (the setup, before the worker reads) never blocks training.
        # It holds the socket and the queue, not this object, so a dropped handle still ends the worker.
        threading.Thread(target=_send_loop, args=(self.conn, self._outbox), name="landscape-worker-sender",
                         daemon=True).start()
        self._finalizer = weakref.finalize(self, _stop, self.process, self.conn, self._outbox)
        self._outbox.put(("setup", setup))

    @property
    def pid(self) -> int:
        return int(self.process.pid)

    @property
    def returncode(self) -> int | None:
        return self.process.poll()

    def submit(self, job: SliceJob) -> None:
        """Queue ``job`` (returns at once)."""
        self.pending.append(int(job.step))
        self._outbox.put(("slice", job))

    def results(self, timeout: float | None = 0.0) -> list[tuple[Any, ...]]:
        """The messages that arrived (waiting up to ``timeout`` seconds for the first; None: until one comes).

        ``("done", step, scalars, seconds, folder, color_scale)`` and ``("error", step, traceback)`` answer the
        oldest pending step; ``("fatal", traceback)`` means the worker could not start (it exits).
        """
        out: list[tuple[Any, ...]] = []
        if self.dead:
            return out
        try:
            if self.conn.poll(timeout):
                out.append(self.conn.recv())
                while self.conn.poll(0):
                    out.append(self.conn.recv())
        except (EOFError, OSError):
            self.dead = True
        for msg in out:
            if msg[0] in ("done", "error") and self.pending:
                self.pending.popleft()
            elif msg[0] == "fatal":
                self.dead = True
        if self.dead:
            self._finalizer()
        return out

    def close(self, timeout: float = 10.0) -> list[tuple[Any, ...]]:
        """Ask the worker to finish (after the jobs already queued) and exit; the messages that still came."""
        out: list[tuple[Any, ...]] = []
        if not self.dead:
            self._outbox.put(("close",))
            deadline = time.perf_counter() + timeout
            while not self.dead and time.perf_counter() < deadline:
                got = self.results(max(0.0, deadline - time.perf_counter()))
                out.extend(got)
                if any(m[0] == "closed" for m in got):
                    break
        self._finalizer()
        self.dead = True
        return out

    def kill(self) -> None:
        """End the worker now (its queued slices are lost)."""
        if self.process.poll() is None:
            self.process.kill()
        self._finalizer()
        self.dead = True


# -- the worker's side -------------------------------------------------------------------------------------------
def _watch_parent(parent: int) -> None:
    """Exit when the parent process is gone (its pid no longer our parent: we were re-parented).

    The end of file on the socket says the same, but only once the slice being evaluated is done.
    """
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(3)

    threading.Thread(target=watch, name="landscape-worker-parent-watch", daemon=True).start()


def _read_into(conn: Connection, inbox: queue.Queue) -> None:
    """Receive messages as they come (so the parent's sends never wait for a slice to end); None at the end."""
    try:
        while True:
            inbox.put(conn.recv())
    except (EOFError, OSError):
        inbox.put(None)


def _send(conn: Connection, msg: tuple[Any, ...]) -> bool:
    try:
        conn.send(msg)
        return True
    except OSError:  # the parent is gone
        return False


def serve(fd: int, parent: int | None = None, priority: str = "idle") -> None:
    """The worker's main loop on the socket ``fd``: set up, then slice each job in order until told to close.

    ``parent`` is the training process's pid (default: this process's parent now); the worker ends with it.
    ``priority``: its CPU priority (:func:`lower_priority`), set first, so every thread started later has it.
    """
    lower_priority(priority)
    from landscape_gym.common.third_party import quiet_third_party_noise
    from landscape_gym.common.threads import mark_worker

    mark_worker()  # one thread (before torch is imported), and the MuJoCo engine's default of one physics thread
    quiet_third_party_noise()  # the filter of the commands' entry points, in this process too
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent(os.getppid() if parent is None else parent)
    conn = Connection(fd)
    inbox: queue.Queue = queue.Queue()
    threading.Thread(target=_read_into, args=(conn, inbox), name="landscape-worker-reader", daemon=True).start()
    first = inbox.get()
    if first is None:
        return
    try:
        import cloudpickle
        from torch.utils.tensorboard import SummaryWriter

        from .tensorboard import LandscapeTensorBoardWriter

        setup: WorkerSetup = cloudpickle.loads(first[1])
        events = SummaryWriter(log_dir=setup.log_dir, filename_suffix=WORKER_EVENTS_SUFFIX)
        writer = LandscapeTensorBoardWriter(writer=events, **setup.writer_options)
        if setup.hparams:
            writer.log_hparams(setup.hparams)
    except Exception:
        _send(conn, ("fatal", traceback.format_exc()))
        return
    objective, history = setup.objective, setup.history
    while True:
        msg = inbox.get()
        if msg is None or msg[0] == "close":
            break
        job: SliceJob = msg[1]
        try:
            objective.apply_snapshot_state(job.state)
            result = setup.spec.take(objective, job, writer)
            record_history(history, job.step, result.scalars, setup.history_path)
            answer: tuple[Any, ...] = ("done", job.step, result.scalars, result.seconds, str(job.folder),
                                       writer.color_scale)
        except Exception:
            objective.close()  # env copies in an unknown state: the next slice builds new ones
            answer = ("error", job.step, traceback.format_exc())
        if not _send(conn, answer):
            break
    writer.close()
    events.close()
    objective.close()
    _send(conn, ("closed",))
