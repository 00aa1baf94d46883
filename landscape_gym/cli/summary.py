"""The table at the end of a ``landscape-gym -m`` sweep: one row per job, as ``summary.csv`` and printed.

Holds:

- :data:`COLUMNS`: the columns of the table (what each job's ``summary.json`` says, plus its folder and status).
- :func:`sweep_rows`: the rows of a sweep folder, read from the jobs' ``summary.json`` (a job without one is a row
  with status ``"failed"`` or ``"unfinished"``).
- :func:`write_summary`: ``summary.csv`` in the sweep folder, and the table as text.
- :class:`SweepSummary`: the Hydra callback (``hydra.callbacks.sweep_summary`` in ``conf/config.yaml``) whose
  ``on_multirun_end`` does both once every job has returned.

Hydra calls ``on_multirun_end`` with the sweep's config only (``hydra/experimental/callback.py``: no job returns),
in the launching process, after every job of any launcher has returned; the rows therefore come from the files the
jobs wrote, which also covers jobs that ran in other processes or on other machines (joblib, Slurm, Ray: the sweep
folder is on a shared file system).

Example:
    >>> import json, tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as d:
    ...     job = Path(d, "ppo_hopper_h5.0_s0_0")
    ...     job.mkdir()
    ...     _ = (job / "summary.json").write_text(json.dumps({"algo": "ppo", "env_id": "Hopper-v5", "seed": 0,
    ...                                                      "best_return": 12.5, "seconds": 3.0}))
    ...     text = write_summary(Path(d))
    ...     (Path(d) / "summary.csv").read_text().splitlines()[1][:40]
    'ppo_hopper_h5.0_s0_0,done,ppo,Hopper-v5,'
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

__all__ = ["COLUMNS", "SweepSummary", "sweep_rows", "write_summary"]

COLUMNS: tuple[str, ...] = ("job", "status", "algo", "env_id", "horizon_s", "horizon_steps", "seed",
                            "simulated_steps", "best_return", "final_center_return", "landscape_slices", "seconds")
"""Columns of ``summary.csv``: the job's folder, its status, then entries of its ``summary.json``."""


def _job_status(job: Path) -> str:
    if (job / "summary.json").exists():
        return "done"
    return "unfinished" if (job / "checkpoints").exists() else "failed"


def sweep_rows(sweep_dir: Path) -> list[dict[str, Any]]:
    """One row per job folder of ``sweep_dir`` (a folder with a ``.hydra/`` or a ``summary.json``), sorted by name."""
    rows = []
    for job in sorted(p for p in Path(sweep_dir).iterdir() if p.is_dir()):
        if not ((job / ".hydra").is_dir() or (job / "summary.json").exists()):
            continue
        row: dict[str, Any] = {"job": job.name, "status": _job_status(job)}
        if row["status"] == "done":
            try:
                summary = json.loads((job / "summary.json").read_text())
            except (OSError, json.JSONDecodeError):
                summary, row["status"] = {}, "unreadable"
            row.update({k: summary.get(k) for k in COLUMNS[2:]})
        rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.5g}"
    return str(value)


def write_summary(sweep_dir: Path) -> str:
    """Write ``<sweep_dir>/summary.csv`` (every column of :data:`COLUMNS`) and return the table as text."""
    rows = sweep_rows(sweep_dir)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row.get(k)) for k in COLUMNS})
    (Path(sweep_dir) / "summary.csv").write_text(buf.getvalue())
    shown = ("job", "status", "algo", "seed", "simulated_steps", "best_return", "landscape_slices", "seconds")
    cells = [list(shown)] + [[_cell(r.get(k)) for k in shown] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(shown))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)).rstrip() for line in cells]
    return "\n".join(lines)


try:  # Hydra is a dependency of the app; the base class only gives the callback's hooks their defaults
    from hydra.experimental.callback import Callback as _HydraCallback
except ImportError:  # pragma: no cover
    _HydraCallback = object  # type: ignore[assignment, misc]


class SweepSummary(_HydraCallback):  # type: ignore[misc, valid-type]
    """Hydra callback: at the end of a multirun, ``summary.csv`` in the sweep folder and the table printed."""

    def __init__(self) -> None:
        self.sweep_dir: Path | None = None

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from landscape_gym.cli.console import composed

        composed()  # the sweep's config is composed: stderr goes through from here on
        # Resolved here, before any job starts: `${now:...}` in the sweep dir is cached by OmegaConf on first use.
        self.sweep_dir = Path(str(config.hydra.sweep.dir))

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = self.sweep_dir or Path(str(config.hydra.sweep.dir))
        if not sweep_dir.is_dir():
            return
        table = write_summary(sweep_dir)
        text = (f"\nlandscape-gym: sweep of {table.count(chr(10))} jobs, {sweep_dir / 'summary.csv'}\n{table}\n"
                f"view them all: tensorboard --logdir {sweep_dir}")
        print(text, flush=True)  # the launching process: Hydra's own logging, not a job's app.log
