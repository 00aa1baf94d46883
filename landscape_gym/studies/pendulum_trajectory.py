"""The pendulum study's trajectory-optimization figures (§3.1, §4.1, §5, §6, §7): Fig. 2, 5, 7, 8, 9, κ(T), and
κ(T) from Hessian-vector products alone.

Every slice figure shows each slice at two extents, a zoomed row (the basin of the optimum, where the
cost is close to its quadratic approximation and the Hessian's ill-conditioning is what one sees) and a
wide row (the global structure: where the pendulum falls, where rewards flatten, where termination cuts
the episode). The extents were found by evaluating each objective at half-widths from 0.02 to 300 and
looking at the slices; the reasons are written next to each constant.

Holds the builders :func:`fig02_random_slices`, :func:`fig05_07_08_horizons`, :func:`kappa_vs_horizon`,
:func:`kappa_lanczos`, :func:`fig09_trajectory_termination` (each takes a :class:`~.pendulum_common.Study`) and the
extents.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from landscape_gym.analysis import condition_number, hessian, kappa_2d
from landscape_gym.analysis.curvature import CurvatureWarning, top_eigenpairs
from landscape_gym.analysis.optima import refined_optima
from landscape_gym.grid.landscape import Landscape
from landscape_gym.objectives.pendulum import PendulumTrajectory
from landscape_gym.plotting import ColorMapping, kappa_curve_figure, landscape_figure, new_figure, style_context
from landscape_gym.plotting.style import fold_offset
from landscape_gym.studies.pendulum_common import (
    TERMINATION,
    TERMINATION_VARIANTS,
    Study,
    objective_settings,
    slice_grid_figure,
)

__all__ = ["FAR_EXTENT", "FIG02_EXTENTS", "FIG09_EXTENTS", "TRAJECTORY_EXTENT", "WIDE_EXTENT", "fig02_random_slices",
           "fig05_07_08_horizons", "fig09_trajectory_termination", "kappa_lanczos", "kappa_vs_horizon", "zoomed_extent"]

# Zoomed half-widths of the Fig. 5/7/8 slices per T (the same for torques, target angles and rewards, so the
# figures compare panel for panel). Along a random unit direction the torque cost grows with T by orders of
# magnitude (the unstable pendulum amplifies early torques), so one half-width for every T would show a flat
# plane at T = 10 and a thin line at T = 200; these keep the pendulum near upright (the linear regime), where
# the valley of the Hessian's smallest eigenvalue spans the panel and its elongation reads against κ.
TRAJECTORY_EXTENT = {10: 2.0, 20: 2.0, 50: 1.0, 100: 0.5, 200: 0.2}
ZOOMED_DEFAULT = 1.0
"""Zoomed half-width for a horizon not in :data:`TRAJECTORY_EXTENT`."""

# Wide half-width of the Fig. 5/7/8 slices (and of Fig. 2's T = 200 row), every T. Torque vectors this long
# (|τ| ≈ 25/√T per step, far above gravity's 0.1) topple the pendulum; at T = 200 the valley bends (the
# falling, nonlinear regime) and, on some planes, holds the mirror-image pair of minima of a pendulum that falls
# to either side (seed 3: two minima at radius ≈ 17.7, cost ≈ 987). At T ≤ 100 every plane tried (six seeds,
# half-widths 0.5 to 100) holds the one elongated minimum. The eq-4 reward shows its star of ridges at T = 10
# (the non-convexity of Fig. 8, from about ±10 on) and starts to level off.
WIDE_EXTENT = 25.0
# Far half-width of Fig. 8 only (a third row): the exponentiated reward's far field is flat here, 19–28 % of each
# T ≥ 50 slice within 5 % of the range above its worst value (5–8 % at ±25), while the cost keeps rising.
FAR_EXTENT = 64.0

# Fig. 2 (four planes): ±0.5 is the zoomed T = 100 extent of Fig. 5; ±50, a hundred times wider, is far into
# the falling regime (torques of about 5 per step). At T = 100 both show one elongated minimum on every plane (no
# second basin on six planes up to ±100), so a third row shows T = 200 at the wide extent of Fig. 5, where some
# planes (seed 3 of these four) cross the pair of minima of a pendulum that falls to either side.
FIG02_EXTENTS = {"zoomed": 0.5, "wide": 50.0, "wide_T200": WIDE_EXTENT}

# Fig. 9 (T = 100, termination at |α| > 2): at ±1 the episodes in the corners already terminate; the basin of
# the optimum is the same in all five variants. At ±8 most of the plane terminates: cost + termination turns
# into a bumpy plateau of many local minima (early termination avoids the cost of falling), the alive bonus
# and both reward variants keep one basin.
FIG09_EXTENTS = {"zoomed": 1.0, "wide": 8.0}

FIG09_HORIZON = 100
FIG02_HORIZON = 100
FORMULATIONS = (("torque", "cost"), ("target_angle", "cost"), ("torque", "reward"), ("target_angle", "reward"))


def zoomed_extent(T: int) -> float:
    """The zoomed half-width of the Fig. 5/7/8 slices at horizon ``T``."""
    return TRAJECTORY_EXTENT.get(T, ZOOMED_DEFAULT)


def _kappa_title(k: float) -> str:
    return rf"$\kappa$ = {k:.3g}"


def _optima(objectives: list[Any], rows: list[list[Landscape]]) -> tuple[list[list[Any]], list[list[str]]]:
    """Refined local optima of every panel (``objectives[i]`` made row ``i``, or one per panel) and the title
    that counts them."""
    marks, counts = [], []
    for objs, row in zip(objectives, rows, strict=True):
        objs = objs if isinstance(objs, list) else [objs] * len(row)
        found = [refined_optima(f, ls) for f, ls in zip(objs, row, strict=True)]
        marks.append(found)
        kind = ["minimum", "minima"] if row[0].sense == "min" else ["maximum", "maxima"]
        counts.append([f"{len(m)} local {kind[len(m) != 1]}" for m in found])
    return marks, counts


def _optima_record(names: list[list[str]], marks: list[list[Any]]) -> dict[str, Any]:
    return {n: [list(q) for q in m] for nr, mr in zip(names, marks, strict=True) for n, m in zip(nr, mr, strict=True)}


def fig02_random_slices(study: Study) -> None:
    """Fig. 2: random slices of the T = 100 torque cost, zoomed and wide, and of T = 200 wide, with κ_2D of
    each T = 100 plane (``summary["kappa_2d"]``) and the refined local minima of every panel."""
    f100 = PendulumTrajectory(FIG02_HORIZON, "torque", "cost")
    f200 = PendulumTrajectory(200, "torque", "cost")
    h100 = hessian(f100)
    k100 = condition_number(h100)
    seeds = list(range(study.seed, study.seed + 4))
    names = [[f"fig02_seed{s}" for s in seeds], [f"fig02_seed{s}_wide" for s in seeds],
             [f"fig02_T200_seed{s}_wide" for s in seeds]]
    specs = ((f100, FIG02_EXTENTS["zoomed"]), (f100, FIG02_EXTENTS["wide"]), (f200, FIG02_EXTENTS["wide_T200"]))
    rows = [[study.slice(f, s, e, n) for s, n in zip(seeds, nr, strict=True)]
            for (f, e), nr in zip(specs, names, strict=True)]
    k2d = [{"seed": s, "kappa_2d": kappa_2d(h100, ls.plane)} for s, ls in zip(seeds, rows[0], strict=True)]
    marks, counts = _optima([f100, f100, f200], rows)
    study.summary["kappa_2d"] = {"objective": "torque cost, T=100, w=1", "kappa": k100, "slices": k2d}
    study.record("fig02_random_slices", extents=dict(FIG02_EXTENTS), seeds=seeds, center="optimum",
                 objectives=[objective_settings(f100), objective_settings(f200)],
                 color="per panel, log scale of the gap to the panel's best", local_optima=_optima_record(names, marks))
    titles = [counts[0], [f"seed {s}, {c}" for s, c in zip(seeds, counts[1], strict=True)],
              [f"seed {s}, {c}" for s, c in zip(seeds, counts[2], strict=True)]]
    study.figure("fig02_random_slices", slice_grid_figure(
        rows, share_color=[[ColorMapping.over([ls], "log") for ls in r] for r in rows], marks=marks, titles=titles,
        row_labels=["$T$ = 100, zoomed", "$T$ = 100, wide", "$T$ = 200, wide"],
        col_labels=[rf"seed {d['seed']}: $\kappa_{{2D}}$ = {d['kappa_2d']:.3g}" for d in k2d],
        title=rf"Random slices of the torque cost (eq 3), $w$ = 1: $T$ = 100 ($\kappa$ = {k100:.3g}; "
              r"$\kappa_{2D}$ per plane) and $T$ = 200"))
    study.figure("fig02_slice_surface", landscape_figure(
        rows[0][0], title=f"Torque cost (eq 3), $T$ = 100, $w$ = 1, random slice (seed {seeds[0]})", scale="auto"))


def _horizon_slices(study: Study, action_mode: str, reward_mode: str, kappas: dict[str, Any]
                    ) -> tuple[list[list[Landscape]], list[Any], list[str], list[Any]]:
    """Zoomed and wide (and, for torque rewards, far) slices, Hessians, κ titles and objectives of one
    formulation over the study's horizons."""
    far = (action_mode, reward_mode) == ("torque", "reward")
    rows: list[list[Landscape]] = [[], [], []] if far else [[], []]
    hs, titles, objectives = [], [], []
    for T in study.horizons:
        f = PendulumTrajectory(T, action_mode, reward_mode)
        h = hessian(f)
        k = kappas[action_mode][str(T)] = condition_number(h)
        name = f"{action_mode}_{reward_mode}_T{T}"
        rows[0].append(study.slice(f, study.seed, zoomed_extent(T), name))
        rows[1].append(study.slice(f, study.seed, WIDE_EXTENT, f"{name}_wide"))
        if far:
            rows[2].append(study.slice(f, study.seed, FAR_EXTENT, f"{name}_far"))
        hs.append(h)
        titles.append(_kappa_title(k))
        objectives.append(f)
    return rows, hs, titles, objectives


def fig05_07_08_horizons(study: Study) -> None:
    """Fig. 5, 7, 8: zoomed and wide slices and Hessians over T (``summary["kappa"]``,
    ``summary["kappa_reward"]``), with the refined local optima of every panel.

    Fig. 5 (torques) and Fig. 7 (target angles) share extents per T and one colour mapping per T and row,
    so the two action spaces compare colour for colour; Fig. 8 (rewards) has the extents of Fig. 5.
    """
    kappa = study.summary["kappa"] = {"torque": {}, "target_angle": {}}
    kappa_reward = study.summary["kappa_reward"] = {"torque": {}, "target_angle": {}}
    panels = {(a, r): _horizon_slices(study, a, r, kappa if r == "cost" else kappa_reward) for a, r in FORMULATIONS}
    torque, target = panels["torque", "cost"][0], panels["target_angle", "cost"][0]
    shared = [[ColorMapping.over([torque[i][j], target[i][j]], "auto") for j in range(len(torque[i]))]
              for i in range(2)]
    extents = {"zoomed": {str(T): zoomed_extent(T) for T in study.horizons},
               "wide": {str(T): WIDE_EXTENT for T in study.horizons}}
    cols = [f"$T$ = {T}" for T in study.horizons]
    for name, modes, head, mappings, note in (
        ("fig05_torque", ("torque", "cost"), "Torque actions, cost (eq 3)", shared,
         "\ncolour scales shared with Fig. 7 (target angles) per T and row"),
        ("fig07_target_angle", ("target_angle", "cost"), "Target-angle (PD) actions, cost (eq 3), "
         "$k_p$ = 1, $k_d$ = −1", shared, "\ncolour scales shared with Fig. 5 (torques) per T and row"),
        ("fig08_reward", ("torque", "reward"), "Torque actions, reward (eq 4)", False, ""),
    ):
        rows, hs, titles, objectives = panels[modes]
        marks, counts = _optima([objectives] * len(rows), rows)
        color = ("one mapping per T and row, shared by fig05_torque and fig07_target_angle" if mappings
                 else "per panel")
        stems = [f"{modes[0]}_{modes[1]}_T{T}" for T in study.horizons]
        suffixes, labels = ["", "_wide", "_far"][:len(rows)], ["zoomed", "wide", "far"][:len(rows)]
        ext = dict(extents, far={str(T): FAR_EXTENT for T in study.horizons}) if len(rows) > 2 else extents
        study.record(name, extents=ext, seed=study.seed, center="optimum", color=color,
                     objectives=[objective_settings(f) for f in objectives],
                     local_optima=_optima_record([[n + x for n in stems] for x in suffixes], marks))
        study.figure(name, slice_grid_figure(
            rows, share_color=mappings, marks=marks, row_labels=labels, col_labels=cols,
            titles=[counts[0]] + [[f"{c}, {n}" for c, n in zip(cols, cr, strict=True)] for cr in counts[1:]],
            hessians=hs, hessian_titles=titles,
            title=f"{head}, $w$ = 1: random slices through the optimum ({', '.join(labels)}) and Hessians at the "
                  f"optimum{note}"))


def kappa_vs_horizon(study: Study) -> None:
    """κ at the optimum against T for both action modes and both reward modes (after Fig. 5, 7, 8)."""
    kappa, kappa_reward = study.summary["kappa"], study.summary["kappa_reward"]
    study.record("kappa_vs_T", w=1.0, center="optimum", horizons=list(study.horizons),
                 objectives=[objective_settings(PendulumTrajectory(study.horizons[-1], a, r)) for a, r in FORMULATIONS])
    study.figure("kappa_vs_T", kappa_curve_figure(study.horizons, {
        "torque, cost": [kappa["torque"][str(T)] for T in study.horizons],
        "target angle, cost": [kappa["target_angle"][str(T)] for T in study.horizons],
        "torque, reward": [kappa_reward["torque"][str(T)] for T in study.horizons],
        "target angle, reward": [kappa_reward["target_angle"][str(T)] for T in study.horizons],
    }, title=r"Condition number $\kappa$ of the Hessian at the optimum, $w$ = 1"))


# The three ways κ(T) of the cost Hessian at the optimum is computed: the key in summary["kappa_lanczos"], the legend
# text, the marker and line style (markers shrink so that coinciding estimates stay visible).
KAPPA_METHODS = (("dense", "dense Hessian (autograd), eigvalsh", "o", 10, "-"),
                 ("lanczos_autograd", "Lanczos on autograd products", "s", 7, "--"),
                 ("lanczos_fd", "Lanczos on finite-difference products", "^", 5, ":"))
LANCZOS_SETTINGS = {"k": 2, "which": "both", "solver": "lanczos", "tol": 1e-4, "rtol": 0.01, "seed": 0}
"""The :func:`~landscape_gym.analysis.curvature.top_eigenpairs` settings of :func:`kappa_lanczos` (its defaults, Lanczos
forced: at d <= 40 ``solver="auto"`` would form the Hessian densely)."""
_ACTION_LABELS = {"torque": "torque actions", "target_angle": "target-angle (PD) actions"}
_ERROR_FLOOR = float(np.finfo(np.float64).eps)  # a relative error of 0 is drawn here on the log axis


def _lanczos_kappas(study: Study) -> dict[str, dict[str, dict[str, Any]]]:
    """κ of both action modes' cost Hessians at the optimum per T: dense (from ``summary["kappa"]``), Lanczos on
    autograd and on finite-difference products, with whether each Lanczos estimate is resolved and its cost."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for mode in ("torque", "target_angle"):
        out[mode] = {}
        for T in study.horizons:
            f = PendulumTrajectory(T, mode, "cost")
            with warnings.catch_warnings():  # an unresolved estimate is recorded (and drawn hollow), not warned
                warnings.simplefilter("ignore", CurvatureWarning)
                auto = top_eigenpairs(f, method="autograd", **LANCZOS_SETTINGS)
                fd = top_eigenpairs(f, method="fd", **LANCZOS_SETTINGS)
            out[mode][str(T)] = {
                "dense": study.summary["kappa"][mode][str(T)], "lanczos_autograd": auto.kappa,
                "lanczos_fd": fd.kappa, "resolved_autograd": auto.resolvable, "resolved_fd": fd.resolvable,
                "n_calls_autograd": auto.n_calls, "n_calls_fd": fd.n_calls, "n_evaluations_fd": fd.n_evaluations,
                "step_fd": fd.step}
    return out


def _relative_error(entry: dict[str, Any], key: str) -> float:
    """|κ_key − κ_dense| / κ_dense, at least :data:`_ERROR_FLOOR` (for the log axis)."""
    return max(abs(entry[key] - entry["dense"]) / entry["dense"], _ERROR_FLOOR)


def _draw_series(ax: Any, horizons: list[int], values: list[float], resolved: list[bool], color: str,
                 method: tuple[str, str, str, int, str]) -> None:
    """One method's curve: a line, filled markers where resolved and hollow ones where not."""
    _, _, marker, size, line = method
    ax.plot(horizons, values, color=color, linestyle=line, lw=1.2)
    for flag, fill, edge in ((True, "full", "white"), (False, "none", color)):  # white edges: visible on top
        pts = [(T, v) for T, v, r in zip(horizons, values, resolved, strict=True) if r == flag]
        if pts:
            ax.plot(*zip(*pts, strict=True), color=color, marker=marker, markersize=size, fillstyle=fill,
                    markeredgecolor=edge, linestyle="none", markeredgewidth=1.0)


def _kappa_lanczos_figure(horizons: list[int], kappas: dict[str, dict[str, dict[str, Any]]]) -> Any:
    """κ against T three ways (left) and the relative error of the two Lanczos estimates (right), log y axes."""
    with style_context():
        fig = new_figure(10.0, 4.6)
        ax_k, ax_e = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
        colors = {"torque": "C0", "target_angle": "C1"}
        unresolved = 0
        for mode, color in colors.items():
            rows = [kappas[mode][str(T)] for T in horizons]
            for method in KAPPA_METHODS:
                key = method[0]
                flags = [True] * len(rows) if key == "dense" else [r[key.replace("lanczos", "resolved")] for r in rows]
                unresolved += flags.count(False)
                _draw_series(ax_k, horizons, [r[key] for r in rows], flags, color, method)
                if key != "dense":
                    _draw_series(ax_e, horizons, [_relative_error(r, key) for r in rows], flags, color, method)
        ax_e.axhline(0.01, color="0.4", lw=1.0, linestyle="-.")
        for ax, label, title in ((ax_k, r"$\kappa$ (log scale)", r"$\kappa$ of the cost Hessian at the optimum"),
                                 (ax_e, r"$|\kappa - \kappa_\mathrm{dense}|\,/\,\kappa_\mathrm{dense}$ (log scale)",
                                  "relative error against the dense Hessian\n"
                                  f"(an error of 0 drawn at $\\varepsilon$ = {_ERROR_FLOOR:.1e})")):
            ax.set_yscale("log")
            ax.grid(True, which="major", alpha=0.3)
            ax.set_title(title)
            fold_offset(ax.xaxis, "horizon $T$ (steps)")
            ax.set_ylabel(label)
        handles = [Line2D([], [], color=c, lw=2, label=_ACTION_LABELS[m]) for m, c in colors.items()]
        handles += [Line2D([], [], color="0.2", marker=mk, markersize=sz, linestyle=ls, label=text)
                    for _, text, mk, sz, ls in KAPPA_METHODS]
        handles += [Line2D([], [], color="0.2", marker="s", markersize=7, fillstyle="none", linestyle="none",
                           label="hollow: estimate not resolved" + ("" if unresolved else " (none here)")),
                    Line2D([], [], color="0.4", lw=1.0, linestyle="-.", label="1 % relative error")]
        fig.suptitle(r"Condition number $\kappa$ of the pendulum cost (eq 3, $w$ = 1) at the optimum: the dense "
                     "Hessian against Lanczos on Hessian-vector products")
        fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False)
        fig.tight_layout(rect=(0, 0.13, 1, 1))
    return fig


def kappa_lanczos(study: Study) -> None:
    """κ(T) of the torque and target-angle cost Hessians at the optimum three ways: the dense autograd Hessian
    (``summary["kappa"]``, from Fig. 5/7), Lanczos on autograd Hessian-vector products and Lanczos on
    finite-difference products (no gradient code: what a black-box objective allows), with their relative errors.

    ``summary["kappa_lanczos"][action_mode][str(T)]``: ``dense``, ``lanczos_autograd``, ``lanczos_fd`` (κ),
    ``resolved_autograd``, ``resolved_fd`` (:attr:`~landscape_gym.analysis.curvature.Eigenpairs.resolvable`),
    ``n_calls_autograd``, ``n_calls_fd`` (objective calls), ``n_evaluations_fd`` (points evaluated) and
    ``step_fd`` (the finite-difference step).
    """
    t_start = time.perf_counter()
    kappas = study.summary["kappa_lanczos"] = _lanczos_kappas(study)
    study.record("kappa_lanczos_vs_dense", w=1.0, center="optimum", horizons=list(study.horizons),
                 lanczos=dict(LANCZOS_SETTINGS), seconds=time.perf_counter() - t_start,
                 objectives=[objective_settings(PendulumTrajectory(study.horizons[-1], a, "cost"))
                             for a in ("torque", "target_angle")])
    study.figure("kappa_lanczos_vs_dense", _kappa_lanczos_figure(list(study.horizons), kappas))


def fig09_trajectory_termination(study: Study) -> None:
    """Fig. 9: early termination in trajectory optimization (T = 100, torque actions), zoomed and wide, with
    the refined local optima of every panel.

    Colours are shared where the units agree: cost with cost + termination, reward with reward + termination
    (the alive bonus shifts the cost by up to 10·T, so it keeps its own scale).
    """
    rows: list[list[Landscape]] = [[], []]
    objectives, settings, stems = [], [], []
    for reward_mode, term, bonus, label in TERMINATION_VARIANTS:
        f = PendulumTrajectory(FIG09_HORIZON, "torque", reward_mode, termination=term, alive_bonus=bonus)
        objectives.append(f)
        settings.append(objective_settings(f, label=label))
        stems.append(f"fig09_{label.replace(' ', '_').replace('+', '')}")
        rows[0].append(study.slice(f, study.seed, FIG09_EXTENTS["zoomed"], stems[-1]))
        rows[1].append(study.slice(f, study.seed, FIG09_EXTENTS["wide"], f"{stems[-1]}_wide"))
    marks, _ = _optima([objectives, objectives], rows)
    # Panels that share one colour mapping (by variant index) and its scale: the costs span decades (the log
    # scale of the gap shows the terminated plateau next to the valley), the rewards are bounded by 2T.
    groups = (((0, 1), "log"), ((2,), "auto"), ((3, 4), "linear"))
    mappings = []
    for row in rows:
        maps: list[Any] = [None] * len(row)
        for group, scale in groups:
            shared = ColorMapping.over([row[j] for j in group], scale)
            for j in group:
                maps[j] = shared
        mappings.append(maps)
    study.record("fig09_termination", extents=dict(FIG09_EXTENTS), seed=study.seed, center="optimum",
                 termination_threshold=TERMINATION, objectives=settings,
                 color="shared: cost with cost + termination, reward with reward + termination",
                 local_optima=_optima_record([stems, [f"{n}_wide" for n in stems]], marks))
    labels = [v[3].replace("alive bonus", "\nalive bonus") for v in TERMINATION_VARIANTS]
    kinds = [("minimum", "minima") if v[0] == "cost" else ("maximum", "maxima") for v in TERMINATION_VARIANTS]
    counts = [[f"{len(m)} local {k[len(m) != 1]}" for m, k in zip(mr, kinds, strict=True)] for mr in marks]
    study.figure("fig09_termination", slice_grid_figure(
        rows, share_color=mappings, marks=marks, row_labels=["zoomed", "wide"], col_labels=labels,
        titles=[counts[0], [f"{lb}\n{c}" for lb, c in zip(labels, counts[1], strict=True)]],
        title=rf"Early termination ($|\alpha| > {TERMINATION:g}$) in trajectory optimization, torque actions, "
              rf"$T$ = {FIG09_HORIZON}, $w$ = 1"))
