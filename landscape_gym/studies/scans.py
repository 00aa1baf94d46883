"""Parameter scans behind the findings table (docs/findings.md): where the paper's claims hold, with numbers.

Each scan is a plain function, objective settings in and a JSON-ready dict of numbers out (no figures, no files):
:func:`kappa_scan` (§4–§6), :func:`policy_false_optimum_scan` (§3.2, Fig. 4, 6), :func:`policy_termination_scan`
(§7, Fig. 10), :func:`trajectory_multimodality_scan` (Fig. 2, 5), :func:`trajectory_termination_scan` (Fig. 9),
:func:`reward_flatness_scan` (§6), :func:`kappa_2d_scan` and :func:`multimodality_scan` (§10, Fig. 20, 21) and
:func:`cmaes_first_to_distance` (Fig. 11, §8). Helpers: :func:`threshold` (bisection) and
:func:`transitions` (where a yes/no answer changes along a grid). Local optima are counted by the package's one
rule (:mod:`landscape_gym.analysis.optima`): off the grid border, better than every neighbour, and, where the scan
names them *refined*, confirmed by :func:`~landscape_gym.analysis.optima.refined_optima`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from landscape_gym.analysis import (
    condition_number,
    hessian,
    local_optima,
    other_optima,
    refined_optima,
    restrict_to_plane,
)
from landscape_gym.common.deprecation import renamed_attributes
from landscape_gym.common.validation import check_array, check_int, check_number
from landscape_gym.envs.pendulum import PendulumParams, pendulum_step
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.pendulum import DEFAULT_INITIAL_ANGLES, PendulumPolicy, PendulumTrajectory
from landscape_gym.objectives.splines import catmull_rom_matrix
from landscape_gym.objectives.synthetic import Bimodal, Rastrigin

__all__ = ["cmaes_first_to_distance", "kappa_2d_scan", "kappa_scan", "multimodality_scan",
           "peak_angles", "policy_false_optimum_scan", "policy_termination_scan", "reward_flatness_scan", "threshold",
           "trajectory_multimodality_scan", "trajectory_termination_scan", "transitions"]

FALLEN = np.pi / 2  # |α| beyond which a pendulum counts as fallen (below horizontal)


def threshold(holds: Callable[[float], bool], low: float, high: float, *, log: bool = True,
              steps: int = 12) -> float | None:
    """The least parameter in ``[low, high]`` where ``holds`` is true, by bisection.

    ``holds`` must be false below and true above one boundary. Returns ``low`` if it holds there already, None
    if it does not hold at ``high``; else the boundary, within a factor ``(high/low) ** 2**-steps`` (``log``) or
    ``(high − low) · 2**-steps``.

    >>> round(threshold(lambda x: x >= 3.0, 1.0, 10.0), 2)
    3.0
    """
    low, high = check_number(low, "low", low=0 if log else None, low_open=log), check_number(high, "high")
    if not low < high:
        raise ValueError(f"`low` should be < `high`. Received {low}, {high}")
    if holds(low):
        return low
    if not holds(high):
        return None
    for _ in range(check_int(steps, "steps", low=1)):
        mid = float(np.sqrt(low * high)) if log else 0.5 * (low + high)
        low, high = (low, mid) if holds(mid) else (mid, high)
    return high


def transitions(xs: Sequence[float], flags: Sequence[bool], holds: Callable[[float], bool], *,
                steps: int = 6) -> list[dict[str, Any]]:
    """Where a yes/no answer changes along a grid: ``{"x", "to"}`` per change, ``x`` refined by :func:`threshold`
    inside its grid interval with ``holds`` (the answer at any x; ``flags`` are its answers on the grid ``xs``).
    """
    out = []
    for k in range(len(xs) - 1):
        if bool(flags[k]) != bool(flags[k + 1]):
            to = bool(flags[k + 1])
            x = threshold(lambda v, to=to: holds(v) == to, float(xs[k]), float(xs[k + 1]), steps=steps)
            out.append({"x": x, "to": to})
    return out


def _first(xs: Sequence[float], flags: Sequence[bool], holds: Callable[[float], bool]) -> float | None:
    """The least x where the answer turns yes (``xs[0]`` if it is yes from the start, None if never)."""
    return float(xs[0]) if flags[0] else next((t["x"] for t in transitions(xs, flags, holds) if t["to"]), None)


def peak_angles(thetas: np.ndarray, horizon: int, angles: np.ndarray, params: PendulumParams) -> np.ndarray:
    """(len(thetas), len(angles)) largest |α| of P-controller episodes without termination."""
    th = np.repeat(thetas, angles.size)
    alpha, omega = np.tile(angles, thetas.size), np.zeros(th.size)
    peak = np.abs(alpha)
    for _ in range(horizon):
        alpha, omega = pendulum_step(alpha, omega, th * alpha, params)
        peak = np.maximum(peak, np.abs(alpha))
    return peak.reshape(thetas.size, angles.size)


def kappa_scan(horizons: Sequence[int] = (10, 20, 50, 100, 200), *, steps_per_knot: int = 10,
               knots_horizon: int = 100, w: float = 1.0) -> dict[str, Any]:
    """κ at the optimum per T: ``{action_mode: {"kappa", "kappa_reward", "kappa_spline", "diagonal_share"}}``.

    ``kappa_spline`` is κ of the Hessian with respect to the knots of a Catmull-Rom spline with
    ``max(2, T // steps_per_knot)`` knots (§5.1); ``spline_basis_kappa`` is κ(MᵀM) of that spline's matrix,
    the conditioning the basis alone adds. ``diagonal_share`` is ‖diag H‖ / ‖H‖_F (1 for a separable problem).
    ``knots_scan``: κ at T = ``knots_horizon`` against the number of knots, and the most knots that still beat
    per-step actions.
    """
    steps_per_knot = check_int(steps_per_knot, "steps_per_knot", low=1)
    out: dict[str, Any] = {"w": w, "n_knots": {}, "spline_basis_kappa": {}}
    for mode in ("torque", "target_angle"):
        res: dict[str, Any] = {k: {} for k in ("kappa", "kappa_reward", "kappa_spline", "diagonal_share")}
        for T in horizons:
            T = check_int(T, "horizons", low=2)
            knots = min(T, max(2, T // steps_per_knot))
            h = hessian(PendulumTrajectory(T, mode, "cost", w=w))
            res["kappa"][str(T)] = condition_number(h)
            res["diagonal_share"][str(T)] = float(np.linalg.norm(np.diag(h)) / np.linalg.norm(h))
            res["kappa_reward"][str(T)] = condition_number(hessian(PendulumTrajectory(T, mode, "reward", w=w)))
            res["kappa_spline"][str(T)] = condition_number(hessian(PendulumTrajectory(T, mode, w=w, n_knots=knots)))
            m = catmull_rom_matrix(knots, T)
            out["n_knots"][str(T)], out["spline_basis_kappa"][str(T)] = knots, condition_number(m.T @ m)
        out[mode] = res
    knots = [k for k in (2, 3, 4, 5, 10, 20, 50) if k < knots_horizon]
    for mode in ("torque", "target_angle"):
        per_step = condition_number(hessian(PendulumTrajectory(knots_horizon, mode, w=w)))
        ks = {str(k): condition_number(hessian(PendulumTrajectory(knots_horizon, mode, w=w, n_knots=k)))
              for k in knots}
        out[mode]["knots_scan"] = {"horizon": knots_horizon, "per_step": per_step, "kappa": ks,
                                   "max_knots_better": max((k for k in knots if ks[str(k)] < per_step), default=None)}
    out["max_reward_cost_kappa_deviation"] = max(
        abs(out[m]["kappa_reward"][k] / out[m]["kappa"][k] - 1.0) for m in ("torque", "target_angle")
        for k in out[m]["kappa"])
    return out


def policy_false_optimum_scan(weights: Sequence[float] = tuple(np.logspace(-1, 4, 21)),
                              horizons: Sequence[int] = (50, 100, 200, 400), *,
                              thetas: Any = None, initial_angles: Any = DEFAULT_INITIAL_ANGLES,
                              reward_mode: str = "cost", termination: float | None = None) -> dict[str, Any]:
    """The P-controller's local optima over θ per T and w (Fig. 4), each marked falling or balancing.

    An optimum *falls* when most of its episodes reach |α| > π/2 (counted without termination). Per T: ``rows``
    (per w: the optima θ as ``minima``, which fall, the global θ and whether it falls), ``w_falling_minimum`` /
    ``w_falling_global`` (the least w with a falling local optimum besides a balancing one / with a falling global
    optimum, refined between grid points) and ``n_minima_at_w1``.
    """
    thetas = np.linspace(-1.0, 0.2, 1201) if thetas is None else check_array(thetas, "thetas", ndim=1)
    angles = check_array(initial_angles, "initial_angles", ndim=1)
    params = PendulumParams()
    out: dict[str, Any] = {"weights": [float(w) for w in weights], "theta_range": [thetas[0], thetas[-1]],
                           "theta_step": float(thetas[1] - thetas[0]),
                           "stabilizing_gain": -0.5 * params.length * params.gravity}
    for T in horizons:
        falls_at = np.mean(peak_angles(thetas, T, angles, params) > FALLEN, axis=1) > 0.5

        def row(w: float, T: int = T, falls_at: np.ndarray = falls_at) -> dict[str, Any]:
            f = PendulumPolicy(T, angles, reward_mode, w=float(w), termination=termination)
            vals = f(thetas[:, None])
            idx, g = np.flatnonzero(local_optima(vals, f.sense)), int(np.argmin(_signed(vals, f.sense)))
            return {"w": float(w), "minima": thetas[idx].round(4).tolist(), "falling": falls_at[idx].tolist(),
                    "global_theta": float(thetas[g]), "global_falls": bool(falls_at[g])}

        def mixed(r: dict[str, Any]) -> bool:
            return any(r["falling"]) and not all(r["falling"])

        rows = [row(w) for w in weights]
        out[str(T)] = {"rows": rows,
                       "w_falling_minimum": _first(weights, [mixed(r) for r in rows], lambda w: mixed(row(w))),
                       "w_falling_global": _first(weights, [r["global_falls"] for r in rows],
                                                  lambda w: row(w)["global_falls"]),
                       "n_minima_at_w1": len(min(rows, key=lambda r: abs(np.log(r["w"])))["minima"])}
    return out


def _policy_optimum(f: PendulumPolicy, thetas: np.ndarray, termination: float) -> dict[str, Any]:
    vals = f(thetas[:, None])
    g = int(np.argmin(vals))
    term = np.mean(peak_angles(thetas, f.horizon, f.initial_angles, f.params) > termination, axis=1)
    idx = np.flatnonzero(local_optima(vals) & (term > 0.5))  # minima where most episodes terminate
    best = int(idx[np.argmin(vals[idx])]) if idx.size else None
    return {"global_theta": float(thetas[g]), "global_value": float(vals[g]), "global_terminates": float(term[g]),
            "n_terminating_minima": int(idx.size), "best_terminating_theta": None if best is None else
            float(thetas[best]), "best_terminating_value": None if best is None else float(vals[best])}


def policy_termination_scan(weights: Sequence[float] = tuple(np.logspace(-2, 1, 13)),
                            bonuses: Sequence[float] = (0.0, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0), *,
                            horizon: int = 200, termination: float = 2.0, bonus_w: float = 0.1,
                            thetas: Any = None) -> dict[str, Any]:
    """The P-controller cost with termination at |α| > ``termination`` (§7, Fig. 10).

    ``by_w``: per w, the global optimum (θ, value, fraction of its episodes that terminate) and the minima
    where most episodes terminate (count, best θ and value). ``w_jumps``: where along w the global optimum
    changes between terminating and balancing (``to``: True when it balances from there on). ``by_bonus``: the
    same at w = 1 and ``bonus_w`` per alive bonus; ``bonus_back``: the least bonus at which the optimum at
    ``bonus_w`` balances again (bisection).
    """
    thetas = np.linspace(-1.0, 6.0, 1401) if thetas is None else check_array(thetas, "thetas", ndim=1)
    termination = check_number(termination, "termination", low=0, low_open=True)

    def opt(w: float, bonus: float = 0.0) -> dict[str, Any]:
        f = PendulumPolicy(horizon, w=float(w), termination=termination, alive_bonus=float(bonus))
        return _policy_optimum(f, thetas, termination)

    def balances(w: float, bonus: float = 0.0) -> bool:
        return opt(w, bonus)["global_terminates"] < 0.5

    by_w = [{"w": float(w), **opt(w)} for w in weights]
    by_bonus = {str(w): [{"bonus": float(b), **opt(w, b)} for b in bonuses] for w in (1.0, bonus_w)}
    return {"horizon": horizon, "termination": termination, "theta_range": [thetas[0], thetas[-1]],
            "theta_step": float(thetas[1] - thetas[0]), "by_w": by_w,
            "w_jumps": transitions(weights, [r["global_terminates"] < 0.5 for r in by_w], balances),
            "by_bonus": by_bonus, "bonus_w": bonus_w,
            "bonus_back": threshold(lambda b: balances(bonus_w, b), 1e-3, float(max(bonuses)))}


def _signed(values: np.ndarray, sense: str) -> np.ndarray:
    return values if sense == "min" else -values  # lower is better


def _convex_share(s: np.ndarray) -> float:
    """Share of interior grid points where the finite-difference 2×2 Hessian of ``s`` is positive semidefinite."""
    fxx = s[2:, 1:-1] - 2 * s[1:-1, 1:-1] + s[:-2, 1:-1]
    fyy = s[1:-1, 2:] - 2 * s[1:-1, 1:-1] + s[1:-1, :-2]
    fxy = 0.25 * (s[2:, 2:] - s[2:, :-2] - s[:-2, 2:] + s[:-2, :-2])
    tol = 1e-12 * float(np.nanmax(np.abs(s)))
    return float(np.mean((fxx >= -tol) & (fyy >= -tol) & (fxx * fyy - fxy**2 >= -tol * tol)))


def _other_optima(f: PendulumTrajectory, ls: Any) -> int:
    """The refined local optima of ``ls`` besides the one at its center (:func:`other_optima`): separate
    basins, where the grid's other optima are points along a narrow valley that refinement slides off."""
    return len(other_optima(refined_optima(f, ls), ls))


def _slice_stats(f: PendulumTrajectory, extent: float, resolution: int, seed: int, n_rays: int) -> dict[str, Any]:
    plane = random_plane(f.center, seed=seed)
    ls = evaluate(f, plane, extent=extent, resolution=resolution, batch_size=resolution * resolution)
    ang, r = np.linspace(0.0, 2 * np.pi, n_rays, endpoint=False), np.linspace(0.0, extent, 101)
    a, b = np.outer(np.cos(ang), r).reshape(-1, 1), np.outer(np.sin(ang), r).reshape(-1, 1)
    rays = _signed(f(f.center + a * plane.u + b * plane.v).reshape(n_rays, r.size), f.sense)
    tol = 1e-9 * float(np.abs(rays).max())
    return {"grid_optima": int(local_optima(ls.values, ls.sense).sum()), "other_optima": _other_optima(f, ls),
            "rays_rising": float(np.mean(np.all(np.diff(rays, axis=1) >= -tol, axis=1))),
            "convex_share": _convex_share(_signed(ls.values, ls.sense))}


def trajectory_multimodality_scan(horizons: Sequence[int] = (10, 20, 50, 100, 200),
                                  extents: Sequence[float] = (0.5, 2.0, 8.0), *, seeds: Sequence[int] = (0, 1, 2, 3),
                                  resolution: int = 51) -> dict[str, Any]:
    """Torque-action trajectory slices through the optimum per T, extent and cost/reward (§4, Fig. 2, 5, 8): the
    grid's local optima (``grid_optima``) and the refined ones besides the center (``other_optima``, see
    :func:`trajectory_termination_scan`), summed over ``seeds``."""
    out: dict[str, Any] = {"seeds": list(seeds), "extents": [float(e) for e in extents]}
    for T, mode in ((T, m) for T in horizons for m in ("cost", "reward")):
        f, rows = PendulumTrajectory(T, "torque", mode), out.setdefault(f"{mode}_T{T}", [])
        for e in extents:
            lss = [evaluate(f, random_plane(f.center, seed=s), extent=float(e), resolution=resolution,
                            batch_size=resolution**2) for s in seeds]
            rows.append({"extent": float(e), "grid_optima": sum(int(local_optima(ls.values, ls.sense).sum())
                                                                for ls in lss),
                         "other_optima": sum(_other_optima(f, ls) for ls in lss)})
    return out


def trajectory_termination_scan(bonuses: Sequence[float] = (0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0), *,
                                horizon: int = 100, termination: float = 2.0, extent: float = 4.0,
                                resolution: int = 51, seed: int = 0, n_rays: int = 64) -> dict[str, Any]:
    """Torque trajectory slices with and without termination (§7, Fig. 9), centred on the optimum. Per variant:
    ``grid_optima`` (the local optima of a ``resolution``² slice), ``other_optima`` (those that survive
    refinement, the one at the center excluded: separate basins), ``rays_rising`` (the share of ``n_rays`` rays
    out of the center along which the objective never gets better) and ``convex_share`` (locally convex share).

    ``bonus_no_other_optima`` / ``bonus_all_rays_rise``: the least alive bonus (bisection) at which the slice
    with termination has no optimum besides the center / every ray rises.
    """
    def stats(reward_mode: str, term: float | None, bonus: float = 0.0) -> dict[str, Any]:
        f = PendulumTrajectory(horizon, "torque", reward_mode, termination=term, alive_bonus=float(bonus))
        return _slice_stats(f, extent, resolution, seed, n_rays)

    out: dict[str, Any] = {"horizon": horizon, "termination": termination, "extent": extent, "seed": seed,
                           "cost": stats("cost", None), "reward": stats("reward", None),
                           "reward_termination": stats("reward", termination),
                           "cost_termination": [{"bonus": float(b), **stats("cost", termination, b)} for b in bonuses]}
    top = float(max(bonuses))
    out["bonus_no_other_optima"] = threshold(lambda b: stats("cost", termination, b)["other_optima"] == 0,
                                                1e-2, top, steps=8)
    out["bonus_all_rays_rise"] = threshold(lambda b: stats("cost", termination, b)["rays_rising"] == 1.0,
                                           1e-2, top, steps=8)
    return out


def reward_flatness_scan(extents: Sequence[float] = (0.5, 2.0, 4.0, 16.0, 64.0, 256.0),
                         horizons: Sequence[int] = (10, 100), *, tolerances: Sequence[float] = (0.01, 0.1),
                         resolution: int = 51, seed: int = 0) -> dict[str, Any]:
    """Per T, extent and cost/reward (torque actions, §6): ``flat[tol]``, the share of the slice within ``tol`` of
    the slice's value range from its worst value, and ``convex_share`` (the rest of the slice is non-convex).

    ``extent_half_flat[T][tol]``: the least extent of the grid at which the reward's flat share exceeds one half.
    """
    out: dict[str, Any] = {"extents": [float(e) for e in extents], "seed": seed, "extent_half_flat": {}}
    for T in horizons:
        for mode in ("cost", "reward"):
            f = PendulumTrajectory(T, "torque", mode)
            rows = out[f"{mode}_T{T}"] = []
            for e in extents:
                ls = evaluate(f, random_plane(f.center, seed=seed), extent=float(e), resolution=resolution,
                              batch_size=resolution * resolution)
                s = _signed(ls.values, ls.sense)
                worst, best = float(s.max()), float(s.min())
                rows.append({"extent": float(e), "convex_share": _convex_share(s),
                             "flat": {str(t): float(np.mean(s >= worst - t * (worst - best))) for t in tolerances}})
        out["extent_half_flat"][str(T)] = {str(t): next((r["extent"] for r in out[f"reward_T{T}"]
                                                         if r["flat"][str(t)] > 0.5), None) for t in tolerances}
    return out


def kappa_2d_scan(dims: Sequence[int] = (10, 100, 1000), ks: Sequence[int] = (1, 2, 5, 10), *,
                  eps: Sequence[float] = (0.0, 0.01), n_planes: int = 50,
                  pendulum_horizon: int = 100) -> dict[str, Any]:
    """κ_2D of random unit planes through the optimum of ``||x_{:k}||² + ε||x_{k:}||²`` (§10.1–10.2), in closed
    form (the Hessian is diagonal), and of the pendulum torque cost at T = ``pendulum_horizon``.

    Per ε, k and d (k ≤ d): the median κ_2D, the largest κ_2D / κ and the share of infinite κ_2D.
    """
    n_planes = check_int(n_planes, "n_planes", low=1)
    out: dict[str, Any] = {"n_planes": n_planes}
    for e in eps:
        res = out[f"eps={e:g}"] = {}
        for k in ks:
            for d in dims:
                if k > d:
                    continue
                h = np.diag(np.r_[np.full(k, 2.0), np.full(d - k, 2.0 * e)])
                kappa = condition_number(h)
                k2 = np.array([condition_number(restrict_to_plane(h, random_plane(np.zeros(d), seed=s)))
                               for s in range(n_planes)])
                finite = k2[np.isfinite(k2)]
                res[f"k={k},d={d}"] = {"kappa": kappa, "median_kappa_2d": float(np.median(k2)),
                                       "share_infinite": float(np.mean(~np.isfinite(k2))), "max_ratio":
                                       float(finite.max() / kappa) if finite.size and np.isfinite(kappa) else None}
    h = hessian(PendulumTrajectory(pendulum_horizon))
    k2 = [condition_number(restrict_to_plane(h, random_plane(np.zeros(len(h)), seed=s))) for s in range(n_planes)]
    out["pendulum"] = {"horizon": pendulum_horizon, "kappa": condition_number(h), "max_kappa_2d": float(np.max(k2))}
    return out


def multimodality_scan(dims: Sequence[int] = (2, 10, 100, 1000), seeds: Sequence[int] = (0, 1, 2, 3), *,
                       extent: float = 3.0, resolution: int = 51) -> dict[str, Any]:
    """Interior local optima of Fig. 21's slices per d, median over ``seeds``: Rastrigin with unit and mean-length
    directions (minima), the bimodal function centred at the origin and at its dominant mode (maxima)."""
    cases = {"rastrigin_unit": (Rastrigin, {}, "unit"), "rastrigin_mean_length": (Rastrigin, {}, "mean_length"),
             "bimodal_origin": (Bimodal, {"center_on": "origin"}, "unit"), "bimodal_mode": (Bimodal, {}, "unit")}
    out: dict[str, Any] = {"dims": [int(d) for d in dims], "extent": extent, "seeds": list(seeds)}
    for name, (cls, kw, norm) in cases.items():
        out[name] = []
        for f in (cls(d, **kw) for d in dims):
            n = [int(local_optima(evaluate(f, random_plane(f.center, seed=s, normalization=norm), extent=extent,
                                              resolution=resolution, batch_size=resolution**2).values, f.sense).sum())
                 for s in seeds]
            out[name].append(float(np.median(n)))
    return out


def cmaes_first_to_distance(results: dict[str, Any], threshold_distance: float = 1e-2) -> dict[str, Any]:
    """From Fig. 11's ``results`` (``{"<cost|reward>/<action>/T<T>": {"mean_distance": [...], "distance": runs}}``):
    per T and formulation, the first generation (1-based) whose mean distance is below ``threshold_distance``
    (None if never), the runs that get there, and the final mean distance; ``first[T]`` lists the fastest (ties
    included; empty if none gets there)."""
    threshold_distance = check_number(threshold_distance, "threshold_distance", low=0, low_open=True)
    out: dict[str, Any] = {"threshold": threshold_distance, "first": {}}
    for key, res in results.items():
        kind, action, horizon = key.split("/")
        mean, runs = np.asarray(res["mean_distance"], dtype=float), np.asarray(res["distance"], dtype=float)
        below = np.flatnonzero(mean < threshold_distance)
        out.setdefault(horizon, {})[f"{kind}/{action}"] = {
            "generation": int(below[0]) + 1 if below.size else None, "final_mean_distance": float(mean[-1]),
            "runs_below": int(np.sum(runs.min(axis=1) < threshold_distance)), "runs": int(runs.shape[0])}
    for horizon in [k for k in out if k.startswith("T")]:
        reached = {f: r["generation"] for f, r in out[horizon].items() if r["generation"] is not None}
        out["first"][horizon] = sorted(f for f, g in reached.items() if g == min(reached.values()))
    return out


__getattr__ = renamed_attributes(__name__, {"interior_optima": (
    local_optima, "landscape_gym.analysis.local_optima (which leaves the grid border out, as interior_optima did)")},
    since="0.3")
