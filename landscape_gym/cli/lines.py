"""1D lines through a run's parameter space from the command line: ``landscape-gym-lines interpolate|gradient``.

Holds:

- :func:`interpolate`: the objective on the straight line between two checkpoints of one run,
  ``θ(t) = (1 − t) θa + t θb`` (Goodfellow, Vinyals and Saxe 2015, the paper's reference [30];
  :func:`~landscape_gym.analysis.lines.interpolation_line`), a little beyond both ends.
- :func:`gradient`: a line search from a checkpoint along the normalized gradient (ascent for a return;
  :func:`~landscape_gym.analysis.lines.gradient_line`).
- :func:`interpolation_of`, :func:`gradient_of`: the same for a :class:`~landscape_gym.cli.slice.Checkpoint` already
  open (any objective in it, a synthetic one included).
- :class:`LineResult`: a line, its cliffs (:func:`~landscape_gym.analysis.lines.find_cliffs`, the criteria
  of Sullivan et al. 2022 by default) and the files written: ``line.npz`` (the arrays), ``line.json``
  (:meth:`Line.to_dict <landscape_gym.analysis.lines.Line.to_dict>`, the cliffs and their criteria in its metadata;
  :meth:`Line.from_dict <landscape_gym.analysis.lines.Line.from_dict>` reads it back) and ``line.png``
  (:func:`~landscape_gym.plotting.lines.line_figure`), by :func:`landscape_gym.runs.line_files.save_line`.
- :func:`main`: the command line. The checkpoints are opened as ``landscape-gym-slice`` opens them
  (:func:`~landscape_gym.cli.slice.open_checkpoint`: a run's ``model.zip``, ``landscapes/step-*/model.zip`` or
  ``trajectory.npz`` with the run's env, wrappers and horizon; a callback snapshot folder); options and
  ``key=value`` overrides of the run's config may come in any order. Bad input is one line naming the option or
  file (exit code 1); ``HYDRA_FULL_ERROR=1`` shows the traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.analysis.lines import BASELINES, Cliff, Line, gradient_line, interpolation_line
from landscape_gym.cli.console import OneLineParser
from landscape_gym.cli.slice import Checkpoint, open_checkpoint
from landscape_gym.common.validation import check_choice, check_int, check_number, check_seed
from landscape_gym.runs.line_files import save_line, with_cliffs

__all__ = ["COMMANDS", "LineResult", "gradient", "gradient_of", "interpolate", "interpolation_of", "main"]

COMMAND = "landscape-gym-lines"
COMMANDS: tuple[str, ...] = ("interpolate", "gradient")
"""The subcommands: a line between two checkpoints, a line search along the gradient."""


@dataclass(frozen=True)
class LineResult:
    """A line computed by this command: the :class:`~landscape_gym.analysis.lines.Line`, its cliffs, the files
    written."""

    line: Line
    cliffs: list[Cliff]
    files: dict[str, Path]
    """``"npz"``, ``"json"``, ``"png"``: the paths written."""

    def describe(self) -> list[str]:
        """What the command prints: the line, each cliff (t, values, drop) and the files."""
        line, meta = self.line, self.line.metadata
        finite = line.values[np.isfinite(line.values)]
        span = f"{finite.min():.6g} .. {finite.max():.6g}" if finite.size else "none finite"
        head = {"interpolation": f"{line.label} from {meta.get('from')} (t = 0) to {meta.get('to')} (t = 1)",
                "gradient": f"{line.label} along the normalized gradient from {meta.get('from')} (|g| = "
                            f"{meta.get('gradient_norm', math.nan):.4g})"}.get(line.kind, line.label)
        crit = meta["cliff_criteria"]
        base = crit["baseline"]
        if base == "auto" and finite.size:
            base = f"auto: {'zero' if np.all(finite >= 0) else 'worst'}"
        out = [f"{head}: {line.t.size} points, t in [{line.t[0]:.4g}, {line.t[-1]:.4g}], values {span}",
               f"cliffs (a drop to <= {crit['drop_fraction']:g} of the value, by more than {crit['range_fraction']:g}"
               f" of the range, baseline {base}): {len(self.cliffs) or 'none'}"]
        out += [f"  t = {c.t:.4g} (between {c.t_before:.4g} and {c.t_after:.4g}): {c.value_before:.6g} -> "
                f"{c.value_after:.6g}, drop {c.drop:.6g}" for c in self.cliffs]
        out.append(f"line: {self.files['npz']} (+ .json), figure: {self.files['png']}")
        return out


def _name(path: Path) -> str:
    """A checkpoint as legends and the printout name it: ``step-000000064/model.zip``."""
    return f"{path.parent.name}/{path.name}"


def _criteria(drop_fraction: float, range_fraction: float, baseline: str) -> dict[str, Any]:
    return {"drop_fraction": check_number(drop_fraction, "--drop-fraction", low=0, high=1),
            "range_fraction": check_number(range_fraction, "--range-fraction", low=0, high=1, high_open=True),
            "baseline": check_choice(baseline, "--baseline", BASELINES)}


def _batch(n: int, progress: bool) -> int:
    """Points per objective call: all of them, or with a progress bar 8 batches of at least 16 points (the rollout
    engines run a batch's episodes side by side, so smaller batches would waste the cores)."""
    return max(16, -(-n // 8)) if progress else n + 2  # +2: t = 0 and 1 are added where the grid misses them


def _finish(line: Line, ck: Checkpoint, out: Path, criteria: dict[str, Any], title: str) -> LineResult:
    line, cliffs = with_cliffs(line, **criteria)
    return LineResult(line=line, cliffs=cliffs, files=save_line(line, cliffs, out / "line", f"{title}\n{ck.title}"))


def interpolation_of(ck: Checkpoint, theta_b: Any, *, out: str | Path, name_b: str = r"$\theta_b$", n: int = 51,
                     extend: float = 0.25, drop_fraction: float = 0.5, range_fraction: float = 0.25,
                     baseline: str = "auto", progress: bool = False) -> LineResult:
    """The line from the checkpoint ``ck`` (``t = 0``) to the parameters ``theta_b`` (``t = 1``), ``n`` points of
    ``t`` in ``[−extend, 1 + extend]``, evaluated on ``ck``'s objective, with its cliffs; written under ``out``."""
    n, extend = check_int(n, "--n", low=2), check_number(extend, "--extend", low=0)
    criteria = _criteria(drop_fraction, range_fraction, baseline)
    theta_b = np.asarray(theta_b, dtype=np.float64)
    if theta_b.shape != ck.objective.center.shape:
        raise ValueError(f"{name_b} has {theta_b.size} parameters and {ck.path} has {ck.objective.dim}: the line "
                         "between two checkpoints needs two of one model (of one run)")
    meta = {"from": _name(ck.path), "to": name_b, "name": "interpolation"}
    line = interpolation_line(ck.objective, ck.objective.center, theta_b, n=n, extend=extend, metadata=meta,
                              batch_size=_batch(n, progress), progress=progress,
                              names=(rf"$\theta_a$: {_name(ck.path)}", rf"$\theta_b$: {name_b}"))
    return _finish(line, ck, Path(out), criteria, f"{line.label} on the line between two checkpoints")


def gradient_of(ck: Checkpoint, *, out: str | Path, n: int = 51, extent: float | None = None,
                drop_fraction: float = 0.5, range_fraction: float = 0.25, baseline: str = "auto",
                progress: bool = False) -> LineResult:
    """The line search from the checkpoint ``ck`` along its normalized gradient, ``n`` points of ``t`` (the distance
    walked) in ``[0, extent]``, with its cliffs; written under ``out``.

    ``extent`` defaults to how far the run's slices reach: ``ck.extent`` times the length of a slice direction
    (``make_plane("random", ...)`` at the checkpoint, :func:`~landscape_gym.analysis.plane_kinds.make_plane`; 1 for unit
    directions, about the norm of the parameters for filter-normalized ones).
    """
    from landscape_gym.analysis.plane_kinds import make_plane

    n = check_int(n, "--n", low=2)
    extent = check_number(extent, "--extent", low=0, low_open=True, optional=True)
    criteria = _criteria(drop_fraction, range_fraction, baseline)
    if extent is None:
        plane = make_plane("random", ck.objective.center, objective=ck.objective, seed=ck.seed,
                           normalization=ck.normalization)
        extent = ck.extent * float(np.linalg.norm(plane.u))
    line = gradient_line(ck.objective, ck.objective.center, extent=extent, n=n, name=rf"checkpoint: {_name(ck.path)}",
                         batch_size=_batch(n, progress), progress=progress,
                         metadata={"from": _name(ck.path), "name": "gradient line"})
    way = "ascent" if line.sense == "max" else "descent"
    return _finish(line, ck, Path(out), criteria, f"{line.label} along the normalized gradient ({way})")


def _open(path: str | Path, overrides: list[str] | None, episodes: int | None, seed: int | None,
          options: dict[str, Any]) -> Checkpoint:
    """The checkpoint at ``path``, opened once the options are checked (a bad one costs no loading)."""
    check_int(episodes, "--episodes", low=1, optional=True)
    check_seed(seed, "--seed", optional=True)
    check_int(options.get("n", 51), "--n", low=2)
    check_number(options.get("extend", 0.0), "--extend", low=0)
    check_number(options.get("extent"), "--extent", low=0, low_open=True, optional=True)
    _criteria(options.get("drop_fraction", 0.5), options.get("range_fraction", 0.25), options.get("baseline", "auto"))
    return open_checkpoint(path, overrides=overrides, episodes=episodes, seed=seed)


def interpolate(a: str | Path, b: str | Path, *, out: str | Path | None = None, overrides: list[str] | None = None,
                episodes: int | None = None, seed: int | None = None, **options: Any) -> LineResult:
    """The line between checkpoints ``a`` and ``b`` of one run, on ``a``'s objective (its env, horizon, episodes and
    observation normalization); ``options``: :func:`interpolation_of`'s. Default ``out``: next to ``a``."""
    with _open(a, overrides, episodes, seed, options) as ck:
        theta_b = ck.vector_of(b)
        b_path = Path(b) / "model.zip" if Path(b).is_dir() else Path(b)
        out = Path(out) if out is not None else ck.path.parent / f"line_to_{b_path.parent.name}_{b_path.stem}"
        return interpolation_of(ck, theta_b, out=out, name_b=_name(b_path), **options)


def gradient(path: str | Path, *, out: str | Path | None = None, overrides: list[str] | None = None,
             episodes: int | None = None, seed: int | None = None, **options: Any) -> LineResult:
    """The gradient line search from the checkpoint at ``path``; ``options``: :func:`gradient_of`'s. Default
    ``out``: next to the checkpoint."""
    with _open(path, overrides, episodes, seed, options) as ck:
        out = Path(out) if out is not None else ck.path.parent / f"gradient_line_{ck.path.stem}"
        return gradient_of(ck, out=out, **options)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the run's config (e.g. landscape.episodes=10)")
    parser.add_argument("--n", type=int, default=51, help="points on the line, >= 2 (default 51)")
    parser.add_argument("--episodes", type=int, help="episodes per point (default: the run's final slice's)")
    parser.add_argument("--seed", type=int, help="seed of the episodes and slice directions (default: the run's)")
    parser.add_argument("--drop-fraction", type=float, default=0.5,
                        help="a cliff: the value drops to this fraction of the previous one or less (default 0.5)")
    parser.add_argument("--range-fraction", type=float, default=0.25,
                        help="... and by more than this fraction of the line's range of values (default 0.25)")
    parser.add_argument("--baseline", choices=BASELINES, default="auto",
                        help="what drop ratios are measured from: zero, the worst value on the line, or auto (zero "
                        "where every value is >= 0; default)")
    parser.add_argument("--out", help="output folder (default: next to the (first) checkpoint)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _parsers() -> dict[str, argparse.ArgumentParser]:
    ckpt = "model.zip (also landscapes/step-*/model.zip), a snapshot folder (step-<N>/) or trajectory.npz"
    inter = OneLineParser(
        prog=f"{COMMAND} interpolate", description="The objective on the straight line between two checkpoints of "
        "one run, (1 - t) A + t B, a little beyond both, with its cliffs.")
    inter.add_argument("a", help=f"the first checkpoint (t = 0): {ckpt}")
    inter.add_argument("b", help="the second checkpoint (t = 1), of the same model")
    _common(inter)
    inter.add_argument("--extend", type=float, default=0.25, help="how far beyond A and B, in units of B - A "
                       "(default 0.25)")
    grad = OneLineParser(
        prog=f"{COMMAND} gradient", description="A line search from a checkpoint along the normalized gradient "
        "(ascent for a return), with its cliffs (Sullivan et al. 2022's criteria by default).")
    grad.add_argument("checkpoint", help=ckpt)
    _common(grad)
    grad.add_argument("--extent", type=float, help="distance walked from the checkpoint (default: as far as the "
                      "run's slices reach, landscape.extent x the length of a slice direction)")
    return {"interpolate": inter, "gradient": grad}


def _top_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=COMMAND, description="1D lines through a run's parameter space: 'interpolate A B' (the line between two "
        "checkpoints) or 'gradient CKPT' (a line search along the gradient), with the cliffs on them. "
        f"'{COMMAND} <command> --help' lists each command's options.")
    parser.add_argument("command", choices=COMMANDS, help="interpolate or gradient")
    parser.add_argument("arguments", nargs=argparse.REMAINDER, help="the command's checkpoints, options, overrides")
    return parser


def main(argv: list[str] | None = None) -> None:
    """``landscape-gym-lines interpolate A B [k=v ...] [--n N] [--extend E]`` or
    ``landscape-gym-lines gradient CKPT [k=v ...] [--n N] [--extent E] [--drop-fraction F]``."""
    from landscape_gym.cli.console import one_line_errors, quiet_third_party_noise
    from landscape_gym.cli.train_common import interactive

    quiet_third_party_noise()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:  # --help, or the error naming the command
        top = _top_parser().parse_args(argv)
        argv = [top.command, *top.arguments]
    args = _parsers()[argv[0]].parse_intermixed_args(argv[1:])  # options and key=value overrides in any order
    common = {"out": args.out, "overrides": args.overrides, "episodes": args.episodes, "seed": args.seed, "n": args.n,
              "drop_fraction": args.drop_fraction, "range_fraction": args.range_fraction, "baseline": args.baseline,
              "progress": not args.no_progress and interactive()}
    with one_line_errors(COMMAND, args.out):  # a full disk, a read-only --out, no permission: named by its path
        if argv[0] == "interpolate":
            result = interpolate(args.a, args.b, extend=args.extend, **common)
        else:
            result = gradient(args.checkpoint, extent=args.extent, **common)
    print("\n".join(result.describe()))


if __name__ == "__main__":
    main()
