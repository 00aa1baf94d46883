"""What the training loops of ``landscape-gym`` share: the slice settings a config implies, and two result files.

Holds:

- :func:`slice_every`: the cadence of the slices logged during training, in simulated steps
  (``landscape.every_timesteps``, or the budget over ``landscape.slices``).
- :func:`slice_normalization`: a direction normalization with ``"auto"`` resolved: ``"filter"`` for a policy
  network (Li et al.), ``"unit"`` for a flat trajectory.
- :func:`slice_seed`: the seed of the slice directions (``landscape.seed``, or the run's seed).
- :func:`slice_plane`: the plane of a slice of an objective around its center on a ``landscape.plane``: seeded
  random directions (:func:`~landscape_gym.analysis.plane_kinds.make_plane`), or the two extreme Hessian
  eigenvectors (:func:`~landscape_gym.analysis.curvature.hessian_plane`), with the eigenvalues and κ as the
  metadata the slice adds (``"hessian"``); the caller takes the slice (:func:`~landscape_gym.grid.slicing.take_slice`).
  :func:`hessian_text` says the eigenvalues in one line; :func:`policy_objective`: the objective of an SB3 model's
  actor that such a slice evaluates.
- :func:`save_curve`: ``curve.npz``, best return so far against simulated steps (Fig. 17/18).
- :func:`save_landscape`: a slice as ``<stem>.npz``/``.json`` and its figure ``<stem>.png`` (the final slice of a
  run: ``final_landscape.*``; an offline slice: ``landscape.*``).
- :func:`load_complete_landscape`: a slice saved before (a resumed run's final slice), or None when it is missing,
  unreadable or not complete.
- :func:`log_final`: the final slice into the run's TensorBoard (``Landscape/slice_final``, its table
  ``Landscape/summary`` and the HParams tab's metrics); :func:`log_results`: the run's best return beside them.
- :func:`horizon_text`: the horizon as titles say it ("5.0 s (100 steps)", "200 steps").
- :class:`Progress`: the progress of a run: a tqdm bar on a terminal, one log line every 10 % elsewhere.
- :func:`interactive`: whether progress goes to a terminal (tqdm's own ``disable=None`` rule).

Used by :mod:`landscape_gym.cli.train_sb3`, :mod:`landscape_gym.cli.train_cmaes` and the offline command
(:mod:`landscape_gym.cli.slice`), so a run and a later slice of its checkpoint read the settings the same way.
"""

from __future__ import annotations

import logging
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from landscape_gym.cli.choices import Normalization
from landscape_gym.cli.config import PLANES, Config
from landscape_gym.common.triggers import EveryN
from landscape_gym.common.validation import check_choice

if TYPE_CHECKING:
    from landscape_gym.grid.planes import Plane

__all__ = ["Progress", "hessian_text", "horizon_text", "interactive", "load_complete_landscape", "log_final",
           "log_results", "policy_objective", "save_curve", "save_landscape", "slice_every", "slice_normalization",
           "slice_plane", "slice_seed"]

log = logging.getLogger("landscape_gym.cli.run")


def slice_every(cfg: Config) -> int:
    """Simulated steps between two slices logged during training (at least 1)."""
    return int(cfg.landscape.every_timesteps or max(1, cfg.total_timesteps // cfg.landscape.slices))


def slice_normalization(name: str, *, policy: bool) -> str:
    """``name`` as a plain string, ``"auto"`` resolved: ``"filter"`` for a policy, ``"unit"`` for a trajectory."""
    name = check_choice(name, "normalization", [n.value for n in Normalization])
    if name != "auto":
        return name
    return "filter" if policy else "unit"


def slice_seed(cfg: Config) -> int:
    """The seed of the slice directions: ``landscape.seed``, or the run's ``seed`` when that is null."""
    return int(cfg.seed if cfg.landscape.seed is None else cfg.landscape.seed)


def slice_plane(objective: Any, kind: str = "random", *, seed: int, normalization: str, center: Any = None,
                hessian: dict[str, Any] | None = None, warn: Callable[[str], None] | None = None
                ) -> tuple[Plane, dict[str, Any]]:
    """The plane of a slice of ``objective`` around ``center`` (default its center) on ``kind`` (one of
    :data:`~landscape_gym.cli.config.PLANES`), and the metadata it adds to the slice's; the caller takes the slice
    (:func:`~landscape_gym.grid.slicing.take_slice`).

    ``"random"``: ``make_plane("random", ...)`` at the objective's center (``seed``, ``normalization``; filter and
    layer normalization read the objective's ``shapes``), moved to ``center``; no metadata. ``"hessian"``: the unit
    eigenvectors of the largest- and smallest-|λ| ends of the Hessian's spectrum at ``center``
    (:func:`~landscape_gym.analysis.curvature.hessian_plane`, ``pair="extremes"``; autograd for a TorchObjective, else
    finite differences; ``hessian``: its options, e.g. ``maxiter``, ``tol``; the Lanczos start vector is seeded with
    ``seed``); a slice's ``extent`` is then a distance in parameter space, as in the callbacks' Hessian slices. The
    eigenvalues, κ and whether they are resolved are the metadata's ``"hessian"``; each
    :class:`~landscape_gym.analysis.curvature.CurvatureWarning` goes to ``warn`` (default: warned again).
    """
    from landscape_gym.analysis.plane_kinds import make_plane

    kind = check_choice(str(kind), "plane", PLANES)
    point = np.asarray(objective.center if center is None else center, dtype=np.float64)
    if kind == "random":
        plane = make_plane("random", objective.center, objective=objective, seed=seed, normalization=normalization)
        return plane.at(point), {}
    plane, notes = _hessian_plane(objective, point, {"seed": seed, **(hessian or {})})
    for note in notes:
        if warn is not None:
            warn(note)
        else:
            from landscape_gym.analysis.curvature import CurvatureWarning

            warnings.warn(note, CurvatureWarning, stacklevel=2)
    from landscape_gym.analysis.health import hessian_summary

    return plane, {"hessian": {**hessian_summary(plane), "warnings": notes}}


def plane_slice(objective: Any, plane: str = "random", *, extent: float, resolution: int, seed: int,
                normalization: str, center_name: str, batch_size: int | None = None, progress: bool = False,
                metadata: dict[str, Any] | None = None, hessian: dict[str, Any] | None = None,
                warn: Callable[[str], None] | None = None, center: Any = None) -> Any:
    """Deprecated (since 0.3, goes in 0.4): :func:`slice_plane`, then
    :func:`~landscape_gym.grid.slicing.take_slice`; returns the slice's landscape."""
    from landscape_gym.common.deprecation import warn_deprecated
    from landscape_gym.grid.slicing import take_slice

    warn_deprecated("landscape_gym.cli.train_common.plane_slice", "slice_plane(...) and then take_slice(...)",
                    since="0.3", skip_files=(__file__,))
    directions, meta = slice_plane(objective, plane, seed=seed, normalization=normalization, center=center,
                                   hessian=hessian, warn=warn)
    return take_slice(objective, directions, extent=extent, resolution=resolution, batch_size=batch_size,
                      progress=progress, center_name=center_name, metadata={**(metadata or {}), **meta}).landscape


def random_directions(objective: Any, *, seed: int, normalization: str) -> Any:
    """Deprecated (since 0.3, goes in 0.4): ``make_plane("random", objective.center, objective=objective, ...)``."""
    from landscape_gym.analysis.plane_kinds import make_plane
    from landscape_gym.common.deprecation import warn_deprecated

    warn_deprecated("landscape_gym.cli.train_common.random_directions",
                    'make_plane("random", objective.center, objective=objective, seed=..., normalization=...)',
                    since="0.3", skip_files=(__file__,))
    return make_plane("random", objective.center, objective=objective, seed=seed, normalization=normalization)


def policy_objective(model: Any, make: Any, **kwargs: Any) -> Any:
    """The :class:`~landscape_gym.objectives.policy.SB3PolicyObjective` of ``model`` on ``make`` (``kwargs``: its
    arguments), built with the global random streams left as they were; the caller closes it."""
    from landscape_gym.common.threads import isolated_global_state
    from landscape_gym.objectives.policy import SB3PolicyObjective

    with isolated_global_state():
        return SB3PolicyObjective(model, make, **kwargs)


def _hessian_plane(objective: Any, point: Any, options: dict[str, Any]) -> tuple[Any, list[str]]:
    """:func:`~landscape_gym.analysis.curvature.hessian_plane` at ``point``, and the messages of its
    CurvatureWarnings."""
    from landscape_gym.analysis.curvature import CurvatureWarning
    from landscape_gym.analysis.plane_kinds import make_plane

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CurvatureWarning)
        if "pair" in options:
            raise TypeError("`hessian` may not set 'pair': a slice's Hessian plane is the extremes of the spectrum")
        plane = make_plane("hessian", point, objective=objective, hessian_options={"pair": "extremes", **options})
    notes = []
    for w in caught:
        if issubclass(w.category, CurvatureWarning):
            notes.append(str(w.message))
        else:  # not ours to keep: shown as it would have been
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return plane, notes


def hessian_text(summary: dict[str, Any]) -> str:
    """One line about a Hessian plane (``metadata["hessian"]`` of :func:`slice_plane`): eigenvalues, κ, resolved.

    >>> hessian_text({"eigenvalue_u": -12.5, "eigenvalue_v": -0.05, "kappa": 250.0, "kappa_kind": "condition_number",
    ...               "resolvable": True, "method": "fd", "n_evaluations": 1234})
    'Hessian plane: λ_u = -12.5, λ_v = -0.05, κ ≈ 250 (condition number), resolved (fd, 1234 evaluations)'
    """
    kind = str(summary.get("kappa_kind", "unavailable")).replace("_", " ")
    state = "resolved" if summary.get("resolvable") else "NOT resolved (see the warning)"
    return (f"Hessian plane: λ_u = {summary['eigenvalue_u']:.6g}, λ_v = {summary['eigenvalue_v']:.6g}, "
            f"κ ≈ {summary['kappa']:.4g} ({kind}), {state} ({summary.get('method')}, "
            f"{summary.get('n_evaluations')} evaluations)")


def save_curve(path: Path, steps: Sequence[int], best: Sequence[float]) -> None:
    """Write ``simulated_steps`` and ``best_return`` (best return so far) to ``path`` (``.npz``), atomically."""
    from landscape_gym.common.atomic_files import atomic_write_npz

    atomic_write_npz(path, simulated_steps=np.asarray(steps, dtype=np.int64),
                     best_return=np.asarray(best, dtype=np.float64))


def save_landscape(ls: Any, stem: Path, blur: float | None, title: str, *, scale: str = "auto",
                   diagnostics: bool = False) -> Path:
    """Save ``ls`` as ``stem.npz``/``.json`` and its figure (blurred by ``blur`` grid cells) as ``stem.png``.

    The figure is :func:`~landscape_gym.plotting.landscape_figure` (contour and surface, the center named from
    ``ls.metadata["center"]``) on ``scale`` (default ``"auto"``: the gap to the best value on a log scale where the
    gaps span more than two decades, else linear), saved at 200 dpi. With ``diagnostics`` and a landscape that has
    per-point statistics, also ``stem_diagnostics.png``: the slice beside its mean episode length, terminated
    fraction and standard error (:func:`~landscape_gym.plotting.diagnostics_figure`). Returns the ``.npz`` path.
    """
    from landscape_gym.plotting import SAVE_DPI, landscape_figure, save_figure

    stem = Path(stem)
    path = ls.save(stem)
    fig = landscape_figure(ls.blurred(blur) if blur else ls, title=title, scale=scale)
    save_figure(fig, stem.parent / f"{stem.name}.png", dpi=SAVE_DPI)
    fig.clear()
    if diagnostics and ls.diagnostics:
        from landscape_gym.plotting.diagnostics import diagnostics_figure

        panels = [p for p in ("length", "terminated", "stderr") if p in ls.diagnostics]
        fig = diagnostics_figure(ls, panels, title=f"{title}: episodes at each point")
        save_figure(fig, stem.parent / f"{stem.name}_diagnostics.png", dpi=SAVE_DPI)
        fig.clear()
    return Path(path)


def load_complete_landscape(stem: Path) -> Any:
    """The landscape saved at ``stem`` (``.npz`` + ``.json``) if it is readable and complete, else None."""
    from landscape_gym.grid.landscape import load_landscape

    stem = Path(stem)
    if not (stem.with_name(stem.name + ".npz").exists() and stem.with_name(stem.name + ".json").exists()):
        return None
    try:
        ls = load_landscape(stem)
    except Exception as e:  # a torn or foreign file: computed again
        log.warning("%s is unreadable (%s); it is computed again", stem, e)
        return None
    return ls if ls.complete else None


def interactive(stream: Any = None) -> bool:
    """Whether ``stream`` (default ``sys.stderr``, where tqdm draws) is a terminal."""
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


class Progress:
    """The progress of a run: a tqdm bar on a terminal; elsewhere one log line every 10 % of ``total``.

    tqdm redraws its bar at every ``mininterval`` (0.1 s); into a file or a pipe every redraw is a new line
    (171 KB for a 2,048-step PPO run), so where ``stream`` is no terminal the bar is off (tqdm's ``disable=None``
    rule) and :meth:`update` logs a line as the steps cross each tenth of the budget (the
    :class:`~landscape_gym.common.triggers.EveryN` rule), into the console and ``app.log``.

    Args:
        total: the budget (steps, or generations).
        desc: what runs ("PPO on Hopper-v5").
        unit: the unit of ``total``.
        initial: where a resumed run starts.
        enabled: False shows nothing.
    """

    def __init__(self, total: int, desc: str, *, unit: str = "step", initial: int = 0, enabled: bool = True,
                 stream: Any = None) -> None:
        self.total, self.desc, self.unit, self.enabled = int(total), desc, unit, bool(enabled)
        self.bar = None
        if self.enabled and interactive(stream):
            from tqdm.auto import tqdm

            self.bar = tqdm(total=self.total, initial=int(initial), desc=desc, unit=unit, leave=False,
                            file=stream or sys.stderr)
        self.lines = EveryN(max(1, -(-self.total // 10)))  # ceil: the tenth line comes at the budget itself
        self.lines.resume(int(initial))
        self.last_line = int(initial) if initial >= self.total else -1

    def update(self, done: int, **postfix: Any) -> None:
        """``done`` of ``total`` so far, with a few values to show beside it (``best=12.3, slices=2``)."""
        if self.bar is not None:
            self.bar.update(int(done) - self.bar.n)
            if postfix:
                self.bar.set_postfix(postfix, refresh=False)
        elif self.enabled and (self.lines.due(int(done)) or (done >= self.total > self.last_line)):
            self.last_line = int(done)
            extra = ", ".join(f"{k} {v}" for k, v in postfix.items())
            log.info("%s: %d%% (%d of %d %ss)%s", self.desc, round(100 * int(done) / max(1, self.total)), int(done),
                     self.total, self.unit, f", {extra}" if extra else "")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def horizon_text(cfg: Config, horizon: int | None) -> str:
    """The horizon of a run as titles and the summary say it: ``"5.0 s (100 steps)"`` or ``"200 steps"``."""
    steps = f"{horizon} steps" if horizon else "no time limit"
    return f"{cfg.horizon_s} s ({steps})" if cfg.horizon_s and cfg.horizon_steps is None else steps


def log_final(writer: Any, landscape: Any, step: int, title: str, color_limits: Any = None) -> None:
    """The final slice into TensorBoard: ``writer`` (a ``LandscapeTensorBoardWriter``) or a new one on that folder."""
    from landscape_gym.callbacks import LandscapeTensorBoardWriter

    own = not isinstance(writer, LandscapeTensorBoardWriter)
    if own:
        limits = tuple(color_limits) if isinstance(color_limits, list) else color_limits
        writer = LandscapeTensorBoardWriter(writer, color_limits=limits)
    try:
        if hasattr(writer, "log_final"):
            writer.log_final(landscape, step, title=title)
    finally:
        if own:
            writer.close()


def log_results(writer: Any, results: dict[str, float], step: int) -> None:
    """Final results (``{"best_return": ...}``) into TensorBoard as the HParams tab's metrics (``result/<name>``):
    ``writer`` (a ``LandscapeTensorBoardWriter``) or a new one on that folder."""
    from landscape_gym.callbacks import LandscapeTensorBoardWriter

    own = not isinstance(writer, LandscapeTensorBoardWriter)
    if own:
        writer = LandscapeTensorBoardWriter(writer, layout=False)
    try:
        writer.log_results(results, step)
    finally:
        if own:
            writer.close()
