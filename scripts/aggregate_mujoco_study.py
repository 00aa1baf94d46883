"""Aggregate a MuJoCo study sweep (§9.4) into the paper's Fig. 17 or 18, Fig. 22-25 and a table.

    python scripts/aggregate_mujoco_study.py outputs/fig17_humanoid/<date> [--out DIR] [--figure 17|18]

Reads every finished run of the sweep folder (``landscape_gym.studies.mujoco.load_sweep``) and writes, into
``--out`` (default: the sweep folder):

- ``fig17_best_return.png`` (a sweep of Humanoid-v5 only: Fig. 17) or ``fig18_best_return.png`` (Fig. 18):
  the best return so far against simulated steps, one panel per horizon, mean ± std over runs per method,
  normalized to [0, 1] per env and horizon over all runs and methods.
- ``figNN_landscapes_<env>.png`` (22 Hopper, 23 HalfCheetah, 24 Walker2d, 25 Humanoid): rows = method,
  columns = horizon, the final landscape of the first seed, blurred as the run's ``landscape.blur`` says.
- ``study_summary.json``: per run its numbers, the table per env x method x horizon (whether the method optimizes a
  policy, mean ± std of the final best return, raw and normalized, runs, seconds, simulated steps), policy
  optimization's advantage per horizon and whether it grows, and the conclusion sentence; the table and the
  sentence are printed.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from landscape_gym.plotting import save_figure
from landscape_gym.studies.mujoco import (
    FIGURE_NUMBER,
    NORMALIZATION_TEXT,
    advantage_grows,
    fig18_conclusion,
    landscape_grid,
    load_sweep,
    policy_advantages,
    progress_figure,
    study_table,
)


def table_text(table: Sequence[dict[str, Any]]) -> str:
    """The rows of ``study_table`` as aligned text."""
    head = f"{'env':<12} {'method':<30} {'horizon':<18} {'runs':>4} {'best return':>20} {'normalized':>14} " \
           f"{'s/run':>7} {'steps/run':>10}"
    lines = [head, "-" * len(head)]
    for t in table:
        lines.append(f"{t['env']:<12} {t['method']:<30} {t['horizon']:<18} {t['runs']:>4} "
                     f"{t['best_return_mean']:>10.4g} ± {t['best_return_std']:<7.3g} "
                     f"{t['normalized_mean']:>6.3f} ± {t['normalized_std']:<5.3f} "
                     f"{t['seconds_mean']:>7.1f} {t['simulated_steps_mean']:>10.0f}")
    return "\n".join(lines)


def _figure_number(choice: str, envs: set[str]) -> int:
    """17 for a sweep of the humanoid alone (Fig. 17 is the humanoid's), else 18, unless ``--figure`` says."""
    if choice != "auto":
        return int(choice)
    return 17 if envs == {"humanoid"} else 18


def main(argv: list[str] | None = None) -> None:
    """The command: read the sweep, write the figures and ``study_summary.json``, print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep", type=Path, help="the sweep folder (outputs/<experiment>/<date>)")
    parser.add_argument("--out", type=Path, help="output folder (default: the sweep folder)")
    parser.add_argument("--figure", choices=("auto", "17", "18"), default="auto",
                        help="name of the progress figure: fig17 (humanoid) or fig18; auto: 17 for a humanoid-only "
                             "sweep")
    parser.add_argument("--scale", choices=("linear", "auto", "log"), default="linear",
                        help="colour scale of the landscape panels (default linear, as the paper's)")
    args = parser.parse_args(argv)
    try:
        records = load_sweep(args.sweep)
    except ValueError as e:
        parser.error(str(e))
    out = args.out or args.sweep
    out.mkdir(parents=True, exist_ok=True)
    number = _figure_number(args.figure, {r.env for r in records})

    written = [f"fig{number}_best_return.png"]
    save_figure(progress_figure(records), out / written[0])
    for env in sorted({r.env for r in records}):
        if any(r.env == env and r.final_landscape for r in records):
            written.append(f"fig{FIGURE_NUMBER.get(env, 0):02d}_landscapes_{env}.png")
            save_figure(landscape_grid(records, env, scale=args.scale), out / written[-1])

    table, conclusion = study_table(records), fig18_conclusion(records)
    summary = {
        "sweep": str(args.sweep), "figure": number, "normalization": NORMALIZATION_TEXT,
        "runs": [{"folder": r.folder.name, "env": r.env, "method": r.method, "horizon_s": r.horizon_s,
                  "horizon_steps": r.horizon_steps, "seed": r.seed, "best_return": r.best_return,
                  "simulated_steps": r.simulated_steps, "seconds": r.seconds} for r in records],
        "table": table, "conclusion": conclusion, "run_seconds_total": sum(r.seconds for r in records),
        "advantages": [{"horizon": h, "advantage": a} for h, a in policy_advantages(records)],
        "advantage_grows": advantage_grows(policy_advantages(records)),
    }
    (out / "study_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(table_text(table))
    print(f"\n{conclusion}\n")
    print(f"{len(records)} runs ({summary['run_seconds_total']:.0f} s of run time); wrote {', '.join(written)} "
          f"and study_summary.json to {out}")


if __name__ == "__main__":
    main()
