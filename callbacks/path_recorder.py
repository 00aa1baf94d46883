"""The optimizer's path during SB3 training: the actor's parameters every few steps, analyzed when training ends.

Holds :class:`PathRecorder`: the :class:`~landscape_gym.callbacks.LandscapeCallback` adds the actor's parameter
vector where each ``learn()`` starts and ends, at every ``every`` timesteps and at every slice; at its ``close()``
(the end of ``learn()`` by default) it hands the path to
:func:`landscape_gym.runs.path_slice.analyze_path` (the slices of the path's PCA plane and of the run's random plane
with the path drawn on them, the line from the first to the final snapshot; files under the snapshots' folder,
images in TensorBoard). The snapshots stay in memory: ``8·d`` bytes each for ``d`` parameters.
:func:`report_skipped` logs the planes a path could not be drawn on (the CMA-ES hook uses it too).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.triggers import EveryN
from landscape_gym.common.validation import check_int
from landscape_gym.runs.path_slice import PathReport, analyze_path

from .faults import SliceFaults

__all__ = ["PathRecorder", "report_skipped"]


def report_skipped(report: PathReport | None, faults: SliceFaults, step: int) -> None:
    """Each plane (or the line) :func:`~landscape_gym.runs.path_slice.analyze_path` could not draw, as a skipped slice
    (reason ``"path"``: warned once, ``landscape/skipped`` in TensorBoard), with its reason."""
    for kind, why in ({} if report is None else report.skipped).items():
        faults.skip(step, "path", f"{kind}: {why}")


class PathRecorder:
    """The snapshots (parameter vectors) of one run and their timesteps, in order; one per step at most."""

    def __init__(self, every: int) -> None:
        self.every = check_int(every, "path_every", low=1)
        self.trigger = EveryN(self.every)
        """When a snapshot is due (a multiple of ``every`` reached or crossed)."""
        self.snapshots: list[np.ndarray] = []
        self.steps: list[int] = []
        self.report: PathReport | None = None
        """What the last :meth:`analyze` made (None before it ran, or when it failed)."""

    def __len__(self) -> int:
        return len(self.steps)

    def add(self, step: int, center: np.ndarray) -> None:
        """Record the parameters at ``step`` (a second snapshot at the same step replaces the first)."""
        center = np.array(center, dtype=np.float64)
        if self.steps and self.steps[-1] == int(step):
            self.snapshots[-1] = center
        else:
            self.snapshots.append(center)
            self.steps.append(int(step))

    def state_dict(self) -> dict[str, Any]:
        return {"path_snapshots": [s.copy() for s in self.snapshots], "path_steps": list(self.steps)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.snapshots = [np.asarray(s, dtype=np.float64) for s in state.get("path_snapshots", [])]
        self.steps = [int(s) for s in state.get("path_steps", [])]

    def analyze(self, objective: Any, out_dir: Path, faults: SliceFaults, *, step_label: str = "training step",
                **options: Any) -> PathReport | None:
        """:func:`~landscape_gym.runs.path_slice.analyze_path` of the path so far (at least 2 snapshots), at the last
        snapshot's step; ``step_label`` says what the steps count, ``options`` go to it. An error is counted and
        logged by ``faults`` (raised again with ``on_error="raise"``), never raised into training otherwise."""
        if len(self.steps) < 2:
            return None
        try:
            if objective is None:
                raise RuntimeError("the path has no objective to slice: no snapshot was taken")
            self.report = analyze_path(objective, np.stack(self.snapshots), np.asarray(self.steps, dtype=np.float64),
                                       out_dir, step=self.steps[-1], step_label=step_label, **options)
        except Exception as err:  # logged like a failed slice; training is over anyway
            self.report = None
            faults.error(self.steps[-1], err)
        report_skipped(self.report, faults, self.steps[-1])
        return self.report
