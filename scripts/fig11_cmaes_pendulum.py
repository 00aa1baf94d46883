"""Reproduce Fig. 11: CMA-ES on the pendulum trajectory, distance to the true optimum vs generations.

Four problem formulations (§8): cost (eq 3) or exponentiated reward (eq 4), actions as torques or as target
angles through the §5 PD controller; several horizons T; CMA-ES with population 100; the mean over runs of the
Euclidean distance between the best point so far and the true optimum (all zeros: the pendulum starts upright).

Every run starts from ``x0 ~ N(0, x0_std² I)`` (the same draw for the four formulations of one run index and
T) with ``sigma0``. Runs are spread over worker processes, each single-threaded (torch/BLAS threads pinned
to 1: with more threads than cores the workers fight over the two cores of the reference machine).

Usage::

    python scripts/fig11_cmaes_pendulum.py                 # default size: a few minutes on 2 cores
    python scripts/fig11_cmaes_pendulum.py --full          # the paper's 10 runs, T = 10, 50, 100, 200
    python scripts/fig11_cmaes_pendulum.py --out outputs/fig11 --runs 3 --horizons 10 50 --generations 100

Writes ``fig11.png`` and ``fig11.json`` (every curve's numbers and the settings) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FORMULATIONS: tuple[tuple[str, str], ...] = (  # (reward_mode, action_mode) of PendulumTrajectory
    ("cost", "torque"),
    ("cost", "target_angle"),
    ("reward", "torque"),
    ("reward", "target_angle"),
)


@dataclass
class Config:
    """Settings of one Fig. 11 reproduction."""

    out: str = "outputs/fig11"
    """Output folder."""
    horizons: list[int] = field(default_factory=lambda: [10, 50, 100])
    """Trajectory lengths T (one panel each)."""
    runs: int = 5
    """Independent CMA-ES runs per formulation and T (the paper: 10)."""
    generations: int = 250
    """Generations per run."""
    popsize: int = 100
    """CMA-ES population (the paper: 100)."""
    sigma0: float = 0.5
    """Initial CMA-ES step size."""
    x0_std: float = 0.5
    """Standard deviation of the random initial mean."""
    seed: int = 0
    """Base seed: run r of horizon T uses seed + 1000·T + r."""
    workers: int = 2
    """Worker processes."""


def run_one(reward_mode: str, action_mode: str, horizon: int, run: int, cfg: Config) -> dict:
    """One CMA-ES run; returns the per-generation distance of the best point so far to the optimum."""
    from landscape_gym.cmaes import run_cmaes
    from landscape_gym.objectives.pendulum import PendulumTrajectory

    f = PendulumTrajectory(horizon=horizon, action_mode=action_mode, reward_mode=reward_mode)
    seed = cfg.seed + 1000 * horizon + run
    x0 = np.random.default_rng(seed).normal(0.0, cfg.x0_std, f.dim)
    dist: list[float] = []
    mean_dist: list[float] = []

    def record(state) -> None:
        dist.append(float(np.linalg.norm(state.best_x - f.center)))
        mean_dist.append(float(np.linalg.norm(state.mean - f.center)))

    t0 = time.perf_counter()
    res = run_cmaes(f, sigma0=cfg.sigma0, popsize=cfg.popsize, seed=seed, x0=x0, max_generations=cfg.generations,
                    hooks=[record], progress=False)
    # pycma's own criteria (tolfun, ...) may end a converged run early: the best point then stays where it is.
    pad = cfg.generations - len(dist)
    dist += [dist[-1]] * pad
    mean_dist += [mean_dist[-1]] * pad
    return {"reward_mode": reward_mode, "action_mode": action_mode, "horizon": horizon, "run": run, "seed": seed,
            "distance": dist, "mean_distance": mean_dist, "fbest": res.fbest, "generations_run": res.generations,
            "stop": {k: str(v) for k, v in res.stop.items()}, "seconds": time.perf_counter() - t0,
            "initial_distance": float(np.linalg.norm(x0))}


def _worker_init() -> None:
    from landscape_gym.common.threads import pin_threads

    pin_threads(1)


COLORS = {("cost", "torque"): "#d62728", ("reward", "torque"): "#ff7f0e",
          ("cost", "target_angle"): "#1f4e9c", ("reward", "target_angle"): "#17becf"}
"""One colour per formulation: warm for torques, cool for target angles."""
LINESTYLES = {"cost": "-", "reward": "--"}
"""Cost minimization solid, reward maximization dashed."""
NAMES = {"cost": "cost minimization", "reward": "reward maximization", "torque": "torques",
         "target_angle": "target angles"}


def plot(results: dict, cfg: Config) -> Figure:
    """Fig. 11: one panel per horizon T, the mean distance over runs with its min–max band per formulation."""
    from matplotlib.ticker import MaxNLocator

    from landscape_gym.plotting import Band, new_figure, style_context
    from landscape_gym.plotting.style import fold_offset

    gens = np.arange(1, cfg.generations + 1)
    with style_context():
        fig = new_figure(max(3.3 * len(cfg.horizons) + 0.6, 7.6), 4.3)  # room for the legend and title
        axes = fig.subplots(1, len(cfg.horizons), squeeze=False, sharey=True)[0]
        for ax, horizon in zip(axes, cfg.horizons, strict=True):
            for kind, action in FORMULATIONS:
                band = Band.min_max(gens, np.asarray(results[f"{kind}/{action}/T{horizon}"]["distance"]))
                color = COLORS[kind, action]
                ax.fill_between(band.x, band.low, band.high, color=color, alpha=0.15, linewidth=0)
                ax.plot(band.x, band.center, color=color, ls=LINESTYLES[kind], lw=1.8,
                        zorder=3 if kind == "reward" else 2, label=f"{NAMES[kind]}, {NAMES[action]}")
            ax.set_yscale("log")
            ax.set_title(f"$T = {horizon}$ steps")
            ax.xaxis.set_major_locator(MaxNLocator(nbins=5, integer=True))
            ax.grid(True, which="major", alpha=0.3)
            fold_offset(ax.xaxis, "CMA-ES generation")
        axes[0].set_ylabel(r"distance to the optimum, $\|\mathbf{x}_{\mathrm{best}} - \mathbf{x}^*\|_2$")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=2, frameon=False,
                   title=f"mean of n = {cfg.runs} runs per curve; band: min–max over the runs")
        paper = "" if cfg.runs == 10 else " (the paper: 10 runs)"
        fig.suptitle(f"CMA-ES on the pendulum trajectory (Fig. 11, §8)\npopulation {cfg.popsize}, {cfg.runs} runs"
                     f"{paper}, {cfg.generations} generations")
        fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=Config.out)
    parser.add_argument("--full", action="store_true",
                        help="the paper's size: 10 runs, T = 10 50 100 200, 500 generations")
    parser.add_argument("--horizons", type=int, nargs="+")
    parser.add_argument("--runs", type=int)
    parser.add_argument("--generations", type=int)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args(argv)
    cfg = Config(out=args.out, workers=args.workers)
    if args.full:
        cfg.horizons, cfg.runs, cfg.generations = [10, 50, 100, 200], 10, 500
    cfg.horizons = args.horizons or cfg.horizons
    cfg.runs = args.runs or cfg.runs
    cfg.generations = args.generations or cfg.generations
    for name in ("runs", "generations", "workers"):
        if getattr(cfg, name) < 1:
            parser.error(f"`--{name}` should be >= 1. Received {getattr(cfg, name)}")
    if any(h < 1 for h in cfg.horizons):
        parser.error(f"`--horizons` should be >= 1. Received {cfg.horizons}")

    from tqdm.auto import tqdm

    from landscape_gym.grid.landscape import atomic_write_bytes
    from landscape_gym.plotting import save_figure

    tasks = [(kind, action, horizon, run) for horizon in cfg.horizons for kind, action in FORMULATIONS
             for run in range(cfg.runs)]
    runs: list[dict] = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=cfg.workers, initializer=_worker_init) as pool:
        futures = [pool.submit(run_one, *task, cfg) for task in tasks]
        for fut in tqdm(as_completed(futures), total=len(futures), desc="Fig. 11 CMA-ES runs", unit="run"):
            runs.append(fut.result())
    wall = time.perf_counter() - t0
    runs.sort(key=lambda r: (r["horizon"], r["reward_mode"], r["action_mode"], r["run"]))
    results = {}
    for horizon in cfg.horizons:
        for kind, action in FORMULATIONS:
            group = [r for r in runs if (r["horizon"], r["reward_mode"], r["action_mode"]) == (horizon, kind, action)]
            d = np.array([r["distance"] for r in group])
            results[f"{kind}/{action}/T{horizon}"] = {
                "distance": d.tolist(),
                "mean_distance_of_cma_mean": np.mean([r["mean_distance"] for r in group], axis=0).tolist(),
                "mean_distance": d.mean(axis=0).tolist(),
                "final_distance_mean": float(d[:, -1].mean()),
                "final_distance_per_run": d[:, -1].tolist(),
                "fbest_per_run": [r["fbest"] for r in group],
                "stop_per_run": [r["stop"] for r in group],
            }
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    save_figure(plot(results, cfg), out / "fig11.png")  # 200 dpi
    summary = {"config": asdict(cfg), "wall_seconds": wall, "results": results}
    atomic_write_bytes(out / "fig11.json", json.dumps(summary, indent=1).encode())
    print(f"{'T':>5} {'formulation':<28} {'final distance (mean of runs)':>30}")
    for horizon in cfg.horizons:
        for kind, action in FORMULATIONS:
            r = results[f"{kind}/{action}/T{horizon}"]
            print(f"{horizon:>5} {kind + ' / ' + action:<28} {r['final_distance_mean']:>30.3e}")
    print(f"wrote {out / 'fig11.png'} and {out / 'fig11.json'} in {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
