"""Aggregate a `landscape-gym -m experiment=mujoco_study` sweep into the paper's Fig. 18 and Fig. 22-25.

    python scripts/aggregate_mujoco_study.py outputs/mujoco_study/<date> [--out DIR]

Reads every run folder of the sweep (``summary.json``, ``curve.npz``, ``final_landscape.npz``) and writes, into
``--out`` (default: the sweep folder):

- ``fig18_best_return.png``: best return so far against simulated steps, one panel per horizon, one line per
  method, mean ± std over seeds and envs. Returns are normalized to [0, 1] per env and horizon over all runs
  and methods (the paper normalizes per task over all runs and methods; here per horizon too, because a
  20 s episode earns 20 times the return of a 1 s one).
- ``fig22_landscapes_<env>.png`` (Hopper; 23 HalfCheetah, 24 Walker2d, 25 Humanoid): the final landscape of
  each method (rows) and horizon (columns) around the found optimum, of the first seed, blurred as the run's
  ``landscape.blur`` says.
- ``study_summary.json``: per run the best return, simulated steps and wall time; totals per method.
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

from landscape_gym.landscape import load_landscape
from landscape_gym.plotting import draw_contour, save_figure

METHODS = {"cmaes": "CMA-ES (trajectory)", "ppo": "PPO (policy)", "sac": "SAC (policy)"}
FIGURE_NUMBER = {"hopper": 22, "halfcheetah": 23, "walker2d": 24, "humanoid": 25}


def load_runs(sweep: Path) -> list[dict]:
    runs = []
    for summary_path in sorted(sweep.glob("*/summary.json")):
        summary = json.loads(summary_path.read_text())
        if summary.get("run") != "train":
            continue
        folder = summary_path.parent
        with np.load(folder / "curve.npz") as z:
            summary["curve_steps"], summary["curve_best"] = z["simulated_steps"], z["best_return"]
        summary["folder"] = folder
        runs.append(summary)
    if not runs:
        raise SystemExit(f"no finished runs (*/summary.json) under {sweep}")
    return runs


def best_so_far_on(steps: np.ndarray, best: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The step function 'best return so far' sampled on ``grid`` (NaN before the first value, after the end)."""
    idx = np.searchsorted(steps, grid, side="right") - 1
    out = np.where(idx >= 0, best[np.clip(idx, 0, None)], np.nan)
    return np.where(grid <= steps[-1], out, np.nan)


def curves_figure(runs: list[dict], horizons: list[float]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    # Normalization range per (env, horizon), over every run and method.
    lo: dict[tuple, float] = defaultdict(lambda: np.inf)
    hi: dict[tuple, float] = defaultdict(lambda: -np.inf)
    for r in runs:
        key = (r["env"], r["horizon_s"])
        finite = r["curve_best"][np.isfinite(r["curve_best"])]
        if finite.size:
            lo[key], hi[key] = min(lo[key], finite.min()), max(hi[key], finite.max())
    fig = Figure(figsize=(max(3.4 * len(horizons), 6.0), 3.8), dpi=110)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, len(horizons), i + 1) for i in range(len(horizons))]
    for ax, h in zip(axes, horizons, strict=True):
        for j, (method, label) in enumerate(METHODS.items()):
            mine = [r for r in runs if r["horizon_s"] == h and r["algo"] == method]
            if not mine:
                continue
            end = max(int(r["curve_steps"][-1]) for r in mine)
            grid = np.linspace(0, end, 200)
            ys = []
            for r in mine:
                key = (r["env"], h)
                span = max(hi[key] - lo[key], 1e-12)
                ys.append((best_so_far_on(r["curve_steps"], r["curve_best"], grid) - lo[key]) / span)
            ys = np.asarray(ys)
            with warnings.catch_warnings():  # all-NaN columns (before a first episode ends) stay NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                mean, std = np.nanmean(ys, axis=0), np.nanstd(ys, axis=0)
            color = f"C{j}"
            # n counts the runs with a value: a run whose budget fit no CMA-ES generation has none.
            n = sum(bool(np.isfinite(r["curve_best"]).any()) for r in mine)
            ax.plot(grid, mean, color=color, label=f"{label} (n={n})")
            ax.fill_between(grid, mean - std, mean + std, color=color, alpha=0.2, linewidth=0)
        ax.set_title(f"horizon {h:g} s", fontsize=10)
        ax.set_xlabel("simulated steps")
        ax.set_ylim(-0.05, 1.1)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 3))
        ax.legend(fontsize=6, loc="lower right")
    axes[0].set_ylabel("normalized best return (mean ± std)")
    envs = sorted({r["env"] for r in runs})
    fig.suptitle(f"Best return vs simulated steps ({', '.join(envs)})\nnormalized to [0, 1] per env and horizon; "
                 "mean ± std over seeds and envs", fontsize=10)
    fig.tight_layout()
    return fig


def landscape_grid(runs: list[dict], env: str, horizons: list[float]):
    """Rows = method, columns = horizon: the final landscape of the first seed (Fig. 22 style)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    methods = [m for m in METHODS if any(r["env"] == env and r["algo"] == m for r in runs)]
    fig = Figure(figsize=(3.0 * len(horizons) + 0.8, 2.7 * len(methods) + 0.8), dpi=100)
    FigureCanvasAgg(fig)
    for i, method in enumerate(methods):
        for j, h in enumerate(horizons):
            ax = fig.add_subplot(len(methods), len(horizons), i * len(horizons) + j + 1)
            mine = sorted((r for r in runs if r["env"] == env and r["algo"] == method and r["horizon_s"] == h),
                          key=lambda r: r["seed"])
            path = mine[0]["folder"] / "final_landscape.npz" if mine else None
            if path is None or not path.exists():
                ax.axis("off")
                continue
            ls = load_landscape(path)
            blur = _blur(mine[0]["folder"])
            draw_contour(ax, ls.blurred(blur) if blur else ls, levels=20)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("")
            ax.set_ylabel(METHODS[method] if j == 0 else "", fontsize=9)
            ax.set_title(f"{h:g} s, d = {ls.plane.dim}", fontsize=9)
    env_id = next(r["env_id"] for r in runs if r["env"] == env)
    fig.suptitle(f"{env_id} at 20 Hz: landscapes around the found optimum\n(rows: method; columns: horizon, "
                 "d = parameters; seed 0; yellow is best)", fontsize=10)
    fig.tight_layout()
    return fig


def _blur(folder: Path) -> float | None:
    from omegaconf import OmegaConf

    cfg = folder / ".hydra" / "config.yaml"
    return OmegaConf.load(cfg).landscape.blur if cfg.exists() else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep", type=Path, help="the sweep folder (outputs/mujoco_study/<date>)")
    parser.add_argument("--out", type=Path, help="output folder (default: the sweep folder)")
    args = parser.parse_args()
    out = args.out or args.sweep
    out.mkdir(parents=True, exist_ok=True)
    runs = load_runs(args.sweep)
    horizons = sorted({r["horizon_s"] for r in runs})

    save_figure(curves_figure(runs, horizons), out / "fig18_best_return.png")
    written = ["fig18_best_return.png"]
    for env in sorted({r["env"] for r in runs}):
        name = f"fig{FIGURE_NUMBER.get(env, 0):02d}_landscapes_{env}.png"
        save_figure(landscape_grid(runs, env, horizons), out / name)
        written.append(name)

    per_method: dict[str, dict[str, float]] = defaultdict(lambda: {"runs": 0, "seconds": 0.0, "steps": 0})
    for r in runs:
        m = per_method[r["algo"]]
        m["runs"] += 1
        m["seconds"] += r["seconds"]
        m["steps"] += r["simulated_steps"]
    summary = {
        "sweep": str(args.sweep),
        "runs": [{k: r[k] for k in ("env", "algo", "horizon_s", "seed", "best_return", "simulated_steps",
                                    "total_timesteps", "seconds")} for r in runs],
        "per_method": dict(per_method),
        "run_seconds_total": sum(r["seconds"] for r in runs),
    }
    (out / "study_summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(f"{len(runs)} runs aggregated; wrote {', '.join(written)} and study_summary.json to {out}")
    for method, m in per_method.items():
        print(f"  {method}: {m['runs']} runs, {m['seconds']:.0f} s of run time, {m['steps']} simulated steps")


if __name__ == "__main__":
    main()
