"""The pendulum study's policy-optimization figures (§3.2, §4.2, §7): Fig. 4, 6 and 10.

The policy is the P-controller ``τ = θ·α`` (eq 5), scored by the mean over episodes started from ten angles in
[−1, 1] (``DEFAULT_INITIAL_ANGLES``); its single parameter θ is the whole landscape, drawn as a curve. Every
curve marks its global optimum (filled; the best θ of a scan over :data:`OPTIMUM_INTERVAL`, which each plotted
θ range contains) and its local optima (hollow).

Holds the builders :func:`fig04_policy_weights`, :func:`fig06_policy_horizons`,
:func:`fig10_policy_termination` and the θ ranges they use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from landscape_gym.analysis import local_optima
from landscape_gym.objectives.pendulum import PendulumPolicy
from landscape_gym.plotting import new_figure, style_context
from landscape_gym.plotting.style import fold_offset
from landscape_gym.studies.pendulum_common import TERMINATION, TERMINATION_VARIANTS, Study, objective_settings
from landscape_gym.studies.scans import peak_angles

__all__ = ["FIG04_THETAS", "FIG04_WEIGHTS", "FIG10_THETAS", "FIG10_WEIGHTS", "OPTIMUM_INTERVAL", "POLICY_THETAS",
           "fig04_policy_weights", "fig06_policy_horizons", "fig10_policy_termination"]

POLICY_HORIZON = 200
OPTIMUM_INTERVAL = (-2.0, 2.0)
"""Where :meth:`PendulumPolicy.global_optimum` looks for the best θ (``summary["policy_optimum"]``)."""

POLICY_THETAS = np.linspace(-1.0, 0.2, 601)
"""θ grid of Fig. 6 and of ``summary["policy_local_optima"]``: every optimum of Fig. 6 (T ≤ 200, w = 1) lies
in [−0.64, −0.10], and beyond θ = 0.2 the positive feedback spins the pendulum (costs above 1e8)."""

# Fig. 4 runs to θ = −2 so that the ripple of local minima at w = 0.1 (down to θ ≈ −1.86) is in view, and
# stops at 0.2 (see POLICY_THETAS). Same step as POLICY_THETAS. The zoom shows the minima next to θ = 0.
FIG04_THETAS = np.linspace(-2.0, 0.2, 1101)
FIG04_ZOOM = (-0.7, 0.05)
# w = 1000 is added to the weights of the summary: the falling "false optimum" near θ = 0 of §3.2 (the
# pendulum falls and swings about the hanging position, spending no torque) is a local minimum only for
# w above about 500 here (θ ≈ −0.018 at w = 1000).
FIG04_WEIGHTS = (0.1, 1.0, 10.0, 100.0, 1000.0)

# Fig. 10 runs to θ = 2.2 so that every variant's global optimum of the [−2, 2] scan is in view: with
# termination and w = 0.1 the best θ is ≈ 1.92, pushing the pendulum over for an early termination.
FIG10_THETAS = np.linspace(-1.0, 2.2, 1601)
FIG10_WEIGHTS = (1.0, 0.1)  # the paper's w = 1, and the w where early termination becomes the global optimum


@dataclass
class Curve:
    """One 1D objective curve with its marked optima."""

    label: str
    x: np.ndarray
    y: np.ndarray
    best: tuple[float, float]
    """Global optimum (θ, value)."""
    local: list[tuple[float, float]] = field(default_factory=list)
    """Other local optima (θ, value)."""
    annotate: bool = False
    """List the marked optima (θ and value) in a box in the panel's emptiest upper corner."""

    def others(self) -> list[tuple[float, float]]:
        """The local optima other than the global one (which a grid point within two steps stands for)."""
        step = float(abs(self.x[1] - self.x[0]))
        return [p for p in self.local if abs(p[0] - self.best[0]) > 2 * step]


def _refined(p: PendulumPolicy, x: np.ndarray, i: int, scale: float) -> tuple[float, float]:
    """The local minimum at grid point ``i`` of a curve of ``scale · p(θ)``, refined between its two neighbours
    (:meth:`PendulumPolicy.global_optimum` on ``[x[i−1], x[i+1]]``): the curve's grid steps over the exact θ."""
    theta, value = p.global_optimum(float(x[i - 1]), float(x[i + 1]), n=101)
    return theta, scale * value


def _minima(p: PendulumPolicy, x: np.ndarray, y: np.ndarray, scale: float = 1.0) -> list[tuple[float, float]]:
    """The local minima of the curve ``y = scale · p(x)`` (:func:`~landscape_gym.analysis.optima.local_optima`),
    each refined by :func:`_refined`."""
    return [_refined(p, x, int(i), scale) for i in np.flatnonzero(local_optima(y, "min"))]


def _regime_minima(p: PendulumPolicy, x: np.ndarray, y: np.ndarray) -> tuple[list[tuple[float, float]], int]:
    """Of the local minima of the curve ``y`` of ``p`` (rewards negated), by
    :func:`~landscape_gym.analysis.optima.local_optima`, the best one where most episodes reach the termination
    angle (|α| > :data:`TERMINATION` without termination: they terminate early, or would) and the best one of the
    others (they balance), each refined by :func:`_refined`; and how many local minima the curve has.

    On the termination curves of Fig. 10 the cost is a staircase in θ (each θ ends its episodes on a whole step),
    with many narrow minima; these two are the regimes the figure is about.
    """
    idx = np.flatnonzero(local_optima(y, "min"))
    falls = np.mean(peak_angles(x[idx], p.horizon, p.initial_angles, p.params) > TERMINATION, axis=1) > 0.5
    scale = 1.0 if p.sense == "min" else -1.0  # rewards negated: lower is better in every panel
    best = [int(g[np.argmin(y[g])]) for g in (idx[~falls], idx[falls]) if g.size]
    return [_refined(p, x, i, scale) for i in best], int(idx.size)


def _free_corner(ax: Any, x: np.ndarray, y: np.ndarray) -> tuple[float, str]:
    """The upper corner (axes x, alignment) whose quarter of the axes holds fewer curve points."""
    pts = ax.transAxes.inverted().transform(ax.transData.transform(np.column_stack([x, y])))
    top = pts[:, 1] > 0.62
    left, right = int(np.sum(top & (pts[:, 0] < 0.5))), int(np.sum(top & (pts[:, 0] >= 0.5)))
    return (0.03, "left") if left <= right else (0.97, "right")


def _annotate(ax: Any, c: Curve, xlim: tuple[float, float]) -> None:
    lines = [rf"global: $\theta = {c.best[0]:.3f}$, ${c.best[1]:.4g}$"]  # mathtext: a true minus sign
    if not xlim[0] <= c.best[0] <= xlim[1]:
        lines[0] += " (outside the plotted range)"
    lines += [rf"local: $\theta = {t:.3f}$, ${v:.4g}$" for t, v in c.others()]
    xa, ha = _free_corner(ax, c.x, c.y)
    ax.text(xa, 0.97, "\n".join(lines), transform=ax.transAxes, ha=ha, va="top", fontsize=8,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85, "edgecolor": "0.7"})


def _draw_curves(ax: Any, curves: Sequence[Curve], *, logy: bool, xlim: tuple[float, float] | None = None) -> None:
    for i, c in enumerate(curves):
        color = f"C{i}"
        keep = slice(None) if xlim is None else (c.x >= xlim[0]) & (c.x <= xlim[1])
        ax.plot(c.x[keep], c.y[keep], color=color, lw=1.4, label=c.label)
        marks = [(c.best, "full")] + [(p, "none") for p in c.others()]
        for (t, v), fill in marks:
            if xlim is not None and not xlim[0] <= t <= xlim[1]:
                continue
            ax.plot(t, v, marker="o", color=color, fillstyle=fill, markersize=7 if fill == "full" else 6,
                    markeredgewidth=1.4, linestyle="none", zorder=5)
    if logy:
        ax.set_yscale("log")
    if xlim is not None:
        ax.set_xlim(*xlim)
    ax.grid(True, alpha=0.3)
    for c in curves:
        if c.annotate:
            _annotate(ax, c, ax.get_xlim())


def _mark_legend(interval: tuple[float, float]) -> list[Line2D]:
    lo, hi = interval
    return [Line2D([], [], marker="o", color="0.3", linestyle="none",
                   label=rf"global optimum (searched on $\theta \in [{lo:g}, {hi:g}]$)"),
            Line2D([], [], marker="o", color="0.3", fillstyle="none", linestyle="none", label="local optimum")]


def _curve_figure(panels: Sequence[tuple[str, Sequence[Curve], bool, tuple[float, float] | None]], *,
                  ylabel: Sequence[str], title: str, n_cols: int, legend_curves: bool) -> Figure:
    """Panels (title, curves, log y, x range) on a grid of ``n_cols`` columns, marker legend under the grid."""
    n_rows = -(-len(panels) // n_cols)
    with style_context():
        fig = new_figure(3.3 * n_cols + 0.6 if n_cols > 2 else 5.4 * n_cols + 1.2 * (n_cols == 1),
                         3.5 * n_rows + 1.0 + 0.8 * (n_cols == 1))
        for k, (head, curves, logy, xlim) in enumerate(panels):
            ax = fig.add_subplot(n_rows, n_cols, k + 1)
            _draw_curves(ax, curves, logy=logy, xlim=xlim)
            ax.set_title(head)
            fold_offset(ax.xaxis, r"$\theta$ (P-controller gain, $\tau = \theta\alpha$)")
            fold_offset(ax.yaxis, ylabel[k])
            if legend_curves:
                ax.legend(fontsize=7, loc="upper left")
        fig.suptitle(title)
        fig.legend(handles=_mark_legend(OPTIMUM_INTERVAL), loc="lower center", ncol=2, frameon=False)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def _policy_optima(study: Study) -> dict[str, dict[str, Any]]:
    """``summary["policy_optimum"]`` (every variant and w of Fig. 4) and ``["policy_local_optima"]``."""
    optima = study.summary["policy_optimum"] = {k: {} for k in ("cost", "reward", "cost_termination",
                                                                "reward_termination")}
    local = study.summary["policy_local_optima"] = {}
    for w in FIG04_WEIGHTS:
        for reward_mode, term in (("cost", None), ("reward", None), ("cost", TERMINATION), ("reward", TERMINATION)):
            p = PendulumPolicy(POLICY_HORIZON, reward_mode=reward_mode, w=w, termination=term)
            theta, value = p.global_optimum(*OPTIMUM_INTERVAL)
            label = reward_mode if term is None else f"{reward_mode}_termination"
            optima[label][str(w)] = {"theta": theta, "value": value}
            if reward_mode == "cost" and term is None:
                vals = p(POLICY_THETAS[:, None])
                local[str(w)] = [t for t, _ in _minima(p, POLICY_THETAS, vals)]
    return optima


def fig04_policy_weights(study: Study) -> None:
    """Fig. 4: P-controller cost over θ for several w (T = 200), full range and zoom; and the global optima of
    every variant (``summary["policy_optimum"]``, ``["policy_local_optima"]``)."""
    optima = _policy_optima(study)
    curves, local = [], {}
    for w in FIG04_WEIGHTS:
        p = PendulumPolicy(POLICY_HORIZON, w=w)
        vals = p(FIG04_THETAS[:, None])
        best = optima["cost"][str(w)]
        minima = _minima(p, FIG04_THETAS, vals)
        local[str(w)] = [t for t, _ in minima]
        curves.append(Curve(rf"$w$ = {w:g} ($\theta^*$ = {best['theta']:.3f})", FIG04_THETAS, vals,
                            (best["theta"], best["value"]), minima))
    p = PendulumPolicy(POLICY_HORIZON)
    study.record("fig04_policy_w", objective=objective_settings(p, w=list(FIG04_WEIGHTS)),
                 theta_range=[FIG04_THETAS[0], FIG04_THETAS[-1]], zoom=list(FIG04_ZOOM),
                 optimum_interval=list(OPTIMUM_INTERVAL), local_optima=local)
    lo, hi = FIG04_THETAS[0], FIG04_THETAS[-1]
    study.figure("fig04_policy_w", _curve_figure(
        [(rf"$\theta \in$ [{lo:g}, {hi:g}]", curves, True, None),
         (rf"zoom: $\theta \in$ [{FIG04_ZOOM[0]:g}, {FIG04_ZOOM[1]:g}]", curves, True, FIG04_ZOOM)],
        ylabel=["mean episode cost (eq 3; log scale, lower is better)"] * 2, n_cols=2, legend_curves=True,
        title=r"P-controller cost over $\theta$, $T$ = 200, 10 initial angles in [−1, 1], for several $w$"
              "\n" r"(near $\theta$ = 0 at $w$ = 1000: the false optimum where the pendulum falls and swings, "
              "spending no torque)"))


def fig06_policy_horizons(study: Study) -> None:
    """Fig. 6: the P-controller cost per step over θ for several T, global and local optima marked."""
    curves, record = [], {}
    for T in study.horizons:
        p = PendulumPolicy(T)
        vals = p(POLICY_THETAS[:, None]) / T
        theta, value = p.global_optimum(*OPTIMUM_INTERVAL)
        minima = _minima(p, POLICY_THETAS, vals, 1.0 / T)
        record[str(T)] = {"theta": theta, "value": value, "value_per_step": value / T,
                          "local_optima": [t for t, _ in minima]}
        curves.append(Curve(rf"$T$ = {T} ($\theta^*$ = {theta:.3f})", POLICY_THETAS, vals, (theta, value / T),
                            minima))
    study.summary["policy_optimum_T"] = record
    study.record("fig06_policy_T", objective=objective_settings(PendulumPolicy(study.horizons[-1]),
                                                                T=list(study.horizons)),
                 theta_range=[POLICY_THETAS[0], POLICY_THETAS[-1]], optimum_interval=list(OPTIMUM_INTERVAL))
    lo, hi = POLICY_THETAS[0], POLICY_THETAS[-1]
    study.figure("fig06_policy_T", _curve_figure(
        [("", curves, True, None)], n_cols=1, legend_curves=True,
        ylabel=["mean episode cost per step (eq 3; log scale, lower is better)"],
        title=rf"P-controller cost over $\theta \in$ [{lo:g}, {hi:g}] for several episode lengths $T$, $w$ = 1,"
              "\n10 initial angles in [−1, 1]"))


def _termination_panel(w: float, variant: tuple[str, float | None, float, str], optima: dict[str, Any]
                       ) -> tuple[tuple[str, list[Curve], bool, None], dict[str, Any]]:
    reward_mode, term, bonus, label = variant
    p = PendulumPolicy(POLICY_HORIZON, reward_mode=reward_mode, w=w, termination=term, alive_bonus=bonus)
    sign = 1.0 if reward_mode == "cost" else -1.0  # rewards negated: lower is better in every panel
    vals = sign * p(FIG10_THETAS[:, None])
    key = reward_mode if term is None else f"{reward_mode}_termination"
    if bonus == 0.0 and str(w) in optima.get(key, {}):
        theta, value = optima[key][str(w)]["theta"], optima[key][str(w)]["value"]
    else:
        theta, value = p.global_optimum(*OPTIMUM_INTERVAL)
    logy = reward_mode == "cost" and term is None
    marked, n_minima = _regime_minima(p, FIG10_THETAS, vals)
    curve = Curve(label, FIG10_THETAS, vals, (theta, sign * value), marked, annotate=True)
    entry = objective_settings(p, label=label, global_optimum={"theta": theta, "value": value},
                               local_optima=[t for t, _ in curve.local], n_local_optima=n_minima)
    return (f"{label}, $w$ = {w:g}", [curve], logy, None), entry


def fig10_policy_termination(study: Study) -> None:
    """Fig. 10: termination in policy optimization (rewards negated, so every panel is a cost), one row per w."""
    optima = study.summary["policy_optimum"]
    panels, entries = [], []
    for w in FIG10_WEIGHTS:
        for variant in TERMINATION_VARIANTS:
            panel, entry = _termination_panel(w, variant, optima)
            panels.append(panel)
            entries.append(entry)
    study.summary["policy_optimum_alive_bonus"] = {
        str(e["w"]): e["global_optimum"] for e in entries if e["alive_bonus"]}
    study.record("fig10_policy_term", theta_range=[FIG10_THETAS[0], FIG10_THETAS[-1]], weights=list(FIG10_WEIGHTS),
                 optimum_interval=list(OPTIMUM_INTERVAL), termination_threshold=TERMINATION, objectives=entries,
                 local_optima_rule="of the curve's local minima (off the plotted edge, below both neighbours), the "
                                   "best whose episodes mostly reach the termination angle and the best of the others")
    ylabels = ["mean episode cost" if v[0] == "cost" else "− mean episode reward" for v in TERMINATION_VARIANTS]
    study.figure("fig10_policy_term", _curve_figure(
        panels, ylabel=[f"{y} (lower is better)" for y in ylabels] * len(FIG10_WEIGHTS),
        n_cols=len(TERMINATION_VARIANTS), legend_curves=False,
        title=rf"Termination ($|\alpha| > {TERMINATION:g}$) in policy optimization: P-controller "
              rf"$\tau = \theta\alpha$, $T$ = {POLICY_HORIZON}, 10 initial angles in [−1, 1]; "
              rf"top $w$ = {FIG10_WEIGHTS[0]:g} (the paper's), bottom $w$ = {FIG10_WEIGHTS[1]:g}; rewards negated"))
