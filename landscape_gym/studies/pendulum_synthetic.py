"""The study's §10 figures on closed-form test functions: Fig. 19, 20 and 21.

- Fig. 19 (§10.1, eq 11, d = 3): isosurfaces of an ill-conditioned quadratic, random planes through its
  optimum, and each plane's isocontours with κ_2D ≤ κ.
- Fig. 20 (§10.2, eq 12): random slices of ``‖x_{:k}‖²`` for several k and d, with κ_2D.
- Fig. 21 (§10.3, eqs 19–20): bimodal and Rastrigin slices for several d, unit and mean-length directions,
  zoomed and wide.

Fig. 19 and 20 show one extent each: a quadratic is scale-free (``f(s·x) = s²·f(x)``), so every extent
shows the same contours and only the colour bar's numbers change.

Holds the builders :func:`fig19_isosurfaces`, :func:`fig20_quadratic`, :func:`fig21_multimodal` and their settings.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps

from landscape_gym.analysis import condition_number, hessian, kappa_2d, restrict_to_plane
from landscape_gym.grid.landscape import Landscape
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic, Rastrigin
from landscape_gym.plotting import ColorMapping, center_label, draw_contour, new_figure, style_context
from landscape_gym.plotting.style import marker_handles
from landscape_gym.studies.pendulum_common import Study, objective_settings, slice_grid_figure

__all__ = ["FIG19_EPS", "FIG19_EXTENT", "FIG19_K", "FIG19_LEVELS", "FIG20_EXTENT", "FIG21_EXTENTS",
           "fig19_isosurfaces", "fig20_quadratic", "fig21_multimodal"]

FIG19_DIM, FIG19_K = 3, 2
FIG19_EPS = 0.1
"""ε of eq 11 in Fig. 19: κ = 1/ε = 10, isosurfaces elongated 1/√ε ≈ 3.2 times along x₃ (the vertical axis),
enough to see the elongation and to keep three nested surfaces legible."""
FIG19_LEVELS = (0.25, 1.0, 2.25)
"""Values of the drawn isosurfaces (semi-axes √c, √c, √(c/ε): the largest reaches 4.7 along x₃)."""
FIG19_EXTENT = 5.0
"""Half-width of the planes and their slices: holds the largest isosurface's intersection on any plane."""
FIG19_PLANE_COLORS = ("C3", "C1", "C2")

FIG20_EXTENT = 1.0
"""Half-width of the Fig. 20 slices (a quadratic is scale-free: any extent shows the same contours)."""
FIG20_DIMS, FIG20_KS = (10, 100, 1000), (1, 2, 10)

# Fig. 21: zoomed ±1.5 holds Rastrigin's central basin and its nearest neighbours (minima one unit apart per
# coordinate) and the bimodal function's dominant mode; wide ±6 holds both bimodal modes on every plane through
# the origin and, at d = 2, the weaker mode seen from the dominant one (2√2 away), and shows Rastrigin's local
# minima returning farther out along unit directions (they sit at |α| ≈ √d / 2: d = 100 from about ±5).
# Rastrigin's wide slices use twice the resolution so its one-unit ripples are not aliased.
FIG21_EXTENTS = {"zoomed": 1.5, "wide": 6.0}
FIG21_DIMS = (2, 10, 100, 1000)


def _ellipsoid(c: float, weights: np.ndarray, n: int = 28) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface points of ``Σ wᵢ xᵢ² = c``."""
    t, p = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, 2 * n), indexing="ij")
    r = np.sqrt(c / weights)
    return r[0] * np.sin(t) * np.cos(p), r[1] * np.sin(t) * np.sin(p), r[2] * np.cos(t)


def _plane_ellipse(c: float, weights: np.ndarray, basis: np.ndarray, n: int = 200) -> np.ndarray:
    """Points (n, 3) of the intersection of ``Σ wᵢ xᵢ² = c`` with the plane spanned by ``basis`` (3, 2)."""
    a = basis.T @ np.diag(weights) @ basis
    lam, vec = np.linalg.eigh(a)
    t = np.linspace(0, 2 * np.pi, n)
    p = vec @ np.stack([np.sqrt(c / lam[0]) * np.cos(t), np.sqrt(c / lam[1]) * np.sin(t)])
    return (basis @ p).T


def _draw_isosurfaces(ax: Any, f: IllConditionedQuadratic, slices: list[Landscape]) -> None:
    cmap = colormaps["viridis_r"]
    for i, c in enumerate(FIG19_LEVELS):  # inner surfaces more opaque, so the outer ones do not hide them
        ax.plot_surface(*_ellipsoid(c, f.weights), color=cmap(i / len(FIG19_LEVELS)), linewidth=0, shade=True,
                        alpha=0.6 / (1 + 1.5 * i))
    e = FIG19_EXTENT
    for ls, color in zip(slices, FIG19_PLANE_COLORS, strict=False):
        a, b = np.meshgrid([-e, e], [-e, e], indexing="ij")
        pts = ls.plane.center[:, None, None] + a * ls.plane.u[:, None, None] + b * ls.plane.v[:, None, None]
        ax.plot_surface(pts[0], pts[1], pts[2], color=color, alpha=0.12, linewidth=0, shade=False)
        for c in FIG19_LEVELS:
            ring = _plane_ellipse(c, f.weights, ls.plane.basis)
            ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color=color, lw=1.3)
    ax.set_xlim(-e, e)
    ax.set_ylim(-e, e)
    ax.set_zlim(-e, e)
    ax.set_box_aspect((1, 1, 1), zoom=1.1)
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    ax.zaxis.set_rotate_label(False)
    ax.set_zlabel("$x_3$", labelpad=6)
    ax.tick_params(labelsize=8)
    ax.view_init(elev=25, azim=-140)  # no plane of seeds 0-2 seen within 30° of edge-on


def _fig19_figure(f: IllConditionedQuadratic, slices: list[Landscape], k2d: list[float], kappa: float) -> Any:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    with style_context():
        fig = new_figure(15.5, 5.3)
        grid = fig.add_gridspec(1, 4, width_ratios=(1.45, 1, 1, 1))
        ax3 = fig.add_subplot(grid[0, 0], projection="3d")
        _draw_isosurfaces(ax3, f, slices)
        ax3.set_title(rf"isosurfaces $f = c$ and {len(slices)} random planes")
        mapping = ColorMapping.over(slices, "linear")
        for i, (ls, k, color) in enumerate(zip(slices, k2d, FIG19_PLANE_COLORS, strict=False)):
            ax = fig.add_subplot(grid[0, i + 1])
            draw_contour(ax, ls, mapping=mapping, title=rf"plane {i + 1} (seed {ls.plane.seed}): "
                         rf"$\kappa_{{2D}}$ = {k:.3g} $\leq$ $\kappa$ = {kappa:.3g}")
            a, b = np.meshgrid(ls.alpha, ls.beta, indexing="ij")
            ax.contour(a, b, ls.values, levels=FIG19_LEVELS, colors=color, linewidths=1.6)
            for side in ax.spines.values():
                side.set_edgecolor(color)
                side.set_linewidth(1.8)
        cmap = colormaps["viridis_r"]
        handles = [Patch(color=cmap(i / len(FIG19_LEVELS)), alpha=0.5, label=f"isosurface $f$ = {c:g}")
                   for i, c in enumerate(FIG19_LEVELS)]
        handles += [Line2D([], [], color=c, lw=1.6, label=f"plane {i + 1} and its isocontours $f$ = c")
                    for i, c in enumerate(FIG19_PLANE_COLORS[:len(slices)])]
        handles += marker_handles(center_label(slices[0]))
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, fontsize=8)
        fig.suptitle(rf"Eq 11, $d$ = {f.dim}, $k$ = {f.k}, $\epsilon$ = {f.eps:g}: $f = \|\mathbf{{x}}_{{:k}}\|^2 + "
                     rf"\epsilon\|\mathbf{{x}}_{{k:}}\|^2$, $\kappa = 1/\epsilon$ = {kappa:.3g}; "
                     "\nthe 2D isocontours are the planes' intersections with the isosurfaces, so "
                     r"$\kappa_{2D} \leq \kappa$")
        fig.tight_layout(rect=(0.02, 0.07, 1, 1), w_pad=3.0)
    return fig


def fig19_isosurfaces(study: Study) -> None:
    """Fig. 19 (§10.1): isosurfaces of eq 11 in 3D with random planes, and each plane's isocontours and κ_2D
    (``summary["kappa_2d_quadratic"]``)."""
    f = IllConditionedQuadratic(FIG19_DIM, k=FIG19_K, eps=FIG19_EPS)
    h = hessian(f)
    kappa = condition_number(h)
    seeds = list(range(study.seed, study.seed + len(FIG19_PLANE_COLORS)))
    slices = [study.slice(f, s, FIG19_EXTENT, f"fig19_plane_seed{s}") for s in seeds]
    k2d = [kappa_2d(h, ls.plane) for ls in slices]
    study.summary["kappa_2d_quadratic"] = {
        "objective": f"eq 11, d={f.dim}, k={f.k}, eps={f.eps:g}", "kappa": kappa,
        "planes": [{"seed": s, "kappa_2d": k, "u": ls.plane.u.tolist(), "v": ls.plane.v.tolist()}
                   for s, k, ls in zip(seeds, k2d, slices, strict=False)]}
    study.record("fig19_isosurfaces", objective=objective_settings(f), extent=FIG19_EXTENT, seeds=seeds,
                 isosurface_levels=list(FIG19_LEVELS), center="optimum", kappa=kappa, kappa_2d=k2d)
    study.figure("fig19_isosurfaces", _fig19_figure(f, slices, k2d, kappa))


def _kappa_text(k: float) -> str:
    return r"$\kappa_{2D}$ = " + (r"$\infty$" if not np.isfinite(k) else f"{k:.3g}")


def fig20_quadratic(study: Study) -> None:
    """Fig. 20 (§10.2): random slices of ``‖x_{:k}‖²`` for several k and d, κ_2D of each (closed-form Hessian)."""
    rows: list[list[Landscape | None]] = []
    titles: list[list[str | None]] = []
    k2d: dict[str, Any] = {}
    for k in FIG20_KS:
        row, heads = [], []
        for d in FIG20_DIMS:
            if k > d:
                row.append(None)
                heads.append(None)
                continue
            f = IllConditionedQuadratic(d, k=k, eps=0.0)
            ls = study.slice(f, study.seed, FIG20_EXTENT, f"fig20_k{k}_d{d}")
            kk = condition_number(restrict_to_plane(np.diag(2.0 * f.weights), ls.plane))
            k2d[f"k{k}_d{d}"] = kk if np.isfinite(kk) else "inf"
            row.append(ls)
            heads.append(_kappa_text(kk))
        rows.append(row)
        titles.append(heads)
    study.summary["kappa_2d_eq12"] = k2d
    study.record("fig20_quadratic", extent=FIG20_EXTENT, seed=study.seed, center="optimum", eps=0.0,
                 dims=list(FIG20_DIMS), ks=list(FIG20_KS), kappa_2d=k2d)
    study.figure("fig20_quadratic", slice_grid_figure(
        rows, titles=titles, row_labels=[f"$k$ = {k}" for k in FIG20_KS],
        col_labels=[f"$d$ = {d}" for d in FIG20_DIMS], panel=2.9,
        title=r"Random slices of $\|\mathbf{x}_{:k}\|^2$ (eq 12): the visualized ill-conditioning is more "
              r"accurate with small $k$ (true $\kappa = \infty$ for $k < d$)"))


# (row label, direction normalization, center name, landscape file stem) of Fig. 21.
FIG21_ROWS = (("bimodal, at origin", "unit", "origin", "bimodal_origin"),
              ("bimodal, at mode", "unit", "optimum", "bimodal_mode"),
              ("Rastrigin, unit", "unit", "optimum", "rastrigin_unit"),
              ("Rastrigin, mean length", "mean_length", "optimum", "rastrigin_meanlen"))


def _fig21_objective(r: int, d: int) -> Any:
    return Bimodal(d, center_on="origin" if r == 0 else "mode") if r < 2 else Rastrigin(d)


def fig21_multimodal(study: Study) -> None:
    """Fig. 21 (§10.3): bimodal and Rastrigin slices for several d, unit and mean-length directions, each
    zoomed and wide."""
    rows: list[list[Landscape]] = []
    labels = []
    for r, (label, norm, center, stem) in enumerate(FIG21_ROWS):
        for which, e in FIG21_EXTENTS.items():
            res = 2 * study.resolution - 1 if (r >= 2 and which == "wide") else None
            suffix = "" if which == "zoomed" else "_wide"
            rows.append([study.slice(_fig21_objective(r, d), study.seed, e, f"fig21_{stem}_d{d}{suffix}",
                                     normalization=norm, center=center, resolution=res) for d in FIG21_DIMS])
            labels.append(f"{label}\n{which}")
    study.record("fig21_multimodal", extents=dict(FIG21_EXTENTS), seed=study.seed, dims=list(FIG21_DIMS),
                 rows=[{"function": lb, "normalization": n, "center": c} for lb, n, c, _ in FIG21_ROWS],
                 wide_rastrigin_resolution=2 * study.resolution - 1)
    study.figure("fig21_multimodal", slice_grid_figure(
        rows, row_labels=labels, col_labels=[f"$d$ = {d}" for d in FIG21_DIMS], panel=2.45,
        title="Multimodal test functions (eqs 19–20): multimodality fades with $d$ at a fixed extent\n"
              "(bimodal: plane through the origin, between the modes, or through the dominant mode; "
              "Rastrigin: unit or mean-length directions)"))

