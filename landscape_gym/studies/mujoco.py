"""The MuJoCo study of §9.4 (Fig. 17, 18, 22–25): a sweep folder's runs as plain data, its bands, table and figures.

A sweep of ``landscape-gym -m experiment=...`` (``fig17_humanoid``, ``fig18_scaling``, ``mujoco_landscapes``,
``mujoco_smoke``, ``mujoco_study_full``) writes one folder per run with ``summary.json``, ``curve.npz`` (best return
so far against simulated steps) and ``final_landscape.npz``. This module reads them back and aggregates:

- :class:`RunRecord` and :func:`load_sweep`: one record per finished training run of a sweep folder.
- :func:`method_label`: the method a run is ("sep-CMA-ES, actions", "CMA-ES, spline (4 knots/s)", "PPO", "SAC").
- :func:`normalized_bands`: per horizon (a panel), per method, the mean ± std over runs of the best return so far,
  normalized to [0, 1]. The paper normalizes per task over all runs and methods (§9.4, Fig. 18); here per env
  *and horizon*, over all runs and methods, because an episode's return grows with its length.
- :func:`progress_figure` (Fig. 17/18), :func:`landscape_grid` (Fig. 22–25: rows = method, columns = horizon),
  :func:`study_table` (the final numbers per env × method × horizon) and :func:`fig18_conclusion` (one
  sentence: does policy optimization's advantage grow with the horizon?).

Everything here is plain data in and out; the figures are drawn with :mod:`landscape_gym.plotting`.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from landscape_gym.plotting import Band, band_figure, landscape_grid_figure

__all__ = ["FIGURE_NUMBER", "NORMALIZATION_TEXT", "RunRecord", "advantage_grows", "best_so_far_on", "fig18_conclusion",
           "horizon_text", "landscape_grid", "load_sweep", "method_label", "normalized_bands", "policy_advantages",
           "progress_figure", "study_table"]

FIGURE_NUMBER: dict[str, int] = {"hopper": 22, "halfcheetah": 23, "walker2d": 24, "humanoid": 25}
"""The supplement's figure of each env's landscapes (Fig. 22–25)."""

NORMALIZATION_TEXT = "normalized to [0, 1] per env and horizon over all runs and methods"
"""How :func:`normalized_bands` normalizes (stated in the figure and the table)."""

MIN_GRID_WIDTH = 6.0
"""Width (inches) the panels of a landscape grid add up to at least (up to 4.2 in a panel): the title and the
legend need it when there are few horizons."""

VARIANT_NAMES: dict[str, str] = {"full": "CMA-ES", "sep": "sep-CMA-ES", "vkd": "VkD-CMA-ES"}
"""CMA-ES variants as methods are named."""


@dataclass(frozen=True)
class RunRecord:
    """One finished training run of a sweep: what ran, its progress curve and its final numbers."""

    env: str
    """Short env name ("humanoid")."""
    env_id: str
    """Gymnasium id ("Humanoid-v5")."""
    algo: str
    """Algorithm name ("cmaes", "ppo", "sac")."""
    method: str
    """The method as figures name it (:func:`method_label`)."""
    variant: str | None
    """CMA-ES variant ("full", "sep", "vkd"); None for SB3."""
    parameterization: str | None
    """CMA-ES parameterization ("actions", "spline"); None for SB3."""
    n_knots: int | None
    """Spline knots of the run; None without a spline."""
    knots_per_second: float | None
    """Knots per second of horizon the spline was configured with; None where ``n_knots`` was given."""
    horizon_s: float | None
    """Horizon in seconds (None: given in steps)."""
    horizon_steps: int
    """Horizon in control steps."""
    seed: int
    """The run's seed."""
    curve_steps: np.ndarray
    """Simulated steps of ``curve.npz``."""
    curve_best: np.ndarray
    """Best return so far at each of ``curve_steps``."""
    best_return: float
    """Final best return."""
    simulated_steps: int
    """Simulated steps used."""
    seconds: float
    """Wall seconds of the run."""
    folder: Path
    """The run's folder."""
    final_landscape: Path | None
    """``final_landscape.npz`` of the run; None where it has none."""
    blur: float | None = None
    """``landscape.blur`` of the run (grid cells of the figures' Gaussian blur)."""
    control_hz: float | None = None
    """``env.control_hz`` of the run."""

    @property
    def policy(self) -> bool:
        """Whether the method optimizes a policy (SB3) rather than a trajectory (CMA-ES)."""
        return self.algo != "cmaes"


def _label(algo: str, variant: str | None, parameterization: str | None, n_knots: int | None,
           knots_per_second: float | None) -> str:
    if algo != "cmaes":
        return algo.upper()
    name = VARIANT_NAMES.get(str(variant or "full"), f"CMA-ES ({variant})")
    if parameterization != "spline":
        return f"{name}, {parameterization or 'actions'}"
    knots = f"{knots_per_second:g} knots/s" if knots_per_second else f"{n_knots} knots"
    return f"{name}, spline ({knots})"


def method_label(record: Any) -> str:
    """The method of a run (a :class:`RunRecord` or anything with its fields): the CMA-ES variant and its
    parameterization ("sep-CMA-ES, actions", "CMA-ES, spline (4 knots/s)"), or the SB3 algorithm ("PPO")."""
    return _label(record.algo, getattr(record, "variant", None), getattr(record, "parameterization", None),
                  getattr(record, "n_knots", None), getattr(record, "knots_per_second", None))


def _run_config(folder: Path) -> dict[str, Any]:
    """The run's composed config (``.hydra/config.yaml``) as plain data; empty when there is none."""
    path = folder / ".hydra" / "config.yaml"
    if not path.exists():
        return {}
    import yaml  # PyYAML, which Hydra's OmegaConf needs; safe_load builds plain dicts and lists only

    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    return doc if isinstance(doc, dict) else {}


def _record(summary: dict[str, Any], folder: Path) -> RunRecord:
    """A :class:`RunRecord` from a run's ``summary.json`` and ``curve.npz``; what older summaries lack comes from
    the run's ``.hydra/config.yaml``."""
    cfg = _run_config(folder)
    algo_cfg, ls_cfg, env_cfg = cfg.get("algo", {}), cfg.get("landscape", {}), cfg.get("env", {})
    algo = str(summary["algo"])

    def cmaes_key(key: str) -> Any:
        return summary.get(key, algo_cfg.get(key)) if algo == "cmaes" else None

    variant, param = cmaes_key("variant"), cmaes_key("parameterization")
    n_knots, per_second = cmaes_key("n_knots"), cmaes_key("knots_per_second")
    with np.load(folder / "curve.npz") as z:
        steps, best = np.asarray(z["simulated_steps"], dtype=np.int64), np.asarray(z["best_return"], dtype=float)
    final = folder / "final_landscape.npz"
    return RunRecord(
        env=str(summary["env"]), env_id=str(summary["env_id"]), algo=algo,
        method=_label(algo, variant, param, n_knots, per_second), variant=variant, parameterization=param,
        n_knots=None if n_knots is None else int(n_knots),
        knots_per_second=None if per_second is None else float(per_second),
        horizon_s=None if summary.get("horizon_s") is None else float(summary["horizon_s"]),
        horizon_steps=int(summary["horizon_steps"]), seed=int(summary["seed"]), curve_steps=steps, curve_best=best,
        best_return=float(summary["best_return"]), simulated_steps=int(summary["simulated_steps"]),
        seconds=float(summary["seconds"]), folder=folder, final_landscape=final if final.exists() else None,
        blur=summary.get("blur", ls_cfg.get("blur")), control_hz=env_cfg.get("control_hz"))


def load_sweep(folder: str | Path) -> list[RunRecord]:
    """Every finished training run (``*/summary.json`` with ``"run": "train"`` and a ``curve.npz``) of a sweep
    folder, in folder order. ``ValueError`` (naming ``folder``) when there is none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"`folder` should be a sweep folder. Received {str(folder)!r}, which is no folder")
    records = []
    for path in sorted(folder.glob("*/summary.json")):
        summary = json.loads(path.read_text())
        if summary.get("run") == "train" and (path.parent / "curve.npz").exists():
            records.append(_record(summary, path.parent))
    if not records:
        raise ValueError(f"`folder` {str(folder)!r} holds no finished training run (*/summary.json with curve.npz)")
    return records


# -- grouping -------------------------------------------------------------------------------------------------
_POLICY_ORDER = ("PPO", "SAC", "A2C", "TD3", "DDPG")


def _method_order(records: Sequence[RunRecord]) -> list[str]:
    """The methods of ``records``: trajectory methods first (actions before splines), then the policy methods
    (PPO, SAC, A2C, TD3, DDPG, then any other)."""
    policy = {r.method for r in records if r.policy}

    def rank(m: str) -> tuple[int, int, str]:
        if m in policy:
            return 1, _POLICY_ORDER.index(m) if m in _POLICY_ORDER else len(_POLICY_ORDER), m
        return 0, int("spline" in m), m

    return sorted({r.method for r in records}, key=rank)


def _horizon_key(r: RunRecord) -> tuple[int, float]:
    return (0, r.horizon_s) if r.horizon_s is not None else (1, float(r.horizon_steps))


def horizon_text(r: RunRecord) -> str:
    """A run's horizon as panels are titled: "horizon 5 s" (or "horizon 100 steps")."""
    return f"horizon {r.horizon_s:g} s" if r.horizon_s is not None else f"horizon {r.horizon_steps} steps"


def _horizons(records: Sequence[RunRecord]) -> list[tuple[int, float]]:
    return sorted({_horizon_key(r) for r in records})


def _ranges(records: Sequence[RunRecord]) -> dict[tuple[str, tuple[int, float]], tuple[float, float]]:
    """The normalization range (lowest, highest finite return of any run's curve) per (env, horizon)."""
    lo: dict[Any, float] = defaultdict(lambda: math.inf)
    hi: dict[Any, float] = defaultdict(lambda: -math.inf)
    for r in records:
        values = np.append(r.curve_best, r.best_return)
        finite = values[np.isfinite(values)]
        if finite.size:
            key = (r.env, _horizon_key(r))
            lo[key], hi[key] = min(lo[key], float(finite.min())), max(hi[key], float(finite.max()))
    return {k: (lo[k], hi[k]) for k in lo}


def _normalize(values: np.ndarray, span: tuple[float, float]) -> np.ndarray:
    """``values`` mapped by ``span`` to [0, 1]; a span of one value maps it to 1 (every run reached it)."""
    lo, hi = span
    if not hi > lo:
        return np.where(np.isfinite(values), 1.0, np.nan)
    return (np.asarray(values, dtype=float) - lo) / (hi - lo)


def best_so_far_on(steps: np.ndarray, best: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The step function "best return so far" of a curve sampled on ``grid``: NaN before its first value and after
    its last step."""
    idx = np.searchsorted(steps, grid, side="right") - 1
    out = np.where(idx >= 0, best[np.clip(idx, 0, None)], np.nan)
    return np.where(grid <= steps[-1], out, np.nan)


def normalized_bands(records: Sequence[RunRecord], grid_points: int = 200) -> dict[str, dict[str, Band]]:
    """``{horizon panel: {method: Band}}``: the normalized best return so far against simulated steps, mean ± std
    over the runs (seeds and envs) of each method, on ``grid_points`` steps from 0 to the panel's longest run.

    Returns are normalized to [0, 1] per env and horizon over all runs and methods (:data:`NORMALIZATION_TEXT`).
    """
    from landscape_gym.common.validation import check_int

    grid_points = check_int(grid_points, "grid_points", low=2)
    ranges = _ranges(records)
    panels: dict[str, dict[str, Band]] = {}
    for h in _horizons(records):
        mine = [r for r in records if _horizon_key(r) == h]
        grid = np.linspace(0.0, float(max(int(r.curve_steps[-1]) for r in mine)), grid_points)
        bands = {}
        for method in _method_order(mine):
            runs = [_normalize(best_so_far_on(r.curve_steps, r.curve_best, grid), ranges[r.env, h])
                    if (r.env, h) in ranges else np.full(grid_points, np.nan) for r in mine if r.method == method]
            bands[method] = Band.mean_std(grid, np.asarray(runs))
        panels[horizon_text(mine[0])] = bands
    return panels


# -- figures --------------------------------------------------------------------------------------------------
def _envs_text(records: Sequence[RunRecord]) -> str:
    ids = sorted({r.env_id for r in records})
    hz = sorted({r.control_hz for r in records if r.control_hz})
    return ", ".join(ids) + (f" at {hz[0]:g} Hz" if len(hz) == 1 else "")


def progress_figure(records: Sequence[RunRecord], title: str | None = None) -> Figure:
    """Fig. 17/18: the best return so far against simulated steps, one panel per horizon, one line (mean) and band
    (± std over runs) per method, normalized per env and horizon (the title says so)."""
    seeds = sorted({r.seed for r in records})
    runs = f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''}"
    head = title or f"Best return so far vs simulated steps\n{_envs_text(records)}, {runs}"
    return band_figure(normalized_bands(records), xlabel="simulated steps", ylabel="normalized best return",
                       title=f"{head}\n{NORMALIZATION_TEXT}", band_text="mean ± std over runs", ylim=(-0.05, 1.08))


def _center_text(records: Sequence[RunRecord]) -> str:
    """The legend's name of the panels' centers: the optimum CMA-ES found, the policy SB3 trained."""
    policy = [m for m in _method_order(records) if m in {r.method for r in records if r.policy}]
    parts = (["optimum found (CMA-ES)"] if any(not r.policy for r in records) else []) + \
        ([f"trained policy ({', '.join(policy)})"] if policy else [])
    return " / ".join(parts)


def _final_slice(r: RunRecord, center: str) -> Any:
    """The run's final landscape, blurred as its ``landscape.blur`` says, its center named ``center`` (the grid's
    one legend names the centers of every row: "optimum found (CMA-ES) / trained policy (PPO)")."""
    from landscape_gym.grid.landscape import load_landscape

    ls = load_landscape(r.final_landscape)
    ls = ls.blurred(r.blur) if r.blur else ls
    ls.metadata["center"] = center
    return ls


def landscape_grid(records: Sequence[RunRecord], env: str, scale: str = "linear") -> Figure:
    """Fig. 22–25: rows = method, columns = horizon, the final landscape of each method's first seed (lowest seed
    with a final landscape) around the optimum found (CMA-ES) or the trained policy (SB3), blurred as each run's
    ``landscape.blur`` says; each panel its own colour scale (returns differ per horizon and method)."""
    mine = [r for r in records if r.env == env]
    if not mine:
        raise ValueError(f"`env` should be one of {sorted({r.env for r in records})}. Received {env!r}")
    methods, horizons, center = _method_order(mine), _horizons(mine), _center_text(mine)
    rows, titles, seeds = [], [], set()
    for method in methods:
        row, row_titles = [], []
        for h in horizons:
            runs = sorted((r for r in mine if r.method == method and _horizon_key(r) == h and r.final_landscape),
                          key=lambda r: r.seed)
            row.append(_final_slice(runs[0], center) if runs else None)
            row_titles.append(f"d = {row[-1].plane.dim:,}" if runs else None)
            seeds.update(r.seed for r in runs[:1])
        if row[0] is None and any(row):  # the row's label goes with its first panel: name the method in a title
            k = next(j for j, ls in enumerate(row) if ls is not None)
            row_titles[k] = f"{method}: {row_titles[k]}"
        rows.append(row)
        titles.append(row_titles)
    cols = [horizon_text(next(r for r in mine if _horizon_key(r) == h)) for h in horizons]
    blurs = sorted({r.blur for r in mine if r.blur})
    blur = f"blurred (σ = {blurs[0]:g} cell{'s' if blurs[0] != 1 else ''}); " if len(blurs) == 1 else ""
    seed_text = f"seed {min(seeds)}" if len(seeds) == 1 else "the first seed of each"
    title = (f"{_envs_text(mine)}: final landscapes, {seed_text}\nrows: method; columns: horizon; d: parameters\n"
             f"{blur}each panel its own colour scale")
    # One or two horizons: larger panels, so that the title and the legend fit.
    panel = max(2.7, min(4.2, MIN_GRID_WIDTH / len(horizons)))
    return landscape_grid_figure(rows, row_labels=methods, col_labels=cols, titles=titles, title=title,
                                 scale=scale, share_color=False, center=center, panel=panel)


# -- numbers --------------------------------------------------------------------------------------------------
def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    return float(np.mean(v)), float(np.std(v))


def study_table(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """One row per env × method × horizon: whether the method optimizes a policy, runs, the final best return (raw
    and normalized per env and horizon) as mean and std over the runs, wall seconds (mean per run, total) and
    simulated steps (mean per run)."""
    ranges = _ranges(records)
    groups: dict[tuple[str, str, tuple[int, float]], list[RunRecord]] = defaultdict(list)
    for r in records:
        groups[r.env, r.method, _horizon_key(r)].append(r)
    order = {m: i for i, m in enumerate(_method_order(records))}
    table = []
    for (env, method, h), runs in sorted(groups.items(), key=lambda kv: (kv[0][0], order[kv[0][1]], kv[0][2])):
        raw = [r.best_return for r in runs]
        norm = [float(_normalize(np.asarray([r.best_return]), ranges[env, h])[0]) if (env, h) in ranges
                else math.nan for r in runs]
        (raw_mean, raw_std), (norm_mean, norm_std) = _mean_std(raw), _mean_std(norm)
        table.append({"env": env, "env_id": runs[0].env_id, "method": method, "policy": runs[0].policy,
                      "horizon": horizon_text(runs[0]),
                      "horizon_s": runs[0].horizon_s, "horizon_steps": runs[0].horizon_steps, "runs": len(runs),
                      "best_return_mean": raw_mean, "best_return_std": raw_std,
                      "normalized_mean": norm_mean, "normalized_std": norm_std,
                      "seconds_mean": float(np.mean([r.seconds for r in runs])),
                      "seconds_total": float(sum(r.seconds for r in runs)),
                      "simulated_steps_mean": float(np.mean([r.simulated_steps for r in runs]))})
    return table


def _per_horizon_means(records: Sequence[RunRecord]) -> list[tuple[str, dict[str, float]]]:
    """Per horizon (sorted): each method's mean normalized final best over its runs (every env)."""
    ranges = _ranges(records)
    out = []
    for h in _horizons(records):
        mine = [r for r in records if _horizon_key(r) == h and (r.env, h) in ranges]
        if not mine:
            continue
        means = {}
        for m in _method_order(mine):
            values = [_normalize(np.asarray([r.best_return]), ranges[r.env, h])[0] for r in mine if r.method == m]
            if np.isfinite(values).any():  # a run whose budget fit no CMA-ES generation has no value
                means[m] = float(np.nanmean(values))
        out.append((horizon_text(mine[0]).removeprefix("horizon "), means))
    return out


def policy_advantages(records: Sequence[RunRecord]) -> list[tuple[str, float]]:
    """Per horizon (sorted) that has both kinds: policy optimization's advantage, its best method's mean normalized
    final best return minus the best trajectory method's (``("5 s", 0.88)``)."""
    policy = {r.method for r in records if r.policy}
    return [(h, max(v for m, v in ms.items() if m in policy) - max(v for m, v in ms.items() if m not in policy))
            for h, ms in _per_horizon_means(records)
            if any(m in policy for m in ms) and any(m not in policy for m in ms)]


def advantage_grows(advantages: Sequence[tuple[str, float]]) -> bool:
    """Whether policy optimization's advantage rises from every horizon to the next (at least two horizons)."""
    return len(advantages) >= 2 and all(b[1] > a[1] for a, b in zip(advantages, advantages[1:], strict=False))


def fig18_conclusion(records: Sequence[RunRecord]) -> str:
    """One sentence: per horizon, each method's mean normalized final best return, and whether policy
    optimization's advantage (:func:`policy_advantages`) grows with the horizon (:func:`advantage_grows`)."""
    per_h = _per_horizon_means(records)
    means = "; ".join(f"{h}: " + ", ".join(f"{m} {v:.2f}" for m, v in ms.items()) for h, ms in per_h)
    advantages = policy_advantages(records)
    head = f"Mean normalized final best return ({NORMALIZATION_TEXT}) per horizon — {means}"
    if len(advantages) < 2:
        return f"{head}; fewer than two horizons have both a policy and a trajectory method, so no trend is computed."
    diffs = ", ".join(f"{a:+.2f} at {h}" for h, a in advantages)
    verdict = "grows with the horizon" if advantage_grows(advantages) else "does not grow steadily with the horizon"
    return (f"{head}; policy optimization's advantage (best policy method minus best trajectory method) is {diffs}: "
            f"it {verdict}.")
