"""A whole run read back as plain data: its slices, its scalars over training, its curves and its config.

Holds:

- :func:`load_run`: one run folder -> :class:`RunData`. It reads

  * a ``landscape-gym`` run (``landscapes/``, ``tb/``, ``curve.npz``, ``summary.json``, ``final_landscape.*``,
    ``.hydra/config.yaml``; docs/cli.md),
  * a drop-in :class:`~landscape_gym.callbacks.LandscapeCallback` run (the TensorBoard run folder, with its
    ``landscapes/step-<N>/`` snapshots, each with ``landscape.npz``/``.json`` and ``snapshot.json``), or the
    ``landscapes/`` folder itself,
  * a CMA-ES run (the :class:`~landscape_gym.callbacks.CMAESLandscapeHook`'s snapshot folders
    ``landscapes/generation-<n>/``, each with ``landscape.npz``/``.json`` and ``snapshot.json``, or, as earlier
    versions wrote them, ``landscapes/generation-<n>.npz``/``.json``).

- :func:`find_runs`: the run folders under a folder (a multirun sweep, or a TensorBoard folder with several
  drop-in runs), each one :func:`load_run` reads.
- :class:`RunData`, :class:`Snapshot`, :class:`Series`: frozen dataclasses of arrays, lists and dicts.

Scalars come from the TensorBoard event files (TensorBoard's ``EventAccumulator``, imported when a run has event
files: the one reader of the format, kept by TensorBoard itself) and from the callback's ``landscapes.npz``
history; curves from ``curve.npz``. Nothing here imports torch or Stable-Baselines3.

Example:
    >>> import tempfile
    >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
    >>> from landscape_gym.grid.planes import random_plane
    >>> from landscape_gym.grid.landscape import evaluate
    >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     for g in (1, 5):
    ...         _ = evaluate(f, random_plane(f.center, seed=0), resolution=3,
    ...                      metadata={"generation": g}).save(f"{d}/landscapes/generation-{g:06d}")
    ...     run = load_run(d)
    >>> run.kind, run.steps.tolist(), run.slices[1].values.shape
    ('cmaes', [1, 5], (3, 3))
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_int, check_path
from landscape_gym.grid.landscape import Landscape, load_landscape

__all__ = ["RUN_KINDS", "RunData", "Series", "Snapshot", "find_runs", "load_run"]

RUN_KINDS: tuple[str, ...] = ("sb3", "cmaes")
"""What made a run's slices: an SB3 callback (``step-<timesteps>/`` folders) or the CMA-ES hook (``generation-<n>``)."""

_STEP_DIR = re.compile(r"^step-(\d+)$")
_GENERATION = re.compile(r"^generation-(\d+)\.npz$")
_GENERATION_DIR = re.compile(r"^generation-(\d+)$")
_EVENTS = "events.out.tfevents.*"


@dataclass(frozen=True)
class Series:
    """One scalar over training: ``values[i]`` at ``steps[i]`` (sorted by step; a step logged twice keeps the last)."""

    steps: np.ndarray
    values: np.ndarray
    description: str = ""
    """TensorBoard's description of the tag (empty when it has none)."""


@dataclass(frozen=True)
class Snapshot:
    """One slice of a run, where it was taken, and what was saved with it."""

    step: int
    """Training step of the slice: SB3 timesteps, or for CMA-ES the TensorBoard step of the hook (its
    ``snapshot.json``'s ``step``; for the files of earlier versions the event files', else the generation)."""
    landscape: Landscape
    path: Path
    """The snapshot folder (SB3, and CMA-ES runs of this version), or the landscape's ``.npz`` (CMA-ES runs of
    earlier versions)."""
    generation: int | None = None
    """CMA-ES generation (None for SB3)."""
    info: dict[str, Any] = field(default_factory=dict)
    """The snapshot's ``snapshot.json`` (how to rebuild its eval env and slice), when there is one."""
    model: Path | None = None
    """The snapshot's ``model.zip``, when saved."""


@dataclass(frozen=True)
class RunData:
    """Everything a run wrote, as plain data."""

    path: Path
    name: str
    """The run folder's name."""
    kind: str
    """One of :data:`RUN_KINDS`."""
    snapshots: tuple[Snapshot, ...]
    """The slices during training, in step order."""
    final: Landscape | None
    """The final slice (``final_landscape.npz``), or None."""
    scalars: dict[str, Series]
    """Every scalar tag of the run's event files (``landscape/center_value``, ``rollout/ep_rew_mean``, ...)."""
    history: dict[str, np.ndarray]
    """The callback's ``landscapes.npz``: ``timesteps`` and one array per landscape scalar (empty if absent)."""
    curves: dict[str, np.ndarray]
    """``curve.npz`` (``simulated_steps``, ``best_return``), or empty."""
    config: dict[str, Any]
    """The run's config: ``.hydra/config.yaml`` (parsed), else the last snapshot's ``snapshot.json``, else empty."""
    config_text: str
    """The config as written (YAML or JSON text), for display."""
    summary: dict[str, Any]
    """``summary.json``, or empty."""
    event_dirs: tuple[Path, ...]
    """Folders of the event files read."""

    @property
    def slices(self) -> tuple[Landscape, ...]:
        """The landscapes of :attr:`snapshots`, in step order."""
        return tuple(s.landscape for s in self.snapshots)

    @property
    def steps(self) -> np.ndarray:
        """The steps of :attr:`snapshots`."""
        return np.array([s.step for s in self.snapshots], dtype=np.int64)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a readable JSON file ({type(err).__name__}: {err})") from err
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a JSON object, found {type(doc).__name__}")
    return doc


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: np.asarray(data[k]) for k in data.files}
    except Exception as err:  # OSError, BadZipFile, zlib and pickle errors: name the file whatever numpy raised
        raise ValueError(f"{path}: not a readable .npz file ({type(err).__name__}: {err})") from err


def _slice_folder(path: Path) -> Path | None:
    """Where a run's slices are: ``<path>/landscapes``, or ``path`` itself when it holds them."""
    for candidate in (path / "landscapes", path):
        if candidate.is_dir() and (_step_dirs(candidate) or _generation_files(candidate)):
            return candidate
    return None


def _step_dirs(folder: Path) -> list[tuple[int, Path]]:
    found = [(int(m.group(1)), p) for p in folder.iterdir() if p.is_dir() and (m := _STEP_DIR.match(p.name))
             and (p / "landscape.npz").is_file()]
    return sorted(found)


def _generation_files(folder: Path) -> list[tuple[int, Path]]:
    """The CMA-ES slices in ``folder``: snapshot folders ``generation-<n>/`` with a ``landscape.npz``, and the
    ``generation-<n>.npz`` files of earlier versions (a generation with both: its folder)."""
    found = {int(m.group(1)): p for p in folder.iterdir() if p.is_file() and (m := _GENERATION.match(p.name))}
    found.update({int(m.group(1)): p for p in folder.iterdir() if p.is_dir()
                  and (m := _GENERATION_DIR.match(p.name)) and (p / "landscape.npz").is_file()})
    return sorted(found.items())


def _event_dirs(path: Path, slices: Path | None) -> list[Path]:
    """Folders under ``path`` holding event files (the parent too, when ``path`` is a ``landscapes/`` folder)."""
    dirs = sorted({p.parent for p in path.rglob(_EVENTS)})
    if not dirs and slices is not None and slices == path and any(path.parent.glob(_EVENTS)):
        dirs = [path.parent]
    return dirs


def _read_scalars(dirs: list[Path]) -> dict[str, Series]:
    """Every scalar of the event files in ``dirs``, merged by tag (a resumed run's later values win)."""
    if not dirs:
        return {}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    points: dict[str, dict[int, tuple[float, float]]] = {}
    descriptions: dict[str, str] = {}
    for d in dirs:
        ea = EventAccumulator(str(d), size_guidance={"scalars": 0, "images": 1, "tensors": 1, "histograms": 1})
        ea.Reload()
        for tag in ea.Tags().get("scalars", []):
            series = points.setdefault(tag, {})
            for e in ea.Scalars(tag):
                if e.step not in series or e.wall_time >= series[e.step][0]:
                    series[e.step] = (e.wall_time, e.value)
            if tag not in descriptions and tag in ea.summary_metadata:
                descriptions[tag] = ea.summary_metadata[tag].summary_description
    out = {}
    for tag, series in sorted(points.items()):
        steps = np.array(sorted(series), dtype=np.int64)
        out[tag] = Series(steps, np.array([series[s][1] for s in steps], dtype=np.float64), descriptions.get(tag, ""))
    return out


def _snapshots(folder: Path | None, scalars: dict[str, Series]) -> tuple[str, list[Snapshot]]:
    if folder is None:
        return "sb3", []
    steps = _step_dirs(folder)
    if steps:
        out = []
        for step, d in steps:
            info_path = d / "snapshot.json"
            info = _read_json(info_path) if info_path.is_file() else {}
            model = d / "model.zip"
            out.append(Snapshot(step=step, landscape=load_landscape(d / "landscape.npz"), path=d, info=info,
                                model=model if model.is_file() else None))
        return "sb3", out
    generations = _generation_files(folder)
    # The hook's TensorBoard steps (simulated steps or evaluations) in slice order, when they match one to one.
    tb = scalars.get("landscape/center_value")
    tb_steps = tb.steps.tolist() if tb is not None and len(tb.steps) == len(generations) else None
    out = []
    for i, (g, p) in enumerate(generations):
        info = _read_json(p / "snapshot.json") if p.is_dir() and (p / "snapshot.json").is_file() else {}
        step = int(info["step"]) if "step" in info else int(tb_steps[i]) if tb_steps else g  # the folder's own first
        out.append(Snapshot(step=step, landscape=load_landscape(p / "landscape.npz" if p.is_dir() else p), path=p,
                            generation=g, info=info))
    return "cmaes", out


def _config(path: Path, snapshots: list[Snapshot]) -> tuple[dict[str, Any], str]:
    hydra = path / ".hydra" / "config.yaml"
    if hydra.is_file():
        text = hydra.read_text(encoding="utf-8")
        import yaml  # PyYAML, which Hydra's OmegaConf needs; safe_load builds plain dicts and lists only

        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"{hydra}: not readable YAML ({err})") from err
        return (doc if isinstance(doc, dict) else {}), text
    for snap in reversed(snapshots):
        if snap.info:
            return dict(snap.info), json.dumps(snap.info, indent=2, sort_keys=True)
    return {}, ""


def load_run(path: str | os.PathLike) -> RunData:
    """Read the run in folder ``path`` (a CLI run, a drop-in callback run, its ``landscapes/``, or a CMA-ES run).

    Raises ``FileNotFoundError`` when ``path`` is not a folder, ``ValueError`` (naming the file) when a file of
    the run cannot be read, and ``ValueError`` when the folder holds several runs (use :func:`find_runs`) or no
    run at all.
    """
    path = check_path(path, "path", what="run folder")
    if not path.is_dir():
        raise FileNotFoundError(f"`path` should be a run folder. Received {str(path)!r}, which is not a folder")
    folder = _slice_folder(path)
    final_path = path / "final_landscape.npz"
    if folder is None and not final_path.is_file() and not any(path.glob(_EVENTS)) and not (path / "tb").is_dir():
        runs = find_runs(path)
        if runs:
            names = ", ".join(r.name for r in runs[:5]) + (", ..." if len(runs) > 5 else "")
            raise ValueError(f"{path} holds {len(runs)} runs ({names}): load each with load_run, or find them with "
                             "find_runs")
        raise ValueError(f"{path} holds no run: no landscapes/, step-<N>/ or generation-<n>.npz slices, no "
                         "final_landscape.npz and no TensorBoard event files")
    event_dirs = _event_dirs(path, folder)
    scalars = _read_scalars(event_dirs)
    kind, snapshots = _snapshots(folder, scalars)
    history_path = (folder or path) / "landscapes.npz"
    curve_path = path / "curve.npz"
    summary_path = path / "summary.json"
    config, config_text = _config(path, snapshots)
    return RunData(
        path=path, name=path.name, kind=kind, snapshots=tuple(snapshots),
        final=load_landscape(final_path) if final_path.is_file() else None,
        scalars=scalars,
        history=_read_npz(history_path) if history_path.is_file() else {},
        curves=_read_npz(curve_path) if curve_path.is_file() else {},
        config=config, config_text=config_text,
        summary=_read_json(summary_path) if summary_path.is_file() else {},
        event_dirs=tuple(event_dirs),
    )


def _is_run(path: Path) -> bool:
    return (_slice_folder(path) is not None or (path / "final_landscape.npz").is_file()
            or (path / "summary.json").is_file())


def find_runs(path: str | os.PathLike, max_depth: int = 3) -> list[Path]:
    """The run folders at or under ``path`` (up to ``max_depth`` levels down), sorted by path.

    A folder that is a run is not searched further (its ``landscapes/`` and ``tb/`` belong to it). A multirun
    sweep gives one entry per job; a TensorBoard folder of drop-in runs one per ``<algo>_<n>`` folder.
    """
    root = check_path(path, "path", what="folder")
    max_depth = check_int(max_depth, "max_depth", low=0)
    if not root.is_dir():
        raise FileNotFoundError(f"`path` should be a folder. Received {str(root)!r}")
    found: list[Path] = []

    def visit(p: Path, depth: int) -> None:
        if _is_run(p):
            found.append(p)
            return
        if depth < max_depth:
            for child in sorted(c for c in p.iterdir() if c.is_dir() and not c.name.startswith(".")):
                visit(child, depth + 1)

    visit(root, 0)
    return found
