"""Where a run's slices are taken: queued for the background worker process, or taken in the training thread.

Holds:

- :class:`SliceRunner`: the slices of one run, in either mode of the SB3 callback. ``mode="async"``: jobs go to a
  :class:`~landscape_gym.callbacks.background.SliceWorker` (started on the first job, restarted if it dies,
  until :data:`MAX_WORKER_DEATHS` have died), results come back in FIFO order, a full queue waits or skips
  (``max_backlog``, ``on_full``), and :meth:`~SliceRunner.drain` waits for the queue at the end. ``mode="sync"``:
  :meth:`~SliceRunner.take` slices at once. Either way the results land in ``snapshots`` and ``history``, and
  skipped, late and failed slices in the run's :class:`~landscape_gym.callbacks.faults.SliceFaults`.

When the objective cannot be sent to a worker (cloudpickle refuses it, or the worker cannot rebuild it), the
runner says so once and takes the remaining slices in the training thread.

A checkpoint never waits for the worker: :meth:`~SliceRunner.state_dict` holds the jobs still in flight (queued
or being sliced, :attr:`~SliceRunner.in_flight`), and a runner given that state queues them again, first and in
their order, at :meth:`~SliceRunner.requeue` (the next ``learn()``'s start), so a resumed run takes the same
slices, in the same order, as an uninterrupted one.
"""

from __future__ import annotations

import time
import warnings
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

from landscape_gym.common.validation import check_choice, check_int
from landscape_gym.plotting.color_scale import RunColorLimits

from .background import MODES, ON_FULL, SliceJob, SliceSpec, SliceWorker, WorkerSetup, record_history
from .faults import LandscapeWarning, SliceFaults

__all__ = ["MAX_WORKER_DEATHS", "SliceRunner"]

MAX_WORKER_DEATHS = 3
"""Workers that may die in a run before no new one is started: one that keeps dying (a crashing env) is not
restarted forever. (Workers closed at the end of a ``learn()`` do not count.)"""


class SliceRunner:
    """The slices of one run: queued for a worker process (``"async"``) or taken here (``"sync"``).

    Args:
        faults: the run's account of skipped, late and failed slices.
        mode: one of :data:`~landscape_gym.callbacks.background.MODES`.
        max_backlog: ``"async"``: snapshots that may wait behind the one being sliced.
        on_full: ``"async"``, with ``max_backlog`` waiting: ``"wait"`` for room or ``"skip"`` the slice.
        color_scale: the run's colour limits (a :class:`~landscape_gym.plotting.color_scale.RunColorLimits`,
            handed to each worker; the limits of every result are taken back into this one object, in place, so
            each writer that holds it draws on the run's current limits).
        verbose: 1 prints a line per slice.

    :meth:`bind` gives it the current ``learn()``'s objective, slice settings and folders before any slice.
    """

    def __init__(self, faults: SliceFaults, *, mode: str = "async", max_backlog: int = 4, on_full: str = "wait",
                 color_scale: Any = None, verbose: int = 0) -> None:
        self.faults = faults
        self.mode = check_choice(mode, "mode", MODES)
        self.max_backlog = check_int(max_backlog, "max_backlog", low=0)
        self.on_full = check_choice(on_full, "on_full", ON_FULL)
        self.color_scale = color_scale
        self.verbose = int(verbose)
        self.snapshots: list[Path] = []
        """Snapshot folders with a landscape, in step order."""
        self.history: dict[str, list[float]] = {}
        """Timesteps and scalars of every slice taken."""
        self.slice_seconds = 0.0
        """Evaluation seconds of the slices taken, wherever they ran."""
        self.wait_seconds = 0.0
        """Seconds the training thread waited for room in a full queue."""
        self.worker: SliceWorker | None = None
        self.worker_starts = 0
        """Workers started so far (one per ``learn()`` with slices, and one more after each death)."""
        self.start_seconds = 0.0
        """Training-thread seconds spent starting workers (a one-off per start, not a cost of each slice)."""
        self.worker_deaths = 0
        """Workers that died (killed, crashed) before they were closed."""
        self.hparams_logged = False
        self._hparams_unconfirmed = False  # a worker was given the HParams entry and has not answered yet
        self.in_flight: deque[SliceJob] = deque()
        """The jobs given to the worker and not answered yet, oldest first (what a checkpoint keeps to redo)."""
        self.to_requeue: list[SliceJob] = []
        """Jobs in flight when the run was checkpointed (:meth:`load_state_dict`), queued again by :meth:`requeue`."""
        self._objective: Any = None
        self._spec: SliceSpec | None = None
        self._run_dir: Path | None = None
        self._save_dir: Path | None = None
        self._writer: Callable[[], Any] = lambda: None
        self._hparams: Callable[[], dict[str, Any]] = dict

    def state_dict(self) -> dict[str, Any]:
        """The slices so far as picklable data: snapshot folders, history, colour limits, whether HParams is written,
        and the jobs still in flight (``in_flight``: each job's step, snapshot state, folder, title and metadata;
        those of an earlier checkpoint not queued again yet come first)."""
        scale = self.color_scale
        return {"snapshots": [str(p) for p in self.snapshots],
                "history": {k: [float(x) for x in v] for k, v in self.history.items()},
                "color_scale": None if scale is None else {"mode": scale.mode, "limits": scale.limits},
                # not yet when the worker that writes it has not answered (a kill now could leave it unwritten)
                "hparams_logged": bool(self.hparams_logged and not self._hparams_unconfirmed),
                "in_flight": [_job_data(job) for job in (*self.to_requeue, *self.in_flight)]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Go on from :meth:`state_dict` (before the first slice of a resumed run): its jobs in flight are queued
        again by :meth:`requeue`."""
        self.snapshots = [Path(p) for p in state["snapshots"]]
        self.history = {str(k): [float(x) for x in v] for k, v in state["history"].items()}
        self.hparams_logged = bool(state["hparams_logged"])
        self.adopt_color_scale(state["color_scale"])
        self.to_requeue = [_job_from_data(d) for d in state.get("in_flight", [])]

    def requeue(self) -> list[int]:
        """Queue the jobs a checkpoint held in flight (after :meth:`bind`, before any new slice); their steps."""
        jobs, self.to_requeue = self.to_requeue, []
        for job in jobs:
            self.take(job)
        return [job.step for job in jobs]

    def adopt_color_scale(self, scale: RunColorLimits | dict[str, Any] | None) -> None:
        """Take the mode and limits of ``scale`` (a RunColorLimits or its plain data) into the run's own."""
        if scale is None:
            return
        if isinstance(scale, RunColorLimits):
            mode, limits = scale.mode, scale.limits
        else:
            mode, limits = scale["mode"], scale["limits"]
        if self.color_scale is None:
            self.color_scale = RunColorLimits()
        self.color_scale.mode = mode
        self.color_scale.limits = None if limits is None else (float(limits[0]), float(limits[1]))

    @property
    def pending(self) -> int:
        """Slices queued in the worker and not answered yet."""
        return 0 if self.worker is None else len(self.worker.pending)

    def _answered(self, step: int) -> None:
        """The worker answered the job at ``step`` (the oldest in flight)."""
        if self.in_flight and self.in_flight[0].step == step:
            self.in_flight.popleft()
        else:  # not the oldest: drop it wherever it is
            self.in_flight = deque(job for job in self.in_flight if job.step != step)

    def bind(self, objective: Any, spec: SliceSpec, *, run_dir: Path, save_dir: Path, writer: Callable[[], Any],
             hparams: Callable[[], dict[str, Any]]) -> None:
        """The objective (the training process's), slice settings, folders and writer of the current ``learn()``."""
        self._objective, self._spec = objective, spec
        self._run_dir, self._save_dir = Path(run_dir), Path(save_dir)
        self._writer, self._hparams = writer, hparams

    def log_hparams(self) -> None:
        """``"sync"``: write the HParams entry now (``"async"``: the first worker writes it)."""
        if self.mode == "sync" and not self.hparams_logged:
            self._writer().log_hparams(self._hparams())
            self.hparams_logged = True

    # -- taking a slice ----------------------------------------------------------------------------------------
    def make_room(self, step: int, timeout: float | None = None, *, wait: bool = False) -> bool:
        """Whether the slice at ``step`` may be queued: there is room, or training waited for it.

        A wait lasts at most ``timeout`` seconds (None: until there is room); then the slice is skipped.
        ``wait=True`` waits for room whatever ``on_full`` says (the end slice: the end of ``learn()`` waits for
        the queue anyway).
        """
        if self.mode != "async" or self.pending <= self.max_backlog:
            return True
        if self.on_full == "skip" and not wait:
            self.faults.skip(step, "full queue", f"{self.pending} slices in the worker")
            return False
        t0 = time.perf_counter()
        while self.pending > self.max_backlog:
            left = None if timeout is None else timeout - (time.perf_counter() - t0)
            if left is not None and left <= 0:
                self.wait_seconds += time.perf_counter() - t0
                self.faults.skip(step, "full queue", f"waited finish_timeout={timeout} s for room")
                return False
            self.collect(1.0 if left is None else min(1.0, left))
        waited = time.perf_counter() - t0
        self.wait_seconds += waited
        self.faults.late(step, waited)
        return True

    def take(self, job: SliceJob) -> None:
        """Queue ``job`` for the worker (``"async"``), or slice it now (``"sync"``, or no worker to be had)."""
        worker = self._ensure_worker() if self.mode == "async" else None
        if worker is not None:
            self.in_flight.append(job)
            worker.submit(job)
        else:
            self._take_here(job)

    def _take_here(self, job: SliceJob) -> None:
        assert self._spec is not None and self._save_dir is not None
        try:
            result = self._spec.take(self._objective, job, self._writer())
        except Exception as err:
            self._objective.close()  # env copies in an unknown state: the next slice builds new ones
            self.faults.error(job.step, err)
            return
        record_history(self.history, job.step, result.scalars, self._save_dir / "landscapes.npz")
        self._done(job.step, job.folder, result.scalars, result.seconds)

    def _done(self, step: int, folder: Path, scalars: dict[str, float], seconds: float) -> None:
        self.snapshots.append(Path(folder))
        self.slice_seconds += float(seconds)
        if self.verbose:
            print(f"{self.faults.owner}: step {step}: center {scalars['center_value']:.4g}, best "
                  f"{scalars['best_value']:.4g}, kappa_2d {scalars['kappa_2d']:.3g}, {seconds:.1f} s")

    # -- the worker ----------------------------------------------------------------------------------------------
    def _ensure_worker(self) -> SliceWorker | None:
        """The running worker, started if needed; None when the slices must run here instead."""
        if self.worker is not None and not self.worker.dead and self.worker.returncode is None:
            return self.worker
        if self.worker is not None:  # it exited: collect() reports it and any slice it took along
            code, idle = self.worker.returncode, not self.worker.pending
            self.collect(0.0)
            if self.worker is not None:  # its end of file was not seen yet
                self.worker.kill()
                self.worker = None
                self.in_flight.clear()
                self.worker_deaths += 1
            if idle:
                warnings.warn(f"{self.faults.owner}: the landscape worker exited (exit code {code}) while idle; a new "
                              "one takes the next slice", LandscapeWarning, stacklevel=4)
        if self.worker_deaths >= MAX_WORKER_DEATHS:
            raise RuntimeError(f"the landscape worker died {self.worker_deaths} times; it is not started again, "
                               "so no more slices are taken in this run")
        assert self._spec is not None and self._run_dir is not None and self._save_dir is not None
        import cloudpickle

        t0 = time.perf_counter()
        setup = WorkerSetup(
            objective=self._objective, spec=self._spec, log_dir=str(self._run_dir),
            writer_options={"color_limits": self.color_scale, "layout": self.worker_starts == 0},
            history_path=self._save_dir / "landscapes.npz", history={k: list(v) for k, v in self.history.items()},
            hparams=None if self.hparams_logged else self._hparams(),
        )
        try:
            payload = cloudpickle.dumps(setup)
        except Exception as err:  # e.g. an env factory holding a lock
            self._fall_back(f"the objective cannot be sent to a worker process ({type(err).__name__}: {err})")
            return None
        try:
            self.worker = SliceWorker(payload)
        except (OSError, ValueError) as err:  # no process to be had (a limit, a platform without pass_fds)
            self._fall_back(f"the worker process could not be started ({type(err).__name__}: {err})")
            return None
        self.worker_starts += 1
        self.start_seconds += time.perf_counter() - t0
        self._hparams_unconfirmed = setup.hparams is not None
        self.hparams_logged = True
        return self.worker

    def _fall_back(self, why: str) -> None:
        warnings.warn(f"{self.faults.owner}: {why}; slices run in the training thread from now on (mode='sync')",
                      LandscapeWarning, stacklevel=4)
        self.mode = "sync"
        self.log_hparams()

    def collect(self, timeout: float | None = 0.0) -> None:
        """Handle what the worker sent (waiting up to ``timeout`` for it); report a worker that died."""
        worker = self.worker
        if worker is None:
            return
        for msg in worker.results(timeout):
            if msg[0] in ("done", "error"):  # the worker wrote its HParams entry before its first slice
                self._hparams_unconfirmed = False
            if msg[0] == "done":
                _, step, scalars, seconds, folder, color_scale = msg
                self._answered(step)
                record_history(self.history, step, scalars)  # the worker writes landscapes.npz
                self.adopt_color_scale(color_scale)  # in place: the training process's writer holds it too
                self._done(step, Path(folder), scalars, seconds)
            elif msg[0] == "error":
                self._answered(msg[1])
                self.faults.error(msg[1], msg[2])
            elif msg[0] == "fatal":
                if self._hparams_unconfirmed:  # the worker never got to write it: the training thread does
                    self.hparams_logged = self._hparams_unconfirmed = False
                self._lose(worker, f"the landscape worker could not start:\n{msg[1]}")
                self._fall_back("the landscape worker could not start (the error is logged)")
                return
        if worker.dead:
            self.worker_deaths += 1
            self._lose(worker, f"the landscape worker died (exit code {worker.returncode}) before this slice was "
                               "done")

    def _lose(self, worker: SliceWorker, why: str) -> None:
        lost = list(worker.pending)
        worker.pending.clear()
        self.in_flight.clear()
        self.worker = None
        for step in lost:
            self.faults.error(step, why)

    def drain(self, timeout: float | None = None) -> None:
        """Wait for the worker's queue (a progress bar on a terminal), then close it; late slices are skipped."""
        from tqdm.auto import tqdm

        worker = self.worker
        if worker is None:
            return
        deadline = None if timeout is None else time.perf_counter() + timeout
        if worker.pending and self.verbose:
            print(f"{self.faults.owner}: waiting for the landscape worker to finish {len(worker.pending)} slice(s)")
        try:
            with tqdm(total=len(worker.pending), desc="landscape slices", unit="slice", disable=None,
                      leave=False) as bar:
                while self.worker is worker and worker.pending:
                    left = None if deadline is None else deadline - time.perf_counter()
                    if left is not None and left <= 0:
                        break
                    before = len(worker.pending)
                    self.collect(1.0 if left is None else min(1.0, left))
                    bar.update(before - len(worker.pending))
        except BaseException:
            worker.kill()
            self.worker = None
            self.in_flight.clear()
            raise
        if self.worker is not worker:  # it died (reported by collect)
            return
        self.worker = None
        if worker.pending:
            lost = list(worker.pending)
            self.in_flight.clear()
            worker.kill()
            for step in lost:
                self.faults.skip(step, "timeout", f"finish_timeout={timeout}")
            return
        worker.close()  # the queue is empty: the worker closes its writer and exits


def _job_data(job: SliceJob) -> dict[str, Any]:
    """A job as picklable plain data (its snapshot state holds numpy arrays)."""
    return {"step": int(job.step), "state": job.state, "folder": str(job.folder), "title": str(job.title),
            "metadata": dict(job.metadata)}


def _job_from_data(data: dict[str, Any]) -> SliceJob:
    return SliceJob(step=int(data["step"]), state=data["state"], folder=Path(data["folder"]),
                    title=str(data.get("title", "")), metadata=dict(data.get("metadata", {})))
