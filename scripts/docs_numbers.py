"""Write the numbers of docs/findings.md and docs/gallery.md from the result files in docs/data/.

    python scripts/docs_numbers.py                         # rewrite the generated blocks of the two pages
    python scripts/docs_numbers.py --check                 # exit 1 (and show the diff) if a page is out of date
    python scripts/docs_numbers.py --import-data outputs/gallery   # copy fresh results into docs/data/ first

Every number these pages quote from the pendulum study, the parameter scans, Fig. 11 or the MuJoCo sweeps (Fig.
17, 18) is written here, from the committed data, into a block between two marker comments::

    <!-- docs-numbers:begin NAME -->
    ...generated text...
    <!-- docs-numbers:end NAME -->

Edit the text of a block in :data:`BLOCKS` (one function per block), never between the markers: the next run
overwrites it, and ``tests/test_docs_numbers.py`` fails while a page differs from what this script writes. The
gallery page itself is written by ``scripts/gallery.py``; a gallery block whose markers are missing is inserted
under its figure's caption, so ``python scripts/gallery.py --page-only && python scripts/docs_numbers.py`` gives
the committed page.

The data (docs/data/, each file well under 1 MB):

- ``summary.json``: ``scripts/pendulum_study.py --out DIR`` (``DIR/summary.json``);
- ``scans.json``: ``scripts/pendulum_scans.py --out DIR --fig11 FIG11`` (``DIR/scans.json``);
- ``fig11.json``: ``scripts/fig11_cmaes_pendulum.py --runs 3 --generations 400 --horizons 10 50 100``, its
  per-generation distances rounded to :data:`FIG11_DIGITS` significant digits (the file is 0.6 MB as written);
- ``fig18_scaling.json``, ``fig17_humanoid.json``: the MuJoCo sweeps' ``study_summary.json``
  (``landscape-gym -m experiment=fig18_scaling``, then ``scripts/aggregate_mujoco_study.py``; the same for
  ``fig17_humanoid``).

``--import-data DIR`` reads them from ``DIR/pendulum_study``, ``DIR/pendulum_scans``, ``DIR/fig11``,
``DIR/fig18_scaling`` and ``DIR/fig17_humanoid`` (the layout of ``make gallery``) and refuses a file that holds an
absolute path.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import re
import sys
import textwrap
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"
PAGES = {"findings": ROOT / "docs" / "findings.md", "gallery": ROOT / "docs" / "gallery.md"}
SOURCES = {"summary.json": "pendulum_study/summary.json", "scans.json": "pendulum_scans/scans.json",
           "fig11.json": "fig11/fig11.json", "fig18_scaling.json": "fig18_scaling/study_summary.json",
           "fig17_humanoid.json": "fig17_humanoid/study_summary.json"}
"""Data file in docs/data/ -> where ``make gallery`` writes it under outputs/gallery/."""
FIG11_DIGITS = 6
"""Significant digits kept of Fig. 11's per-generation distances in docs/data/fig11.json."""
MAX_BYTES = 1_000_000
"""Each data file stays under 1 MB."""
BEGIN = "<!-- docs-numbers:begin {} -->"
END = "<!-- docs-numbers:end {} -->"


# ---------------------------------------------------------------------------------------------------- formatting


MINUS = "\u2212"
"""The docs write negative numbers with a minus sign, not a hyphen."""


def num(x: float | None, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits: plain from 1e-3 to 1e3, else as ``3.34e3`` (no ``+``, no zeros)."""
    if x is None or not math.isfinite(x):
        return "∞" if x is not None and x > 0 else "n/a"
    if x != 0 and (abs(x) >= 1e3 or abs(x) < 1e-3):
        mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
        mantissa = mantissa.rstrip("0").rstrip(".") if "." in mantissa else mantissa
        text = f"{mantissa}e{int(exponent)}"
    else:
        text = f"{x:.{digits}g}"
        if "e" in text:  # %g writes 599 to one digit as 6e+02
            text = f"{float(text):.0f}"
    return MINUS + text[1:] if text.startswith("-") else text


def fixed(x: float, decimals: int = 2) -> str:
    """``x`` with ``decimals`` decimals."""
    text = f"{x:.{decimals}f}"
    return MINUS + text[1:] if text.startswith("-") else text


def pct(share: float, decimals: int = 0) -> str:
    """A share 0–1 as a percent."""
    return f"{100 * share:.{decimals}f} %"


def ints(values: Iterable[float]) -> str:
    """Whole numbers (medians may be halves) joined by commas: ``1.5`` stays ``1.5``."""
    return ", ".join(f"{v:g}" for v in values)


def joined(values: Iterable[float], digits: int = 3) -> str:
    return ", ".join(num(v, digits) for v in values)


def paragraph(text: str, width: int = 120) -> str:
    """``text`` as one Markdown paragraph filled to ``width`` columns (line breaks in ``text`` are spaces); an
    equation such as ``T = 20`` stays on one line."""
    glue = "\x00"
    text = re.sub(r"(?<=\S) ([=≈≤<>→]) (?=\S)", rf"{glue}\1{glue}", " ".join(text.split()))
    return textwrap.fill(text, width, break_long_words=False, break_on_hyphens=False).replace(glue, " ")


def get(doc: dict[str, Any], *path: str | int) -> Any:
    """``doc[path[0]][path[1]]...`` with a clear error naming the missing key."""
    node: Any = doc
    for i, key in enumerate(path):
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError) as err:
            raise KeyError(f"`{'.'.join(map(str, path[: i + 1]))}` is not in the data") from err
    return node


# ---------------------------------------------------------------------------------------------------- data


def load_data(folder: Path = DATA) -> dict[str, dict[str, Any]]:
    """``{"summary": ..., "scans": ..., "fig11": ..., "fig18_scaling": ..., "fig17_humanoid": ...}`` from
    ``folder``."""
    out = {}
    for name in SOURCES:
        path = folder / name
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: run `python scripts/docs_numbers.py --import-data DIR` "
                                    "after `make gallery` (or the scripts and sweeps it names)")
        out[name.removesuffix(".json")] = json.loads(path.read_text())
    return out


def absolute_paths(value: Any, where: str = "") -> list[str]:
    """Every string in ``value`` that looks like an absolute file path, as ``key.path: value``."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in absolute_paths(v, f"{where}.{k}" if where else str(k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in absolute_paths(v, f"{where}[{i}]")]
    if isinstance(value, str) and re.match(r"^(/|[A-Za-z]:\\|~/)", value):
        return [f"{where}: {value}"]
    return []


def _round(value: Any, digits: int) -> Any:
    if isinstance(value, float) and math.isfinite(value) and value != 0:
        return float(f"{value:.{digits - 1}e}")
    if isinstance(value, list):
        return [_round(v, digits) for v in value]
    if isinstance(value, dict):
        return {k: _round(v, digits) for k, v in value.items()}
    return value


def import_data(source: Path, folder: Path = DATA) -> list[Path]:
    """Copy the result files of :data:`SOURCES` from ``source`` (the ``outputs/gallery`` layout) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, rel in SOURCES.items():
        src = source / rel
        if not src.is_file():
            raise FileNotFoundError(f"`--import-data`: {src} is missing (the step that writes it has not run)")
        doc = json.loads(src.read_text())
        bad = absolute_paths(doc)
        if bad:
            raise ValueError(f"`--import-data`: {src} holds absolute paths, which are machine-specific: "
                             + "; ".join(bad))
        if name == "fig11.json":
            doc["results"] = _round(doc["results"], FIG11_DIGITS)
            text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
        else:
            text = json.dumps(doc, indent=1, allow_nan=False)
        if len(text.encode()) > MAX_BYTES:
            raise ValueError(f"`--import-data`: {name} would take {len(text.encode())} bytes, over {MAX_BYTES}")
        (folder / name).write_text(text + "\n")
        written.append(folder / name)
    return written


# ---------------------------------------------------------------------------------------------------- MuJoCo

FIG18_LINK = "[fig18_scaling.json](data/fig18_scaling.json)"
FIG17_LINK = "[fig17_humanoid.json](data/fig17_humanoid.json)"
HOPPER_ACTUATORS = 3
"""Hopper-v5's action dimension: sep-CMA-ES optimizes this many numbers per control step."""


def _mujoco_table(doc: dict[str, Any]) -> tuple[list[float], list[str], dict[tuple[str, float], dict[str, Any]]]:
    """The horizons (s), the methods (in the table's order) and the rows by (method, horizon) of a sweep."""
    rows = {(r["method"], float(r["horizon_s"])): r for r in get(doc, "table")}
    methods = list(dict.fromkeys(r["method"] for r in doc["table"]))
    return sorted({h for _, h in rows}), methods, rows


def _methods(doc: dict[str, Any], policy: bool) -> list[str]:
    """The sweep's methods that optimize a policy (``policy``) or a trajectory, in the table's order (the table's
    ``policy`` flag: ``RunRecord.policy``)."""
    return list(dict.fromkeys(r["method"] for r in get(doc, "table") if bool(r["policy"]) == policy))


def _advantages(doc: dict[str, Any]) -> dict[float, float]:
    """Per horizon (s): policy optimization's advantage as the sweep's summary has it
    (``landscape_gym.studies.mujoco.policy_advantages``)."""
    return {float(a["horizon"].removesuffix(" s")): float(a["advantage"]) for a in get(doc, "advantages")}


def _same_runs(doc: dict[str, Any], method: str, h1: float, h2: float) -> bool:
    """Whether every seed of ``method`` reached the same best return at horizons ``h1`` and ``h2`` (no episode
    lasted the shorter horizon, so the runs are the same run step for step)."""
    best = {(r["horizon_s"], r["seed"]): r["best_return"] for r in get(doc, "runs") if r["method"] == method}
    seeds = {seed for _, seed in best}
    return bool(seeds) and all(best.get((h1, sd)) == best.get((h2, sd)) is not None for sd in seeds)


def _by_horizon(rows: dict[tuple[str, float], dict[str, Any]], methods: Sequence[str], horizons: Sequence[float],
                key: str, fmt: Callable[[float], str]) -> str:
    """``a / b / c at 1 s, ...``: each method's ``key`` per horizon."""
    return ", ".join(" / ".join(fmt(rows[m, h][key]) for m in methods) + f" at {num(h)} s" for h in horizons)


def _reproduces(doc: dict[str, Any]) -> bool:
    """The claim of Fig. 18 at a sweep's scale: policy optimization's advantage grows with the horizon and is
    positive at the longest one."""
    adv = _advantages(doc)
    return bool(get(doc, "advantage_grows")) and bool(adv) and adv[max(adv)] > 0


def findings_mujoco_table(d: dict[str, dict[str, Any]]) -> str:
    """The two MuJoCo rows of the findings table (Fig. 18 and 17)."""
    f18, f17 = d["fig18_scaling"], d["fig17_humanoid"]
    h18, m18, r18 = _mujoco_table(f18)
    h17, m17, r17 = _mujoco_table(f17)
    a18, a17 = _advantages(f18), _advantages(f17)
    seeds18, seeds17 = max(r["runs"] for r in f18["table"]), max(r["runs"] for r in f17["table"])
    raw, spline = next(m for m in m17 if "actions" in m), next(m for m in m17 if "spline" in m)
    splines_lower = [r17[spline, h]["best_return_mean"] < r17[raw, h]["best_return_mean"] for h in h17]
    policy_long = a17[max(a17)] > 0
    verdict17 = ("reproduced" if policy_long and all(splines_lower) else
                 "partly" if policy_long or any(splines_lower) else "not reproduced")
    splines_text = ("splines give lower best returns than raw actions at every horizon" if all(splines_lower) else
                    "splines beat raw actions at every horizon" if not any(splines_lower) else
                    "splines lower than raw actions at " + ", ".join(
                        f"{num(h)} s" for h, low in zip(h17, splines_lower, strict=True) if low))
    grows = bool(f18["advantage_grows"])
    return "\n".join([
        "| claim (paper) | verdict | numbers | figure | settings that matter |",
        "|---|---|---|---|---|",
        "| Policy optimization scales better with the horizon than trajectory optimization (§9.4, Fig. 18) | "
        f"{'reproduced (one env, 300k steps)' if _reproduces(f18) else 'not reproduced at this scale'} | Hopper-v5, "
        f"final best return normalized to [0, 1] per env and horizon over all runs and methods, mean of {seeds18} "
        f"seeds, {' vs '.join(m18)}: {_by_horizon(r18, m18, h18, 'normalized_mean', fixed).replace(' / ', ' vs ')} "
        f"(raw: {_by_horizon(r18, m18, h18, 'best_return_mean', num).replace(' / ', ' vs ')}); policy optimization's "
        f"advantage {' → '.join(_signed_fixed(a) for a in a18.values())}, "
        f"{'growing' if grows else 'not growing steadily'} with the horizon ({FIG18_LINK}) | fig18_best_return.png, "
        "fig22_landscapes_hopper.png | `experiment=fig18_scaling`: 300k simulated steps per run for both methods (the "
        f"paper does not give Fig. 18's budget), {seeds18} seeds (the paper: 10), one env (4), horizons "
        f"{', '.join(num(h) for h in h18)} s (the paper adds 10 s), returns normalized per horizon (the paper "
        "normalizes per task over all its runs), sep-CMA-ES on raw actions with σ₀ = 0.5 (the paper: CMA-ES), PPO "
        "only (the paper adds SAC), SB3 PPO defaults, fixed initial state, 20 Hz (as the paper) |",
        "| Policy optimization beats trajectory optimization on a humanoid for long horizons; splines give slightly "
        f"lower rewards than raw actions (§9.4, Fig. 17) | {verdict17} | Humanoid-v5, 100k simulated steps per run, "
        f"normalized final best return (per horizon over all runs and methods, mean of {seeds17} seeds), "
        f"{' / '.join(m17)}: {_by_horizon(r17, m17, h17, 'normalized_mean', fixed)} (raw best returns at "
        f"{num(h17[-1])} s: {' / '.join(num(r17[m, h17[-1]]['best_return_mean']) for m in m17)}); policy "
        f"optimization's advantage {', '.join(_signed_fixed(a) for a in a17.values())}; {splines_text} "
        f"({FIG17_LINK}) | fig17_best_return.png, fig25_landscapes_humanoid.png (from the Fig. 17 runs) | "
        "`experiment=fig17_humanoid`: MuJoCo's Humanoid-v5 at 20 Hz (the paper: the Unity ML-Agents humanoid at 15 "
        "actions per second), sep-CMA-ES with σ₀ = 0.5 (the paper: LM-MA-ES), horizons "
        f"{', '.join(num(h) for h in h17)} s (the paper: 1, 3, 5, 10 s), 100k simulated steps per run (the paper: "
        f"5M), {seeds17} seeds (the paper: 5), returns normalized per horizon (the paper's Fig. 17 shows raw "
        "rewards; raw values in the numbers column), 4 knots per second, SB3 PPO defaults, fixed initial state |",
    ])


def _signed_fixed(x: float) -> str:
    return ("+" if x >= 0 else "") + fixed(x)


def _rises(values: Sequence[float]) -> bool:
    return all(b > a for a, b in zip(values, values[1:], strict=False))


def findings_fig18(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph of the section "Policy against trajectory optimization as the horizon grows"."""
    doc = d["fig18_scaling"]
    horizons, _, rows = _mujoco_table(doc)
    traj_row, pol = _methods(doc, policy=False)[0], _methods(doc, policy=True)[0]
    traj = traj_row.split(",")[0]  # "sep-CMA-ES, actions" -> "sep-CMA-ES" in the prose; the rows keep the label
    first, later = horizons[0], horizons[1:]
    adv = _advantages(doc)
    falls_back = all(rows[traj_row, h]["best_return_mean"] < rows[traj_row, first]["best_return_mean"] for h in later)
    pol_best = [rows[pol, h]["best_return_mean"] for h in horizons]
    pol_text = ", ".join(f"{num(v)} at {num(h)} s" for v, h in zip(pol_best, horizons, strict=True))
    gaps = ", ".join(f"{_signed_fixed(a)} at {num(h)} s" for h, a in adv.items())
    dims = ", ".join(f"{rows[traj_row, h]['horizon_steps'] * HOPPER_ACTUATORS:,}" for h in horizons)
    seeds = max(r["runs"] for r in doc["table"])
    return paragraph(
        f"`experiment=fig18_scaling` gives each of {traj} (on the raw action sequence: {dims} parameters) and {pol} "
        f"300,000 simulated steps on Hopper-v5 from its fixed initial state, for horizons of "
        f"{', '.join(num(h) for h in horizons)} s, {seeds} seeds each. At {num(first)} s "
        f"{'trajectory optimization wins' if adv[first] < 0 else pol + ' already leads'} (normalized "
        f"{fixed(rows[traj_row, first]['normalized_mean'])} against {pol}'s "
        f"{fixed(rows[pol, first]['normalized_mean'])}). At {' and '.join(num(h) + ' s' for h in later)} {traj} "
        f"reaches best returns of {' and '.join(num(rows[traj_row, h]['best_return_mean']) for h in later)}"
        + (f", lower than the {num(rows[traj_row, first]['best_return_mean'])} it reached within {num(first)} s: with "
           "more parameters it does not find the first second's motion again within the budget" if falls_back else "")
        + (f", while {pol}'s grow with the episode ({pol_text}). " if _rises(pol_best)
           else f"; {pol}'s best returns are {pol_text}. ")
        + f"Policy optimization's advantage in normalized return is {gaps}: "
        + ("it grows with the horizon, and the paper's claim holds at this scale; with " if _reproduces(doc)
           else "the paper's claim is not shown at this scale; with ")
        + f"{seeds} seeds, one env and 6 % of the paper's budget, the sizes of the gaps are indicative only. The runs "
        f"took {num(doc['run_seconds_total'] / 60, 2)} minutes of run time in all ({FIG18_LINK})."
    )


def _fig17_lead(doc: dict[str, Any], horizons: Sequence[float], rows: dict[tuple[str, float], dict[str, Any]],
                pol: str) -> str:
    """The sentences of the Fig. 17 paragraph on policy optimization's lead over the horizons."""
    adv = _advantages(doc)
    best_traj = {h: max(rows[m, h]["normalized_mean"] for m in _methods(doc, policy=False)) for h in horizons}
    lead_from = next((h for h in horizons if all(adv[k] > 0 for k in horizons if k >= h)), None)
    text = (f"{pol} leads from {num(lead_from)} s on ({fixed(rows[pol, lead_from]['normalized_mean'])} against "
            f"{fixed(best_traj[lead_from])} for the best trajectory method), as in the paper. "
            if lead_from is not None else f"{pol} does not lead at the longest horizon, unlike the paper. ")
    short, long = horizons[-2:]
    if _same_runs(doc, pol, short, long):
        run = rows[pol, long]
        text += (f"The {num(short)} s and {num(long)} s {pol} runs are the same run step for step (best return "
                 f"{num(run['best_return_mean'], 4)} ± {num(run['best_return_std'], 2)} in both): none of their "
                 f"episodes lasted {num(short)} s, so the horizon never bound")
        text += (f", and the lead cannot grow from {num(short)} to {num(long)} s "
                 f"({_signed_fixed(adv[short])} → {_signed_fixed(adv[long])}); seeing the paper's widening gap needs "
                 "the budget in which a policy stays up that long. " if adv[long] <= adv[short] else
                 f"; the lead still changes ({_signed_fixed(adv[short])} → {_signed_fixed(adv[long])}) because the "
                 "trajectory methods' returns do. ")
    return text


def findings_fig17(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph of the section "The humanoid"."""
    doc = d["fig17_humanoid"]
    horizons, methods, rows = _mujoco_table(doc)
    raw, spline = next(m for m in methods if "actions" in m), next(m for m in methods if "spline" in m)
    pol = _methods(doc, policy=True)[0]
    splines_win = [rows[spline, h]["best_return_mean"] > rows[raw, h]["best_return_mean"] for h in horizons]
    text = (
        "`experiment=fig17_humanoid` runs sep-CMA-ES on the raw action sequence, sep-CMA-ES on Catmull-Rom knots, 4 "
        f"per second, and {pol} on Humanoid-v5 for {', '.join(num(h) for h in horizons)} s, 100,000 simulated steps "
        f"each, {max(r['runs'] for r in doc['table'])} seeds. " + _fig17_lead(doc, horizons, rows, pol)
    )
    if all(splines_win):
        text += ("Unlike the paper, splines beat raw actions at every horizon ("
                 f"{' / '.join(fixed(rows[spline, h]['normalized_mean']) for h in horizons)} against "
                 f"{' / '.join(fixed(rows[raw, h]['normalized_mean']) for h in horizons)}): with a fixed budget of "
                 "simulated steps, 4 knots a second cut the dimension four- to fivefold. ")
    elif not any(splines_win):
        text += "As in the paper, splines give lower best returns than raw actions at every horizon. "
    else:
        text += ("Splines beat raw actions at " + ", ".join(f"{num(h)} s" for h, w in zip(horizons, splines_win,
                 strict=True) if w) + " and lose at the others. ")
    text += f"The runs took {num(doc['run_seconds_total'] / 60, 2)} minutes of run time in all ({FIG17_LINK})."
    return paragraph(text)


# ---------------------------------------------------------------------------------------------------- blocks

HORIZONS = ("10", "20", "30", "40", "50", "100", "200")
"""The horizons of the κ scan."""
HORIZONS_LONG = ("100", "200", "400")
"""The horizons at which the P-controller's falling optimum appears."""


def _rel_error(estimate: float, exact: float) -> float:
    return abs(estimate / exact - 1.0)


def _lanczos(summary: dict[str, Any]) -> dict[str, Any]:
    """The worst relative κ errors of Lanczos against the dense Hessian, and the call counts."""
    kl = get(summary, "kappa_lanczos")
    rows = [(mode, T, r) for mode in ("torque", "target_angle") for T, r in kl[mode].items()]
    err = {kind: max(rows, key=lambda m, kind=kind: _rel_error(m[2][f"lanczos_{kind}"], m[2]["dense"]))
           for kind in ("autograd", "fd")}
    return {
        "rows": rows,
        "worst": {kind: (mode, T, _rel_error(r[f"lanczos_{kind}"], r["dense"])) for kind, (mode, T, r) in err.items()},
        "target_angle_worst": max(max(_rel_error(r[f"lanczos_{k}"], r["dense"]) for k in ("autograd", "fd"))
                                  for mode, _, r in rows if mode == "target_angle"),
        "all_resolved": all(r["resolved_autograd"] and r["resolved_fd"] for _, _, r in rows),
        "n_estimates": 2 * len(rows),
    }


def findings_table(d: dict[str, dict[str, Any]]) -> str:
    """The pendulum and §10 rows of the findings table."""
    s, sc = d["summary"], d["scans"]
    k = get(sc, "kappa")
    kt, ka = k["torque"], k["target_angle"]
    t_spline, a_spline = kt["kappa_spline"]["100"], ka["kappa_spline"]["100"]
    t_knots = kt["knots_scan"]
    better = [n for n, v in t_knots["kappa"].items() if v < t_knots["per_step"]]
    target_better_from = next(T for T in HORIZONS if ka["kappa"][T] < kt["kappa"][T])
    torque_better_upto = max(int(T) for T in HORIZONS if kt["kappa"][T] < ka["kappa"][T])
    rf = get(sc, "reward_flatness")
    at = {(mode, T): {r["extent"]: r for r in rf[f"{mode}_T{T}"]} for mode in ("cost", "reward") for T in (10, 100)}
    fo = get(sc, "policy_false_optimum")
    po = get(s, "policy_optimum_T", "200")
    tm = get(sc, "trajectory_multimodality")
    grid = [tm[f"cost_T{T}"][0]["grid_optima"] for T in (10, 200)]
    sep = sum(r["other_optima"] for key, rows in tm.items() if key.startswith(("cost_T", "reward_T")) for r in rows)
    wide = get(s, "figures", "fig02_random_slices", "local_optima", "fig02_T200_seed3_wide")
    pair = max((m for m in wide if m[2] > 0), key=lambda m: m[0])  # the one with α > 0 of the mirror pair
    tt = get(sc, "trajectory_termination")
    no_bonus = next(r for r in tt["cost_termination"] if r["bonus"] == 0.0)
    fig09 = get(s, "figures", "fig09_termination")
    fig09_marked = len(get(fig09, "local_optima", "fig09_cost__termination_wide"))
    pt = get(sc, "policy_termination")
    w1 = min(pt["by_w"], key=lambda r: abs(math.log(r["w"])))
    jumps = pt["w_jumps"]
    fig10 = get(s, "figures", "fig10_policy_term")
    term_opt = _fig10_terminate_early(fig10)
    bonus_rows = {r["bonus"]: r for r in pt["by_bonus"][str(pt["bonus_w"])]}
    bonus_rows_w1 = {r["bonus"]: r for r in pt["by_bonus"]["1.0"]}
    top_bonus = max(bonus_rows)
    fr = get(sc, "policy_false_optimum_reward", "200")
    frt = get(sc, "policy_false_optimum_reward_termination", "200")
    cm = get(sc, "cmaes")
    k2 = get(sc, "kappa_2d")
    k2_001 = [v["max_ratio"] for key, v in k2["eps=0.01"].items() if _k_lt_d(key) and v["max_ratio"] is not None]
    k2_slices = [r["kappa_2d"] for r in get(s, "kappa_2d", "slices")]
    lz = _lanczos(s)
    kl = get(s, "kappa_lanczos")
    mm = get(sc, "multimodality")
    e0 = k2["eps=0"]

    def k2med(kk: int) -> str:
        return ", ".join(num(e0[f"k={kk},d={dd}"]["median_kappa_2d"], 3) for dd in (10, 100, 1000))

    def gen(T: str, f: str) -> str:
        g = cm[T][f]["generation"]
        return "never" if g is None else str(g)

    ll = lz["worst"]
    rows = [
        "| claim (paper) | verdict | numbers | figure | settings that matter |",
        "|---|---|---|---|---|",
        "| Torque trajectories grow ill-conditioned and non-separable with T (§4.1, Fig. 5) | reproduced | κ = "
        f"{joined(kt['kappa'][T] for T in HORIZONS)} for T = {', '.join(HORIZONS)}; the Hessian's diagonal share "
        f"‖diag H‖/‖H‖_F falls {fixed(kt['diagonal_share']['10'])} → {fixed(kt['diagonal_share']['200'])} "
        "(`scans.json: kappa.torque`; `summary.json: kappa.torque`) | fig05_torque.png, kappa_vs_T.png | w = "
        f"{num(k['w'])} (the w·τ² term is the constant diagonal that dominates at small T); α₀ = 0 |",
        "| Target angles (PD) act as a preconditioner (§5, Fig. 7) | reproduced | κ = "
        f"{joined(ka['kappa'][T] for T in HORIZONS)} for the same T; diagonal share "
        f"{fixed(min(ka['diagonal_share'].values()))}–{fixed(max(ka['diagonal_share'].values()))} at every T; lower "
        f"κ than torques from T = {target_better_from} on (torques are better at T ≤ {torque_better_upto}) "
        "(`kappa.target_angle`) | fig07_target_angle.png, kappa_vs_T.png | kp = 1, kd = −1; the action term costs "
        "the PD torque (eq 3 as written) |",
        "| Splines (pose splines) avoid the ill-conditioning of long sequences (§5.1) | not | one knot per 10 steps: "
        f"κ = {num(t_spline)} vs {num(kt['kappa']['100'])} per-step (torques, T = 100), {num(a_spline)} vs "
        f"{num(ka['kappa']['100'])} (target angles); the spline basis alone has κ(MᵀM) ≈ "
        f"{num(k['spline_basis_kappa']['100'], 2)}; at T = 100 only {'–'.join(better[:1] + better[-1:])} knots beat "
        "per-step actions (`kappa.*.kappa_spline`, `kappa.*.knots_scan`) | — (scans.json only) | Catmull-Rom knots "
        "spread evenly, end knots clamped; κ taken w.r.t. the knots |",
        "| Rewards (eq 4): same κ at the optimum; more non-convex at T = 10; terms clamped to [0, 1] (§6, Fig. 8) | "
        "partly | κ_reward = κ_cost at every T and action space (largest relative gap "
        f"{num(k['max_reward_cost_kappa_deviation'], 2)}); convex share of the T = 10 slice at ±2: "
        f"{fixed(at['reward', 10][2.0]['convex_share'])} reward vs {fixed(at['cost', 10][2.0]['convex_share'])} "
        "cost; no flat far field at the study's extents: within 1 % of the worst value "
        f"{num(100 * at['reward', 100][4.0]['flat']['0.01'], 1)} % of the T = 100 slice at ±4 "
        "(`kappa.max_reward_cost_kappa_deviation`, `reward_flatness`) | fig08_reward.png | extent (flat far field "
        f"only from ±{num(rf['extent_half_flat']['100']['0.1'])}, see below) |",
        "| The P-controller has its optimum near θ = −0.1 and a false optimum near θ = 0, more attractive with large "
        f"w (§3.2, Fig. 4) | partly | global optimum θ = {fixed(po['theta'], 3)} (T = 200, w = 1); a falling "
        f"(hanging) local minimum exists only from w ≈ {num(fo['100']['w_falling_minimum'], 1)} "
        f"({', '.join(num(fo[T]['w_falling_minimum']) for T in ('100', '200', '400'))} for T = 100, 200, 400; "
        f"{_none_at(fo, '50')}), and is the global one from w ≈ "
        f"{', '.join(num(fo[T]['w_falling_global'], 2) for T in ('100', '200', '400'))} "
        "(`policy_false_optimum.<T>.w_falling_minimum`, `.w_falling_global`) | fig04_policy_w.png, "
        f"scan_policy_optimum.png | w (log grid {num(fo['weights'][0])}–{num(fo['weights'][-1])}) and T |",
        "| Policy landscapes grow more multimodal with T (§4.2, Fig. 6) | reproduced | local minima of the "
        f"P-controller cost on θ ∈ [{num(fo['theta_range'][0])}, {num(fo['theta_range'][1])}] at w = 1: "
        f"{', '.join(str(fo[T]['n_minima_at_w1']) for T in ('50', '100', '200', '400'))} for T = 50, 100, 200, 400, "
        f"{_falling_at_w1(fo)} (`policy_false_optimum.<T>.n_minima_at_w1`, `.rows`) | fig06_policy_T.png | T; θ "
        f"range and step ({num(fo['theta_step'])}) |",
        "| Trajectory landscapes grow multimodal with T (§4, Fig. 2, 5) | partly | "
        f"{'no' if sep == 0 else sep} local optim{'um' if sep == 0 else 'a'} besides the optimum in any torque "
        "slice, cost or "
        f"reward, T = 10–200 at extents {', '.join('±' + num(e) for e in tm['extents'])} ({len(tm['seeds'])} seeds "
        f"each; the grid's candidates, {grid[0]} → {grid[1]} as T grows at ±{num(tm['extents'][0])}, all lie "
        "along the narrow valley and refinement slides off them: "
        "`trajectory_multimodality`), nor at T = 100 up to ±50; at T = 200 and ±25 one of four planes (seed 3) "
        f"crosses a mirror-image pair of separate minima, cost {num(pair[2])} at (α, β) = "
        f"±({num(pair[0])}, {num(pair[1])}), {num(math.hypot(pair[0], pair[1]))} from the optimum (cost 0): falling "
        "to either side "
        "(`summary.json: figures.fig02_random_slices.local_optima.fig02_T200_seed3_wide`) | "
        "fig02_random_slices.png (bottom row) | T ≥ 200 and extent ≥ ±25 (the falling solutions lie far from the "
        "optimum); α₀ = 0, no termination |",
        "| Termination makes trajectory cost minimization more multimodal, reward maximization more convex; an alive "
        "bonus fixes the cost (§7, Fig. 9) | reproduced | T = 100, scanned at "
        f"±{num(tt['extent'])} (the figure shows ±{num(fig09['extents']['zoomed'])} and "
        f"±{num(fig09['extents']['wide'])}; "
        f"its ±{num(fig09['extents']['wide'])} panel marks the {fig09_marked} minima checked by refinement): "
        f"optima besides the optimum {tt['cost']['other_optima']} → "
        f"{no_bonus['other_optima']} with termination (refined), rays out of the optimum that only rise "
        f"{pct(tt['cost']['rays_rising'])} → {pct(no_bonus['rays_rising'])}; reward: convex share (of −reward) "
        f"{fixed(tt['reward']['convex_share'])} → {fixed(tt['reward_termination']['convex_share'])} with "
        f"termination; the bonus removes those optima from {num(tt['bonus_no_other_optima'])} and makes "
        f"every ray rise from {num(tt['bonus_all_rays_rise'])} (`trajectory_termination`) | fig09_termination.png, "
        f"scan_alive_bonus.png | alive bonus; termination threshold {num(tt['termination'])} (every ray rises from "
        f"a bonus of about {num(tt['termination'])}², the largest state cost a surviving step can have) |",
        "| Termination with costs creates a terminate-early local minimum (θ = 0.5); an alive bonus or rewards remove "
        f"it (§7, Fig. 10) | partly | w = 1: the terminate-early local minimum is at θ = {fixed(term_opt, 3)} (the "
        f"global optimum: θ = {fixed(po['theta'], 3)}, cost {num(po['value'])}), the paper's θ = 0.5 "
        "(`summary.json: figures.fig10_policy_term`, refined around each grid minimum); the cost is a staircase for "
        "θ > 0 with many narrow step-like minima (their count depends on the θ grid: "
        f"{w1['n_terminating_minima']} at step {num(pt['theta_step'])} on [{num(pt['theta_range'][0])}, "
        f"{num(pt['theta_range'][1])}]); terminate-early is the global optimum for w < {num(jumps[0]['x'])} "
        f"(θ = {num(get(s, 'policy_optimum', 'cost_termination', '0.1', 'theta'))} at w = 0.1) and again for w > "
        f"{num(jumps[1]['x'])} (on that grid); at "
        f"w = {num(pt['bonus_w'])} a bonus of {num(pt['bonus_back'], 2)} brings the optimum back to balancing, but "
        f"terminate-early minima remain up to bonus {_remain_upto(bonus_rows)} "
        f"({bonus_rows_w1[top_bonus]['n_terminating_minima']} "
        f"at bonus {num(top_bonus)} and w = 1); reward + termination: "
        f"{_reward_term(frt, fo)}; without termination: from w = {num(fr['w_falling_minimum'])} "
        "(`policy_termination`, `policy_false_optimum_reward*`) | fig10_policy_term.png, scan_policy_optimum.png, "
        "scan_alive_bonus.png | w, alive bonus, θ range and grid |",
        "| CMA-ES converges faster with target angles, slower with rewards (§8, Fig. 11) | partly | first generation "
        "at which the distance of the best point so far to the optimum, averaged over the runs, is below "
        f"{num(cm['threshold'])} (cost / reward): torques {gen('T10', 'cost/torque')} / {gen('T10', 'reward/torque')}, "
        f"target angles {gen('T10', 'cost/target_angle')} / {gen('T10', 'reward/target_angle')} at T = 10; torques "
        f"{gen('T50', 'cost/torque')} / {gen('T50', 'reward/torque')}, target angles "
        f"{gen('T50', 'cost/target_angle')} / {gen('T50', 'reward/target_angle')} at T = 50; "
        f"{_cmaes_t100(cm)} (`scans.json: cmaes`; `fig11.json`) | fig11.png | T; population "
        f"{cm['config']['popsize']}, σ₀ = {num(cm['config']['sigma0'])}, x₀ ~ N(0, {num(cm['config']['x0_std'])}²), "
        f"{cm['config']['runs']} runs (the paper: 10), {cm['config']['generations']} generations |",
        "| Random slices are optimistic about ill-conditioning: κ_2D ≤ κ (§10.1) | reproduced | largest κ_2D/κ over "
        f"{k2['n_planes']} random planes per (k, d), ε = 0.01: {fixed(max(k2_001))} (1 for k = d up to rounding); "
        f"pendulum torque cost, T = {k2['pendulum']['horizon']}: κ_2D ≤ {num(k2['pendulum']['max_kappa_2d'])} over "
        f"{k2['n_planes']} planes vs κ = {num(k2['pendulum']['kappa'])}; the study's four slices: "
        f"{num(min(k2_slices), 2)}–{num(max(k2_slices), 2)} (`kappa_2d`; `summary.json: kappa_2d`) | "
        "fig19_isosurfaces.png, fig02_random_slices.png | plane normalization (unit) |",
        "| Curvature without autograd (this package, beyond the paper: §3 computes the Hessian with autograd, §10.5 "
        "suggests eigenvectors where they are cheap) | — (not a paper claim); κ grows with T (§4.1): reproduced by "
        "a black-box method | κ at the optimum from Lanczos (`top_eigenpairs`, k = 2 at both ends) against the "
        "dense autograd Hessian, T = 10–200, torque and target-angle costs: largest relative error of κ "
        f"{num(ll['autograd'][2], 2)} on autograd products, {num(ll['fd'][2], 2)} on finite-difference products "
        f"(both at {_mode_t(ll['autograd'])}{'' if ll['autograd'][:2] == ll['fd'][:2] else ' and ' + _mode_t(ll['fd'])}"
        f": κ = {num(kl[ll['fd'][0]][ll['fd'][1]]['dense'], 4)}); ≤ {num(lz['target_angle_worst'], 2)} for target "
        f"angles at every T; {'all' if lz['all_resolved'] else 'not all'} {lz['n_estimates']} estimates resolved. "
        "Finite differences need only values: "
        f"{', '.join(str(kl['torque'][T]['n_calls_fd']) for T in kl['torque'])} calls "
        f"({num(kl['torque']['10']['n_evaluations_fd'], 6)} to {_thousands(kl['torque']['200']['n_evaluations_fd'])} "
        f"points) for T = {', '.join(kl['torque'])}, {kl['target_angle']['200']['n_calls_fd']} calls "
        f"({_thousands(kl['target_angle']['200']['n_evaluations_fd'])} points) for target angles at T = 200 "
        "(`summary.json: kappa_lanczos`) | kappa_lanczos_vs_dense.png | `top_eigenpairs` defaults (tol = 1e-4, "
        "Krylov dimension 40, rtol = 0.01, seed 0), `solver=\"lanczos\"`; step h = ε^(1/4) ≈ "
        f"{num(kl['torque']['200']['step_fd'], 2)} at the optimum; w = 1 |",
        "| κ_2D is more accurate with low intrinsic dimension k, about independent of d (§10.2, Fig. 20) | reproduced "
        f"| ε = 0 (κ = ∞): median κ_2D = ∞ for k = 1 ({_share_inf(e0)}); {k2med(2)} for k = 2; {k2med(5)} for k = 5 "
        f"(d = 10, 100, 1000); {num(e0['k=10,d=10']['median_kappa_2d'])} for k = d (`kappa_2d.eps=0`) | "
        "fig20_quadratic.png | ε, k |",
        "| Multimodality fades with d; mean-length directions restore it; a plane at the origin keeps both modes "
        f"(§10.3, Fig. 21) | reproduced | interior local minima (median of {len(mm['seeds'])} seeds, "
        f"±{num(mm['extent'])}) for d = {', '.join(map(str, mm['dims']))}: Rastrigin unit "
        f"{ints(mm['rastrigin_unit'])}, mean-length {ints(mm['rastrigin_mean_length'])}; bimodal maxima at the "
        f"mode {ints(mm['bimodal_mode'])}, at the origin {ints(mm['bimodal_origin'])} (`multimodality`) | "
        "fig21_multimodal.png | normalization (unit vs mean length), slice center |",
    ]
    return "\n".join(rows)


def _k_lt_d(key: str) -> bool:
    k, d = (int(p.split("=")[1]) for p in key.split(","))
    return k < d


def _share_inf(e0: dict[str, Any]) -> str:
    shares = [e0[f"k=1,d={dd}"]["share_infinite"] for dd in (10, 100, 1000)]
    return "every plane" if min(shares) == 1.0 else f"{pct(min(shares))}–{pct(max(shares))} of the planes"


def _mode_t(worst: tuple[str, str, float]) -> str:
    return f"{'torques' if worst[0] == 'torque' else 'target angles'}, T = {worst[1]}"


def _thousands(n: float) -> str:
    return f"{int(n):,}"


def _none_at(fo: dict[str, Any], T: str) -> str:
    return f"none at T = {T}" if fo[T]["w_falling_minimum"] is None else f"T = {T}: {num(fo[T]['w_falling_minimum'])}"


def _falling_at_w1(fo: dict[str, Any]) -> str:
    rows = [min(fo[T]["rows"], key=lambda r: abs(math.log(r["w"]))) for T in ("50", "100", "200", "400")]
    return "none of them a falling one" if not any(any(r["falling"]) for r in rows) else "some of them falling"


def _remain_upto(rows: dict[float, dict[str, Any]]) -> str:
    left = [b for b, r in rows.items() if r["n_terminating_minima"] > 0]
    return num(max(left)) if left else "0"


def _reward_term(frt: dict[str, Any], fo: dict[str, Any]) -> str:
    if frt["w_falling_minimum"] is None and frt["w_falling_global"] is None:
        return (f"no falling optimum at any w ≤ {num(fo['weights'][-1])} on θ ∈ [{num(fo['theta_range'][0])}, "
                f"{num(fo['theta_range'][1])}]")
    return f"a falling optimum from w = {num(frt['w_falling_minimum'])}"


def _cmaes_t100(cm: dict[str, Any]) -> str:
    t = cm["T100"]
    parts = []
    for action, name in (("target_angle", "target angles"), ("torque", "torques")):
        c, r = t[f"cost/{action}"], t[f"reward/{action}"]
        if c["generation"] is not None and r["generation"] is not None:
            parts.append(f"{name} {c['generation']} / {r['generation']}")
        else:
            parts.append(f"{name} never within {cm['config']['generations']} generations (final distance "
                         f"{num(c['final_mean_distance'], 2)} / {num(r['final_mean_distance'], 2)})")
    return " at T = 100, ".join(parts[:1]) + " at T = 100, " + parts[1]


def _fig10_terminate_early(fig10: dict[str, Any]) -> float:
    """θ of the terminate-early local minimum at w = 1 (cost with termination, no bonus) in Fig. 10's numbers."""
    obj = next(o for o in get(fig10, "objectives") if o["reward_mode"] == "cost" and o["w"] == 1.0
               and o["termination"] is not None and o["alive_bonus"] == 0.0)
    return max(obj["local_optima"])


def findings_curvature(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph of the section "Curvature without autograd"."""
    s = d["summary"]
    kl, lz = get(s, "kappa_lanczos"), _lanczos(s)
    worst_fd = max(_rel_error(r["lanczos_fd"], r["dense"]) for _, _, r in lz["rows"])
    kt, ka = get(s, "kappa", "torque"), get(s, "kappa", "target_angle")
    first, last = next(iter(kt)), list(kt)[-1]
    calls = sorted({kl["torque"][T]["n_calls_fd"] for T in kl["torque"] if int(T) >= 50})
    return paragraph(
        "The paper computes the pendulum's Hessians with autograd (§3) and suggests eigenvector planes where "
        "computing\n"
        "eigenvectors is not too expensive (§10.5). `landscape_gym.analysis.curvature.top_eigenpairs` needs only "
        "Hessian-vector\n"
        "products, and by central differences of values only an objective that evaluates a batch of points. On the "
        "study's\ncost objectives (kappa_lanczos_vs_dense.png) Lanczos on finite-difference products gives κ to a "
        f"relative {num(worst_fd, 2)} or\nbetter at every T and in both action spaces, so the growth of κ with T "
        f"({num(kt[first])} → {num(kt[last])} for torques, {num(ka[first])} → {num(ka[last])} for\ntarget angles) is "
        "seen without any gradient code (`summary.json: kappa_lanczos`). The cost is about "
        f"{'/'.join(map(str, calls))} objective calls of\n4T + 2 points each from T = 50 on, more on the clustered "
        f"spectrum of target angles at T = 200 ({kl['target_angle']['200']['n_calls_fd']} calls in this run; there the "
        "count varies from run to run, since SciPy's ARPACK draws restart vectors of its own)."
    )


def findings_splines(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "Splines (§5.1)"."""
    k = get(d["scans"], "kappa")
    kt, ka = k["torque"], k["target_angle"]
    ratio = {m: {T: k[m]["kappa_spline"][T] / k[m]["kappa"][T] for T in k[m]["kappa"]}
             for m in ("torque", "target_angle")}
    torque_all = all(r > 1 for r in ratio["torque"].values())
    target_from = next(T for T in HORIZONS if all(ratio["target_angle"][t] > 1 for t in HORIZONS if int(t) >= int(T)))
    two = [T for T, n in k["n_knots"].items() if n == 2]
    ks_t, ks_a = kt["knots_scan"], ka["knots_scan"]
    return paragraph(
        "**Splines (§5.1).** At a fixed T the condition number with respect to spline knots is *higher* than with one\n"
        f"action per step: {ratio['torque']['100']:.1f}× for torques and {ratio['target_angle']['100']:.1f}× for "
        "target "
        "angles at T = 100 with a knot every 10 steps; higher at\n"
        f"{'every T' if torque_all else 'some T'} for torques, and from T = {target_from} on for target angles "
        f"(`kappa.*.kappa_spline`; at T = {' and '.join(two)} the spline\nhas only 2 knots). Part of it is the spline "
        f"basis itself, whose Gram matrix MᵀM has κ ≈ {num(k['spline_basis_kappa']['100'], 2)} at T = 100\n"
        "(the end knots weigh about half as many steps as the inner ones, and neighbouring knots overlap). Scanning "
        f"the\nnumber of knots at T = {ks_t['horizon']} (`kappa.*.knots_scan`): the spline beats per-step actions only "
        f"with at most {ks_t['max_knots_better']} knots\n(torques: κ = {num(ks_t['kappa']['2'])} with 2 knots, "
        f"{num(ks_t['kappa']['3'])} with 3, {num(ks_t['kappa']['4'])} with 4, vs {num(ks_t['per_step'])}; target "
        f"angles: {num(ks_a['kappa']['2'])}, {num(ks_a['kappa']['3'])}, {num(ks_a['kappa']['4'])} vs "
        f"{num(ks_a['per_step'])}).\nThe preconditioning comes from the action space (target angles), not from the "
        "knots. The paper's own spline\nevidence is on the humanoid (§9.2), which these pendulum scans do not cover."
    )


def findings_rewards(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "Rewards (§6)"."""
    rf = get(d["scans"], "reward_flatness")
    at = {(mode, T): {r["extent"]: r for r in rf[f"{mode}_T{T}"]} for mode in ("cost", "reward") for T in (10, 100)}
    near = [r for T in (10, 100) for e, r in at["reward", T].items() if e <= 4.0]
    top = max(rf["extents"])
    half = rf["extent_half_flat"]
    return paragraph(
        "**Rewards (§6).** Two of the section's points hold exactly: κ and the Hessian at the optimum are the same "
        "for\ncost and reward (exp(−x) ≈ 1 − x at the optimum), and at T = 10 the reward slice is non-convex over "
        "most of the\nstudy's ±2 slice (convex share of −reward "
        f"{fixed(at['reward', 10][2.0]['convex_share'])}, cost {fixed(at['cost', 10][2.0]['convex_share'])}), while at "
        "T = 100 on its study extent ±0.5 it is still\n"
        f"{fixed(at['reward', 100][0.5]['convex_share'])} convex. What clamping each term to [0, 1] suggests, a flat "
        "far field, does not show at the study's extents: the\nshare of the slice within 1 % of its worst value is at "
        f"most {pct(max(r['flat']['0.01'] for r in near), 1)} at ±0.5 to ±4 for T = 10 and 100, and within\n10 % at "
        f"most {pct(max(r['flat']['0.1'] for r in near))}. Scanning the extent (`reward_flatness`): half of the T = "
        "100 "
        f"slice is within 10 % of its worst\nvalue only from ±{num(half['100']['0.1'])} "
        f"({pct(at['reward', 100][64.0]['flat']['0.1'])} at ±64, {pct(at['reward', 100][top]['flat']['0.1'])} at "
        f"±{num(top)}); for T = 10 {_not_even(half['10']['0.1'], at['reward', 10], top)}; within 1 % "
        f"{_not_even(half['100']['0.01'], at['reward', 100], top, '0.01')} at T = 100.\n"
        "One reason: at distance a along a random unit direction u the action terms are w·exp(−(a·u_t)²), and the\n"
        "components with |u_t| ≪ 1/a keep their terms near w, so the reward keeps falling slowly instead of "
        "saturating."
    )


def _not_even(extent: float | None, rows: dict[float, dict[str, Any]], top: float, tol: str = "0.1") -> str:
    if extent is not None:
        return f"from ±{num(extent)}"
    return f"not even at ±{num(top)} ({pct(rows[top]['flat'][tol])})"


def findings_policy(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "The P-controller's false optimum (§3.2, Fig. 4)"."""
    s, sc = d["summary"], d["scans"]
    fo = get(sc, "policy_false_optimum")
    fr, frt = get(sc, "policy_false_optimum_reward", "200"), get(sc, "policy_false_optimum_reward_termination", "200")
    study_w = [float(w) for w in get(s, "figures", "fig04_policy_w", "objective", "w")]
    optima = get(s, "figures", "fig04_policy_w", "local_optima")
    w_fall = fo["200"]["w_falling_minimum"]
    below = [w for w in study_w if w < w_fall]
    above = [w for w in study_w if w >= w_fall]
    po = get(s, "policy_optimum_T", "200")
    near_zero = {w: max(optima[str(w)]) for w in above}
    shown = "; ".join(f"at w = {num(w)} there is one, at θ = {fixed(t, 3)}" for w, t in near_zero.items())
    falling = f"; {shown} (a falling one: the scan below finds them from w ≈ {num(w_fall, 2)})" if shown else ""
    removed = ("removes it for every w ≤ " + num(fo["weights"][-1]) if frt["w_falling_minimum"] is None
               else "does not remove it")
    return paragraph(
        f"**The P-controller's false optimum (§3.2, Fig. 4).** The global optimum θ ≈ {fixed(po['theta'], 3)} matches "
        f"the paper, but at the study's Fig. 4 weights up to w = {num(below[-1])} (it plots w = {num(study_w[0])}–"
        f"{num(study_w[-1])}) there is no false optimum near θ = 0: the cost falls monotonically from θ = 0 to the "
        f"balancing gains{falling}. Scanning w on a "
        f"log grid (four points a decade, {num(fo['weights'][0])}–{num(fo['weights'][-1])}, refined by bisection) and "
        "T\n(`policy_false_optimum`): a local minimum where the pendulum falls (most episodes reach |α| > π/2) "
        f"appears from\nw ≈ {num(fo['100']['w_falling_minimum'], 1)} for T = 100, 200 and 400 "
        f"({', '.join(num(fo[T]['w_falling_minimum']) for T in ('100', '200', '400'))}) and becomes the global "
        f"optimum from w ≈ {num(fo['100']['w_falling_global'], 2)} (T = 100), "
        f"{num(fo['200']['w_falling_global'], 2)}\n(T = 200) and {num(fo['400']['w_falling_global'], 2)} (T = 400); "
        f"{_t50(fo)}. The false optimum the paper describes (hang down, spend nothing) needs an effort weight "
        "hundreds of times\nthe paper's default w = 1 here. With the eq-4 reward it appears much earlier, from "
        f"w ≈ {num(fr['w_falling_minimum'])}, and is global from\nw ≈ {num(fr['w_falling_global'])} (T = 200, "
        "`policy_false_optimum_reward`); termination "
        f"{removed}"
        "\n(`policy_false_optimum_reward_termination`), as §7 says."
    )


def _t50(fo: dict[str, Any]) -> str:
    if fo["50"]["w_falling_minimum"] is None:
        return (f"at T = 50 the pendulum does not fall far enough within the episode for any w up to\n"
                f"{num(fo['weights'][-1])}")
    return f"at T = 50 from w ≈ {num(fo['50']['w_falling_minimum'])}"


def findings_multimodality(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "Multimodality of trajectory slices (§4, Fig. 2, 5)"."""
    s, tm = d["summary"], get(d["scans"], "trajectory_multimodality")
    sep = sum(r["other_optima"] for key, rows in tm.items() if key.startswith(("cost_T", "reward_T")) for r in rows)
    grid = [tm[f"cost_T{T}"][0]["grid_optima"] for T in (10, 200)]
    fig02 = get(s, "figures", "fig02_random_slices")
    lo = fig02["local_optima"]
    wide_T100 = sum(len(v) - 1 for k, v in lo.items() if k.endswith("_wide") and "T200" not in k)
    pair = max((m for m in lo["fig02_T200_seed3_wide"] if m[2] > 0), key=lambda m: m[0])
    return paragraph(
        f"**Multimodality of trajectory slices (§4, Fig. 2, 5).** {'None' if sep == 0 else sep} of the torque-action "
        "slices through the optimum has\na local optimum besides the optimum, for cost or reward, T = 10 to 200, "
        "extents "
        f"±{num(tm['extents'][0])} to ±{num(tm['extents'][-1])}, {len(tm['seeds'])} random planes each\n"
        f"(`trajectory_multimodality`; the package's one rule: off the grid border, better than every neighbour, and "
        "still the best point when the grid is refined around it). The grid's count before refinement does grow "
        f"with T ({grid[0]} → {grid[1]} over four slices "
        "at ±0.5), but every one of\nthose points lies on the narrow valley of the ill-conditioned optimum, and a "
        "finer grid around it slides off along the valley\ntoward the center: an effect of sampling a thin diagonal "
        "valley on a grid, not of separate basins. Separate basins exist\nonly far out and at long horizons: the "
        "study's wide T = 200 "
        f"row (±{num(fig02['extents']['wide_T200'])}) crosses, on one of its four planes, a\nmirror-image pair of "
        f"minima {num(math.hypot(pair[0], pair[1]))} from the optimum with cost {num(pair[2])}, the two ways of "
        "letting "
        f"the pendulum fall; at\nT = 100 {'no plane shows one' if wide_T100 == 0 else f'{wide_T100} show'} up to "
        f"±{num(fig02['extents']['wide'])}. So the multimodality of Fig. 2 and 5 is reproduced only at T = 200 and "
        f"at\nextents of ±{num(fig02['extents']['wide_T200'])} and more; what grows with T at the extents of the "
        "paper's figures is the elongation (previous rows).\nMultimodality does appear once termination is on (next "
        "paragraph) and in the policy landscapes (Fig. 6 row)."
    )


def findings_termination(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "Termination in policy optimization (§7, Fig. 10)"."""
    s, sc = d["summary"], d["scans"]
    pt = get(sc, "policy_termination")
    po = get(s, "policy_optimum_T", "200")
    theta = _fig10_terminate_early(get(s, "figures", "fig10_policy_term"))
    w1 = min(pt["by_w"], key=lambda r: abs(math.log(r["w"])))
    by_w = {round(math.log10(r["w"]), 2): r for r in pt["by_w"]}
    jumps = pt["w_jumps"]
    fo200 = get(sc, "policy_false_optimum", "200")
    bonus = {r["bonus"]: r["n_terminating_minima"] for r in pt["by_bonus"][str(pt["bonus_w"])]}
    bonus_w1 = {r["bonus"]: r["n_terminating_minima"] for r in pt["by_bonus"]["1.0"]}
    top = max(bonus)
    zero_from = next((b for b in sorted(bonus) if bonus[b] == 0), None)
    refined_01 = get(s, "policy_optimum", "cost_termination", "0.1", "theta")
    return paragraph(
        "**Termination in policy optimization (§7, Fig. 10).** Termination with costs does create the terminate-early "
        f"local\nminimum the paper shows: at w = 1 it lies at θ = {fixed(theta, 3)} (the global optimum: θ = "
        f"{fixed(po['theta'], 3)}, cost {num(po['value'])}), found by\nrefining each minimum of the study's θ grid. "
        "Because an episode ends on a whole step, the cost is a staircase in θ\nfor θ > 0 with many more narrow "
        "minima beside it; how many a scan sees depends on its grid "
        f"({w1['n_terminating_minima']} on θ ∈ [{num(pt['theta_range'][0])}, {num(pt['theta_range'][1])}] at\nstep "
        f"{num(pt['theta_step'])}, a grid that steps over the narrow one at {fixed(theta, 3)} and reports θ = "
        f"{num(w1['best_terminating_theta'])} as the deepest, cost {num(w1['best_terminating_value'])} against "
        f"{num(w1['global_value'])} at the grid's\nbest). Scanning w (`policy_termination.w_jumps`): the global "
        f"optimum itself is terminate-early for w < {num(jumps[0]['x'])} (on the\nscan's grid θ = "
        f"{num(by_w[-2.0]['global_theta'])} at w = 0.01, {num(by_w[-1.0]['global_theta'])} at w = 0.1, "
        f"{num(by_w[-0.5]['global_theta'])} at w = 0.32; refined, {num(refined_01)} at w = 0.1) and again for\nw > "
        f"{num(jumps[1]['x'])} (θ ≈ 0.01: with a dear torque it pays to let the pendulum fall and end the episode; "
        f"without termination\nthis takes w > {num(fo200['w_falling_global'], 2)}). Scanning the alive bonus at w = "
        f"{num(pt['bonus_w'])} (`policy_termination.bonus_back`): the optimum balances\nagain from a bonus of "
        f"{num(pt['bonus_back'], 2)}, but the terminate-early minima stay ({bonus[0.0]} → {bonus[10.0]} at bonus 10, "
        f"{_zero_from(zero_from)}); at\nw = 1 there are still {bonus_w1[top]} at bonus {num(top)} "
        "(`policy_termination.by_bonus`). So an alive bonus fixes where the optimum\nis quickly, and the staircase of "
        "local minima only slowly. The reward formulation needs no tuning: with\ntermination it has no falling "
        "optimum at any w ≤ 1e4 on θ ∈ [−1, 0.2] (previous paragraph)."
    )


def _zero_from(bonus: float | None) -> str:
    return "some at every bonus scanned" if bonus is None else f"none only at {num(bonus)}"


def findings_cmaes(d: dict[str, dict[str, Any]]) -> str:
    """The paragraph "CMA-ES (§8, Fig. 11)"."""
    cm = get(d["scans"], "cmaes")
    g = {(T, f): cm[T][f]["generation"] for T in ("T10", "T50", "T100") for f in cm[T]}
    t10 = [g["T10", f] for f in cm["T10"]]
    fewer = 1 - g["T50", "cost/target_angle"] / g["T50", "cost/torque"]
    pen = sorted([g["T50", "reward/torque"] - g["T50", "cost/torque"],
                  g["T50", "reward/target_angle"] - g["T50", "cost/target_angle"]])
    fin = {f: cm["T100"][f]["final_mean_distance"] for f in ("cost/torque", "reward/torque")}
    first50 = min(v for (T, _), v in g.items() if T == "T50" and v is not None)
    cfg = cm["config"]
    return paragraph(
        "**CMA-ES (§8, Fig. 11).** Target angles converge faster, and the gap grows with T as the visualizations "
        "predict:\nthe same at T = 10 (all four formulations get within "
        f"{num(cm['threshold'])} of the optimum in {min(t10)}–{max(t10)} generations), {pct(fewer)} fewer\ngenerations "
        f"at T = 50 ({g['T50', 'cost/target_angle']} vs {g['T50', 'cost/torque']} with costs), and at T = 100 target "
        f"angles get there in {g['T100', 'cost/target_angle']} generations while\ntorques are still "
        f"{num(fin['cost/torque'], 2)} (cost) and {num(fin['reward/torque'], 2)} (reward) away after "
        f"{cfg['generations']} (`scans.json: cmaes`, from `fig11.json`; the\ndistance is that of the best point so "
        f"far, averaged over the runs). The reward's penalty is small: {pen[0]}–{pen[1]} generations at T = 50, "
        f"none with\ntarget angles at T = 100 ({g['T100', 'cost/target_angle']} both), and only with torques at T = "
        "100 "
        f"does the reward end clearly farther away\n({num(fin['reward/torque'], 2)} vs {num(fin['cost/torque'], 2)}). "
        f"The {cfg['generations']} generations are needed: with the script's default of 250, target angles at T = "
        f"100\n({g['T100', 'cost/target_angle']}) would not get within {num(cm['threshold'])}, and with 100 (its usage "
        f"example) no formulation would at T = 50 (the first does at\n{first50}). {cfg['runs']} runs per curve (the "
        "paper: ten)."
    )


# ---------------------------------------------------------------------------------------------------- gallery

SUMMARY_LINK = "[summary.json](data/summary.json)"
SCANS_LINK = "[scans.json](data/scans.json)"
FIG11_LINK = "[fig11.json](data/fig11.json)"


def _gallery_line(sources: str, text: str) -> str:
    return paragraph(f"Numbers ({sources}): {text}")


def _kappas(kappa: dict[str, float]) -> str:
    return ", ".join(f"{num(v)} (T = {T})" for T, v in kappa.items())


def gallery_fig02(d: dict[str, dict[str, Any]]) -> str:
    s = d["summary"]
    fig = get(s, "figures", "fig02_random_slices")
    k2 = get(s, "kappa_2d")
    pair = max((m for m in fig["local_optima"]["fig02_T200_seed3_wide"] if m[2] > 0), key=lambda m: m[0])
    planes = ", ".join(f"{num(r['kappa_2d'], 2)} (seed {r['seed']})" for r in k2["slices"])
    return _gallery_line(SUMMARY_LINK, f"κ_2D of the four T = 100 planes {planes} against κ = {num(k2['kappa'])}; "
                         f"at T = 200 and ±{num(fig['extents']['wide_T200'])} seed 3 crosses the pair of minima at "
                         f"(α, β) = ±({num(pair[0])}, {num(pair[1])}), cost {num(pair[2])} (the optimum: 0).")


def gallery_fig04(d: dict[str, dict[str, Any]]) -> str:
    s, fo = d["summary"], get(d["scans"], "policy_false_optimum", "200")
    optima = get(s, "figures", "fig04_policy_w", "local_optima")
    counts = ", ".join(f"{len(v)} at w = {num(float(w))}" for w, v in optima.items())
    glob = get(s, "policy_optimum", "cost")
    return _gallery_line(f"{SUMMARY_LINK}, {SCANS_LINK}", f"global optimum θ = "
                         f"{', '.join(fixed(v['theta'], 3) for v in glob.values())} for w = "
                         f"{', '.join(num(float(w)) for w in glob)}; local minima on the plotted θ range: {counts}; "
                         f"a falling local minimum from w = {num(fo['w_falling_minimum'])} "
                         "(`policy_false_optimum.200.w_falling_minimum`).")


def gallery_fig05(d: dict[str, dict[str, Any]]) -> str:
    kt = get(d["summary"], "kappa", "torque")
    decades = math.log10(max(kt.values()) / min(kt.values()))
    return _gallery_line(SUMMARY_LINK, f"κ = {_kappas(kt)}: {decades:.1f} decades from T = {next(iter(kt))} to "
                         f"{list(kt)[-1]}.")


def gallery_fig06(d: dict[str, dict[str, Any]]) -> str:
    po = get(d["summary"], "policy_optimum_T")
    counts = ", ".join(f"{len(v['local_optima'])} (T = {T})" for T, v in po.items())
    return _gallery_line(SUMMARY_LINK, f"local minima of the cost over θ ∈ [−1, 0.2] at w = 1: {counts}; the "
                         f"global optimum θ = {', '.join(fixed(v['theta'], 3) for v in po.values())}.")


def gallery_fig07(d: dict[str, dict[str, Any]]) -> str:
    ka = get(d["summary"], "kappa", "target_angle")
    return _gallery_line(SUMMARY_LINK, f"κ = {_kappas(ka)}.")


def gallery_fig08(d: dict[str, dict[str, Any]]) -> str:
    rf = get(d["scans"], "reward_flatness")
    rows = {T: {r["extent"]: r for r in rf[f"reward_T{T}"]} for T in (10, 100)}
    half = rf["extent_half_flat"]
    return _gallery_line(SCANS_LINK, "convex share of −reward at T = 10: "
                         f"{fixed(rows[10][2.0]['convex_share'])} at ±2 (the cost: 1.00); the share of the slice "
                         "within "
                         f"10 % of its worst value at ±64: {pct(rows[10][64.0]['flat']['0.1'])} (T = 10), "
                         f"{pct(rows[100][64.0]['flat']['0.1'])} (T = 100); more than half from "
                         f"±{num(half['100']['0.1'])} at T = 100, "
                         f"{'never up to ±256' if half['10']['0.1'] is None else 'from ±' + num(half['10']['0.1'])} "
                         "at T = 10 (`reward_flatness`; T = 10 and 100 scanned).")


def gallery_fig09(d: dict[str, dict[str, Any]]) -> str:
    tt = get(d["scans"], "trajectory_termination")
    fig = get(d["summary"], "figures", "fig09_termination")
    no_bonus = next(r for r in tt["cost_termination"] if r["bonus"] == 0.0)
    return _gallery_line(f"{SUMMARY_LINK}, {SCANS_LINK}", f"the ±{num(fig['extents']['wide'])} cost panel with "
                         f"termination marks {len(fig['local_optima']['fig09_cost__termination_wide'])} minima; at "
                         f"±{num(tt['extent'])} termination gives {no_bonus['other_optima']} optima besides the "
                         "optimum "
                         f"(none without), which an alive bonus of {num(tt['bonus_no_other_optima'])} or more "
                         "removes (`trajectory_termination`).")


def gallery_fig10(d: dict[str, dict[str, Any]]) -> str:
    s = d["summary"]
    opt = get(s, "policy_optimum", "cost_termination")
    theta = _fig10_terminate_early(get(s, "figures", "fig10_policy_term"))
    return _gallery_line(SUMMARY_LINK, f"with termination the global optimum is θ = {fixed(opt['1.0']['theta'], 3)} "
                         f"at w = 1 (a terminate-early local minimum at θ = {fixed(theta, 3)}) and θ = "
                         f"{num(opt['0.1']['theta'])} at w = 0.1.")


def gallery_kappa_vs_t(d: dict[str, dict[str, Any]]) -> str:
    s = d["summary"]
    same = all(get(s, "kappa", m)[T] == get(s, "kappa_reward", m)[T] for m in ("torque", "target_angle")
               for T in get(s, "kappa", m))
    return _gallery_line(SUMMARY_LINK, f"torques {_kappas(get(s, 'kappa', 'torque'))}; target angles "
                         f"{_kappas(get(s, 'kappa', 'target_angle'))}; the reward's κ "
                         f"{'the same at every T' if same else 'differs'}.")


def gallery_kappa_lanczos(d: dict[str, dict[str, Any]]) -> str:
    lz = _lanczos(d["summary"])
    ll = lz["worst"]
    return _gallery_line(SUMMARY_LINK, f"largest relative error of κ against the dense Hessian "
                         f"{num(ll['autograd'][2], 2)} (autograd products) and {num(ll['fd'][2], 2)} "
                         f"(finite differences), both at {_mode_t(ll['fd'])}; "
                         f"{'all' if lz['all_resolved'] else 'not all'} {lz['n_estimates']} estimates resolved.")


def gallery_fig19(d: dict[str, dict[str, Any]]) -> str:
    q = get(d["summary"], "kappa_2d_quadratic")
    return _gallery_line(SUMMARY_LINK, f"κ = {num(q['kappa'])}; κ_2D of the three planes "
                         f"{', '.join(num(p['kappa_2d'], 2) for p in q['planes'])}.")


def gallery_fig20(d: dict[str, dict[str, Any]]) -> str:
    k2 = get(d["summary"], "figures", "fig20_quadratic", "kappa_2d")
    parts = [f"k = {key.split('_')[0][1:]}, d = {key.split('_')[1][1:]}: "
             f"{'∞' if v == 'inf' else num(float(v))}" for key, v in k2.items()]
    return _gallery_line(SUMMARY_LINK, f"κ_2D (ε = 0, seed 0) {'; '.join(parts)}.")


def gallery_fig21(d: dict[str, dict[str, Any]]) -> str:
    mm = get(d["scans"], "multimodality")
    return _gallery_line(SCANS_LINK, f"interior local minima (median of {len(mm['seeds'])} planes, "
                         f"±{num(mm['extent'])}) for d = {', '.join(map(str, mm['dims']))}: Rastrigin unit "
                         f"{ints(mm['rastrigin_unit'])}, mean-length {ints(mm['rastrigin_mean_length'])} "
                         "(`multimodality`).")


def gallery_fig11(d: dict[str, dict[str, Any]]) -> str:
    cm = get(d["scans"], "cmaes")
    parts = []
    for T in ("T10", "T50", "T100"):
        gens = [f"{f.replace('target_angle', 'target angles').replace('torque', 'torques')} "
                f"{'never' if r['generation'] is None else r['generation']}" for f, r in cm[T].items()]
        parts.append(f"T = {T[1:]}: {', '.join(gens)}")
    return _gallery_line(f"{SCANS_LINK} from {FIG11_LINK}", f"first generation within {num(cm['threshold'])} "
                         f"(mean over {cm['config']['runs']} runs of the best point's distance): {'; '.join(parts)}.")


def gallery_scan_policy(d: dict[str, dict[str, Any]]) -> str:
    fo, pt = get(d["scans"], "policy_false_optimum"), get(d["scans"], "policy_termination")
    return _gallery_line(SCANS_LINK, "without termination the global optimum falls from w = "
                         f"{', '.join(num(fo[T]['w_falling_global'], 2) + f' (T = {T})' for T in HORIZONS_LONG)}; "
                         f"with termination (T = {pt['horizon']}) it terminates early for w < "
                         f"{num(pt['w_jumps'][0]['x'])} "
                         f"and w > {num(pt['w_jumps'][1]['x'])}.")


def gallery_scan_bonus(d: dict[str, dict[str, Any]]) -> str:
    tt, pt = get(d["scans"], "trajectory_termination"), get(d["scans"], "policy_termination")
    return _gallery_line(SCANS_LINK, f"every ray out of the trajectory optimum rises from a bonus of "
                         f"{num(tt['bonus_all_rays_rise'])}; the policy optimum balances again from "
                         f"{num(pt['bonus_back'], 2)} (w = {num(pt['bonus_w'])}).")


def _gallery_mujoco(doc: dict[str, Any], link: str) -> str:
    horizons, methods, rows = _mujoco_table(doc)
    means = "; ".join(f"{num(h)} s: " + ", ".join(f"{m} {fixed(rows[m, h]['normalized_mean'])}" for m in methods)
                      for h in horizons)
    gaps = ", ".join(f"{_signed_fixed(a)} at {num(h)} s" for h, a in _advantages(doc).items())
    return _gallery_line(link, f"mean normalized final best return per horizon — {means}; policy optimization's "
                         f"advantage {gaps}.")


def gallery_fig18(d: dict[str, dict[str, Any]]) -> str:
    return _gallery_mujoco(d["fig18_scaling"], FIG18_LINK)


def gallery_fig17(d: dict[str, dict[str, Any]]) -> str:
    return _gallery_mujoco(d["fig17_humanoid"], FIG17_LINK)


GALLERY: dict[str, Callable[[dict[str, dict[str, Any]]], str]] = {
    "fig02_random_slices": gallery_fig02, "fig04_policy_w": gallery_fig04, "fig05_torque": gallery_fig05,
    "fig06_policy_T": gallery_fig06, "fig07_target_angle": gallery_fig07, "fig08_reward": gallery_fig08,
    "fig09_termination": gallery_fig09, "fig10_policy_term": gallery_fig10, "kappa_vs_T": gallery_kappa_vs_t,
    "kappa_lanczos_vs_dense": gallery_kappa_lanczos, "fig19_isosurfaces": gallery_fig19,
    "fig20_quadratic": gallery_fig20, "fig21_multimodal": gallery_fig21, "fig11": gallery_fig11,
    "scan_policy_optimum": gallery_scan_policy, "scan_alive_bonus": gallery_scan_bonus,
    "fig18_best_return": gallery_fig18, "fig17_best_return": gallery_fig17,
}
"""Figure (its file's stem, as in the gallery's headings) -> its numbers line."""


def insert_gallery_markers(text: str) -> str:
    """``text`` with an empty block under the caption of every figure of :data:`GALLERY` that has none."""
    lines = text.split("\n")
    for stem in GALLERY:
        name = f"gallery-{stem}"
        if BEGIN.format(name) in text:
            continue
        head = next((i for i, line in enumerate(lines) if re.fullmatch(rf"## .* \({re.escape(stem)}\)", line)), None)
        if head is None:
            raise ValueError(f"docs/gallery.md has no heading for `{stem}` (a `## ... ({stem})` line)")
        caption = next(i for i in range(head + 1, len(lines)) if lines[i].strip())
        lines[caption + 1:caption + 1] = ["", BEGIN.format(name), END.format(name)]
        text = "\n".join(lines)
    return text


BLOCKS: dict[str, tuple[str, Callable[[dict[str, dict[str, Any]]], str]]] = {
    "findings-table": ("findings", findings_table),
    "findings-curvature": ("findings", findings_curvature),
    "findings-splines": ("findings", findings_splines),
    "findings-rewards": ("findings", findings_rewards),
    "findings-policy": ("findings", findings_policy),
    "findings-multimodality": ("findings", findings_multimodality),
    "findings-termination": ("findings", findings_termination),
    "findings-cmaes": ("findings", findings_cmaes),
    "findings-mujoco-table": ("findings", findings_mujoco_table),
    "findings-fig18": ("findings", findings_fig18),
    "findings-fig17": ("findings", findings_fig17),
    **{f"gallery-{stem}": ("gallery", build) for stem, build in GALLERY.items()},
}
"""Block name -> (page, function of the data giving the block's text)."""


# ---------------------------------------------------------------------------------------------------- pages


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block ``name`` holding ``body``; a clear error when its markers are missing or doubled."""
    begin, end = BEGIN.format(name), END.format(name)
    if text.count(begin) != 1 or text.count(end) != 1:
        raise ValueError(f"block `{name}`: expected one `{begin}` and one `{end}`, found {text.count(begin)} and "
                         f"{text.count(end)}")
    i, j = text.index(begin) + len(begin), text.index(end)
    if j < i:
        raise ValueError(f"block `{name}`: `{end}` comes before `{begin}`")
    return text[:i] + "\n" + body.strip("\n") + "\n" + text[j:]


def render(pages: dict[str, str], data: dict[str, dict[str, Any]]) -> dict[str, str]:
    """The pages with every block of :data:`BLOCKS` written from ``data``."""
    out = dict(pages)
    out["gallery"] = insert_gallery_markers(out["gallery"])
    for name, (page, build) in BLOCKS.items():
        out[page] = replace_block(out[page], name, build(data))
    return out


def _shown(path: Path) -> str:
    """``path`` relative to the repository where it lies in it."""
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def diff(old: str, new: str, path: str) -> str:
    return "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True), path, f"{path} (generated)"))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a page is out of date")
    parser.add_argument("--import-data", metavar="DIR", type=Path,
                        help="first copy summary.json, scans.json and fig11.json from DIR (outputs/gallery layout)")
    args = parser.parse_args(argv)
    if args.check and args.import_data:
        parser.error("`--check` and `--import-data` exclude each other: check what is committed, or import")
    if args.import_data:
        for path in import_data(args.import_data):
            print(f"wrote {_shown(path)} ({path.stat().st_size / 1e3:.0f} kB)")
    pages = {name: path.read_text() for name, path in PAGES.items()}
    new = render(pages, load_data())
    stale = [name for name in pages if new[name] != pages[name]]
    if args.check:
        for name in stale:
            sys.stdout.write(diff(pages[name], new[name], _shown(PAGES[name])))
        if stale:
            print(f"out of date: {', '.join(_shown(PAGES[n]) for n in stale)}; run "
                  "`python scripts/docs_numbers.py`")
            return 1
        print("docs numbers up to date")
        return 0
    for name in stale:
        PAGES[name].write_text(new[name])
        print(f"wrote {_shown(PAGES[name])}")
    if not stale:
        print("docs numbers up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
