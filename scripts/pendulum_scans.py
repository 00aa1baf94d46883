"""Run the parameter scans of the findings table (docs/findings.md) and print its numbers.

    python scripts/pendulum_scans.py                       # ~1 min on one core
    python scripts/pendulum_scans.py --out outputs/pendulum_scans --fig11 outputs/pendulum_scans/fig11/fig11.json

Writes into ``--out``: ``scans.json`` (every scan's numbers, one key per scan of
:mod:`landscape_gym.studies.scans`; non-finite numbers are written as null, and an infinite κ is said so by
``share_infinite``), ``scan_policy_optimum.png`` (the P-controller's global optimum against the action-cost
weight w) and ``scan_alive_bonus.png`` (what the alive bonus does with termination). The Fig. 11 CMA-ES runs
are not repeated here: when ``--fig11`` names the ``fig11.json`` of ``scripts/fig11_cmaes_pendulum.py``, the
generation at which each formulation first gets within 1e-2 of the optimum is added under ``cmaes``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.atomic_files import atomic_write_bytes
from landscape_gym.common.threads import pin_threads
from landscape_gym.plotting import curve_figure, save_figure
from landscape_gym.studies import scans

WEIGHTS = tuple(float(w) for w in np.logspace(-2, 4, 25))
"""Action-cost weights w of the policy scans (four per decade)."""
BONUSES = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
"""Alive bonuses of the termination scans."""


def _clean(value: Any) -> Any:
    """``value`` with numpy scalars made plain and non-finite floats made None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_scans(fig11: Path | None) -> dict[str, Any]:
    """Every scan with its settings; the CMA-ES summary too when ``fig11`` exists."""
    jobs = {
        "kappa": lambda: scans.kappa_scan((10, 20, 30, 40, 50, 100, 200)),
        "policy_false_optimum": lambda: scans.policy_false_optimum_scan(WEIGHTS),
        "policy_false_optimum_reward": lambda: scans.policy_false_optimum_scan(WEIGHTS, (200,), reward_mode="reward"),
        "policy_false_optimum_reward_termination": lambda: scans.policy_false_optimum_scan(
            WEIGHTS, (200,), reward_mode="reward", termination=2.0),
        "policy_termination": lambda: scans.policy_termination_scan(WEIGHTS, BONUSES),
        "trajectory_multimodality": lambda: scans.trajectory_multimodality_scan(),
        "trajectory_termination": lambda: scans.trajectory_termination_scan(BONUSES),
        "reward_flatness": lambda: scans.reward_flatness_scan(),
        "kappa_2d": lambda: scans.kappa_2d_scan(),
        "multimodality": lambda: scans.multimodality_scan(),
    }
    out: dict[str, Any] = {"seconds": {}}
    for name, job in jobs.items():
        t0 = time.perf_counter()
        out[name] = job()
        out["seconds"][name] = round(time.perf_counter() - t0, 1)
        print(f"  {name}: {out['seconds'][name]} s", flush=True)
    if fig11 is not None and fig11.exists():
        doc = json.loads(fig11.read_text())
        out["cmaes"] = {"source": str(fig11), "config": doc["config"],
                        **scans.cmaes_first_to_distance(doc["results"], 1e-2)}
    return out


def plot(res: dict[str, Any], out: Path) -> None:
    """The two scan figures."""
    x = np.log10(WEIGHTS)
    fo, term = res["policy_false_optimum"], res["policy_termination"]
    curves = {f"no termination, $T$ = {T}": np.array([r["global_theta"] for r in fo[str(T)]["rows"]])
              for T in (100, 200, 400)}
    curves[rf"termination $|\alpha| > {term['termination']:g}$, $T$ = {term['horizon']}"] = np.array(
        [r["global_theta"] for r in term["by_w"]])
    save_figure(curve_figure(
        x, curves, xlabel=r"$\log_{10} w$ (action-cost weight)", ylabel=r"$\theta$ of the global optimum",
        title=r"P-controller: the global optimum against the action-cost weight $w$", panels=True),
        out / "scan_policy_optimum.png")
    bonuses = np.array([b for b in BONUSES if b > 0])
    traj = {r["bonus"]: r["rays_rising"] for r in res["trajectory_termination"]["cost_termination"]}
    pol = {r["bonus"]: 1.0 - r["global_terminates"]
           for r in term["by_bonus"][str(term["bonus_w"])]}
    save_figure(curve_figure(np.log10(bonuses), {
        "trajectory ($T$ = 100): share of rays out of the optimum that rise": np.array([traj[b] for b in bonuses]),
        f"policy ($T$ = 200, $w$ = {term['bonus_w']:g}): share of episodes that balance at the optimum":
            np.array([pol[b] for b in bonuses]),
    }, xlabel=r"$\log_{10}$ alive bonus", ylabel="share (1 = no pull toward early termination)",
        title=r"Termination $|\alpha| > 2$ with an alive bonus, cost objective"), out / "scan_alive_bonus.png")


def _fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.3g}" if isinstance(v, float) else str(v)


def report(res: dict[str, Any]) -> None:
    """Print the numbers the findings table quotes."""
    k = res["kappa"]
    for mode in ("torque", "target_angle"):
        print(f"kappa {mode}: " + ", ".join(f"T={T}: {_fmt(v)} (spline {_fmt(k[mode]['kappa_spline'][T])}, "
                                             f"diag {k[mode]['diagonal_share'][T]:.2f})"
                                             for T, v in k[mode]["kappa"].items()))
    for mode in ("torque", "target_angle"):
        ks = k[mode]["knots_scan"]
        print(f"knots scan {mode} T={ks['horizon']}: per-step {_fmt(ks['per_step'])}, " + ", ".join(
            f"K={n}: {_fmt(v)}" for n, v in ks["kappa"].items()) + f"; most knots better: {ks['max_knots_better']}")
    print(f"kappa reward/cost max deviation: {k['max_reward_cost_kappa_deviation']:.2g}; spline basis kappa "
          f"{ {T: round(v, 2) for T, v in k['spline_basis_kappa'].items()} }")
    fo = res["policy_false_optimum"]
    for T in ("50", "100", "200", "400"):
        print(f"P-controller T={T}: falling local minimum from w={_fmt(fo[T]['w_falling_minimum'])}, falling global "
              f"from w={_fmt(fo[T]['w_falling_global'])}, minima at w=1: {fo[T]['n_minima_at_w1']}")
    for key in ("policy_false_optimum_reward", "policy_false_optimum_reward_termination"):
        r = res[key]["200"]
        print(f"P-controller {key[21:]} T=200: falling local maximum from w={_fmt(r['w_falling_minimum'])}, falling "
              f"global from w={_fmt(r['w_falling_global'])}")
    t = res["policy_termination"]
    w1 = min(t["by_w"], key=lambda r: abs(math.log(r["w"])))
    jumps = ", ".join(f"w={_fmt(j['x'])} to {'balancing' if j['to'] else 'terminating'}" for j in t["w_jumps"])
    print(f"termination: global optimum changes at {jumps}; at w=1 best terminating "
          f"minimum θ={_fmt(w1['best_terminating_theta'])} ({_fmt(w1['best_terminating_value'])} vs global "
          f"{_fmt(w1['global_value'])}), {w1['n_terminating_minima']} terminating minima; bonus back to balancing at "
          f"w={t['bonus_w']:g}: {_fmt(t['bonus_back'])}")
    for w, rows in t["by_bonus"].items():
        print(f"  w={w}: terminating minima per bonus " + ", ".join(f"{r['bonus']:g}: {r['n_terminating_minima']}"
                                                                    for r in rows))
    tm = res["trajectory_multimodality"]
    print(f"trajectory slices without termination ({len(tm['seeds'])} seeds, extents {tm['extents']}): " + "; ".join(
        f"{key}: grid {[r['grid_optima'] for r in rows]} refined besides the center {[r['other_optima'] for r in rows]}"
        for key, rows in tm.items() if key.startswith(("cost_T", "reward_T"))))
    tt = res["trajectory_termination"]
    print(f"trajectory slices: cost {tt['cost']}, reward {tt['reward']}, reward+termination {tt['reward_termination']}")
    for r in tt["cost_termination"]:
        print(f"  cost+termination bonus {r['bonus']:g}: {r}")
    print(f"  bonus without optima besides the center {_fmt(tt['bonus_no_other_optima'])}, "
          f"all rays rise {_fmt(tt['bonus_all_rays_rise'])}")
    rf = res["reward_flatness"]
    for key in [k for k in rf if k.startswith(("cost_T", "reward_T"))]:
        print(f"flatness {key}: " + ", ".join(f"±{r['extent']:g}: flat {r['flat']['0.01']:.3f}/{r['flat']['0.1']:.3f}"
                                              f" convex {r['convex_share']:.2f}" for r in rf[key]))
    print(f"  extent where half the reward slice is flat: {rf['extent_half_flat']}")
    k2 = res["kappa_2d"]
    for e in ("eps=0", "eps=0.01"):
        print(f"kappa_2d {e}: " + ", ".join(f"{c}: {_fmt(v['median_kappa_2d'])} (max ratio {_fmt(v['max_ratio'])})"
                                           for c, v in k2[e].items()))
    print(f"  pendulum: {k2['pendulum']}")
    mm = res["multimodality"]
    print("multimodality (d = " + ", ".join(map(str, mm["dims"])) + "): " +
          "; ".join(f"{c}: {mm[c]}" for c in ("rastrigin_unit", "rastrigin_mean_length", "bimodal_origin",
                                               "bimodal_mode")))
    if "cmaes" in res:
        c = res["cmaes"]
        for T in [k for k in c if k.startswith("T")]:
            print(f"CMA-ES {T}: first below {c['threshold']:g}: {', '.join(c['first'][T]) or '-'}; " + ", ".join(
                f"{f}: gen {_fmt(r['generation'])} ({r['runs_below']}/{r['runs']} runs)" for f, r in c[T].items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="outputs/pendulum_scans", help="output folder (created)")
    parser.add_argument("--fig11", default="outputs/pendulum_scans/fig11/fig11.json",
                        help="fig11.json of scripts/fig11_cmaes_pendulum.py (skipped if missing)")
    args = parser.parse_args()
    pin_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = run_scans(Path(args.fig11) if args.fig11 else None)
    res["total_seconds"] = round(time.perf_counter() - t0, 1)
    atomic_write_bytes(out / "scans.json", json.dumps(_clean(res), indent=1, allow_nan=False).encode())
    plot(res, out)
    report(res)
    print(f"scans done in {res['total_seconds']} s; scans.json and figures in {out}/")


if __name__ == "__main__":
    main()
