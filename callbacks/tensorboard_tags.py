"""The TensorBoard tag layout of landscapes: which items a slice writes, what each means, how the dashboard groups them.

Holds:

- :data:`TAGS`, :data:`SCALAR_TAGS`: the items :meth:`LandscapeTensorBoardWriter.log
  <landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter.log>` writes for every slice;
  :data:`DIAGNOSTIC_TAGS` those it adds where the points are episodes
  (:func:`landscape_gym.objectives.diagnostics.summarize`); :data:`PROBE_TAGS` those of the opt-in health probes and of
  Hessian planes; :data:`PATH_TAGS` the images of the optimizer's path; :data:`FINAL_SLICE_TAG`, :data:`SUMMARY_TAG`:
  the final slice's image and its table; :data:`RESULT_TAGS`, :data:`FINAL_SCALAR_PREFIX`: the final results the HParams
  tab shows.
- :func:`image_group`, :func:`image_tag`: where the pictures go. TensorBoard's Time Series and Images dashboards
  group tags by their first path component and order the groups and the cards in them by tag name, capitals
  before lowercase letters (``compareTagNames`` of its frontend). So the slices go to the capitalized prefix,
  ``Landscape/slice`` first, then ``Landscape/slice_final`` and the path's ``Landscape/slice_path*``: the first
  cards a user sees, before SB3's ``rollout/``, the CLI's ``charts/`` and the numbers under ``landscape/``.
- :data:`TAG_DESCRIPTIONS`: the one table of tag descriptions (the line TensorBoard shows beside a chart, an image
  or a mesh), by name under the prefix; :func:`describe` looks a tag up.
- :func:`landscape_scalars`: the scalars of one landscape as a plain dict (what ``log`` writes).
- :func:`summary_markdown`: the final slice's numbers as one markdown table (TensorBoard's Text tab).
- :func:`custom_scalars_layout`: the Custom Scalars tab (landscape values beside the return, the landscape's health,
  its episodes, the cost of the slices), one unit per chart, only the charts a run has data for.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from landscape_gym.analysis.health import HEALTH_DESCRIPTIONS, PROBE_HEALTH, grid_health
from landscape_gym.grid.landscape import Landscape
from landscape_gym.objectives.diagnostics import summarize

__all__ = [
    "DIAGNOSTIC_TAGS",
    "FINAL_SCALAR_PREFIX",
    "FINAL_SLICE_TAG",
    "HPARAMS_RUN",
    "PATH_TAGS",
    "PROBE_TAGS",
    "RESULT_TAGS",
    "SCALAR_TAGS",
    "SUMMARY_TAG",
    "TAGS",
    "TAG_DESCRIPTIONS",
    "custom_scalars_layout",
    "describe",
    "image_group",
    "image_tag",
    "landscape_scalars",
    "summary_markdown",
]

SCALAR_TAGS: tuple[str, ...] = (
    "center_value", "best_value", "best_offset_a", "best_offset_b", "kappa_2d", "local_optima",
    "local_optima_blurred", "roughness", "eval_seconds", "evaluated_fraction",
)
TAGS: tuple[str, ...] = ("slice", "mesh", *SCALAR_TAGS)
"""What :meth:`~landscape_gym.callbacks.tensorboard.LandscapeTensorBoardWriter.log` writes of every slice: the
image (under :func:`image_group`), the mesh (with ``log_mesh=True``) and the scalars (under the prefix)."""
FINAL_SLICE_TAG = "slice_final"
"""Name (under :func:`image_group`) of the final slice's image; its mesh is ``<prefix>/mesh_final``."""
SUMMARY_TAG = "summary"
"""Name (under :func:`image_group`) of the final slice's table of numbers (the Text tab)."""
HPARAMS_RUN = "hparams"
"""Folder (a run of its own, inside the writer's) of the HParams entry and of the final results: the HParams tab
takes its metrics from the scalars of a session's run and its sub-runs, so only :data:`RESULT_TAGS` are there."""
FINAL_SCALAR_PREFIX = "result/final_"
"""Tags of the final slice's numbers in the HParams tab: ``result/final_center_value``, ..."""
RESULT_TAGS: tuple[str, ...] = ("result/best_return", "result/final_center_value", "result/final_best_value",
                                "result/final_kappa_2d")
"""The HParams tab's metrics: the run's best return (the CLI's) and the final slice's center and best values and
κ_2D."""
DIAGNOSTIC_TAGS: tuple[str, ...] = ("mean_length", "mean_terminated", "mean_std", "mean_stderr", "max_stderr",
                                    "relative_stderr", "total_steps")
"""Scalars of a slice whose points are episodes (policy and trajectory objectives), where they have a value."""
PROBE_TAGS: tuple[str, ...] = (*(name for names in PROBE_HEALTH.values() for name in names),
                               "hessian_eigenvalue_u", "hessian_eigenvalue_v", "hessian_kappa", "analytics_seconds")
"""Scalars of the opt-in health probes (``health=``) and of Hessian planes (``directions="hessian"``)."""
PATH_TAGS: tuple[str, ...] = ("path", "path_random", "path_line")
"""Images of the optimizer's path at the end of training: on its PCA plane, on the run's random plane, and the
line from its first to its final point."""

TAG_DESCRIPTIONS: dict[str, str] = {
    "slice": ("The slice around the current parameters: filled contours of the objective over the plane coordinates "
              "(α, β), the surface beside them with `surface=True`; the star is the center (named in the legend: the "
              "current policy, the CMA-ES mean), the red ring the best grid point. With a fixed colour scale "
              "(`color_limits`) a colour means the same value at every step."),
    FINAL_SLICE_TAG: ("The final slice, after training, around the trained policy or the best solution found "
                      "(often finer than the slices during training), on the run's colour scale."),
    SUMMARY_TAG: "The final slice's numbers in one table, each with what it means.",
    "mesh": ("The slice as a 3D surface: height and colour are the objective over the plane coordinates (a, b); "
             "every mesh of a run on the run's colour scale and one height scale (the colour limits: the same "
             "height is the same value at every step)."),
    "mesh_final": "The final slice as a 3D surface, on the same colour and height scale as the run's meshes.",
    "result/best_return": "Best return of the run (the best episode of training, or the best solution found).",
    "center_value": "Objective at the slice center, i.e. at the current parameters (mean return, or cost).",
    "best_value": "Best objective on the slice grid (highest return, or lowest cost).",
    "best_offset_a": "Plane coordinate a of the best grid point (0 when the center is best).",
    "best_offset_b": "Plane coordinate b of the best grid point (0 when the center is best).",
    "local_optima": "Number of local optima on the slice grid, its border left out (1 for a single basin; many means a "
                    "rugged landscape).",
    **HEALTH_DESCRIPTIONS,
    "hessian_eigenvalue_u": "Hessian eigenvalue along the slice's u (the largest |curvature| found by Lanczos).",
    "hessian_eigenvalue_v": "Hessian eigenvalue along the slice's v (the other end of the spectrum).",
    "hessian_kappa": ("κ of the Hessian from its extreme eigenvalues (Lanczos): the full condition number, where a "
                      "random slice's κ_2D only bounds it from below (itself a lower bound where the two ends differ "
                      "in sign)."),
    "mean_length": "Mean episode length over the slice's points (control steps).",
    "mean_terminated": ("Mean fraction of episodes that terminated (fell) rather than ran to the time limit: how "
                        "much of the slice lies past an early-termination cliff."),
    "mean_std": "Mean standard deviation of the episode returns at a point (where its episodes differ).",
    "mean_stderr": "Mean standard error of the points' mean returns (the noise of the slice's values).",
    "max_stderr": "Largest standard error of a point's mean return on the slice.",
    "relative_stderr": ("Mean standard error over the slice's range: well below 1, the slice's shapes stand above the "
                        "noise; near 1, they may be noise (raise `n_episodes`)."),
    "total_steps": "Control steps simulated for the slice.",
    "path": ("The optimizer's path on the plane of its two principal components through the final point (Li et al. "
             "2018): every snapshot at its exact projection, filled by its distance off the plane."),
    "path_random": ("The same path on the run's random plane: most of it lies off such a plane, which the fill of the "
                    "snapshots shows."),
    "path_line": ("The objective on the straight line from the first to the final snapshot of the path (Goodfellow "
                  "et al. 2015), with its cliffs: a bump or a fall on it is a barrier the optimizer went around."),
    "eval_seconds": "Wall-clock seconds the slice took to evaluate.",
    "analytics_seconds": ("Wall-clock seconds of the slice's Hessian plane and health probes, before the grid "
                          "(`max_eval_seconds` caps the grid only)."),
    "evaluated_fraction": "Fraction of the grid points evaluated (below 1 when a time budget cut the slice).",
    "sigma": "CMA-ES step size at the slice's generation.",
    "skipped": ("Slices skipped so far (a time budget, a full queue, an unchanged policy, an error, a path plane that "
                "cannot hold the path); each reason is also warned about once."),
    "errors": "Slices that failed so far (the error is in the text tab); training went on.",
    "error": "The error of the last failed slice.",
}
"""One line per landscape tag, by its name under the prefix (the final slice's scalars reuse these)."""


def image_group(prefix: str = "landscape") -> str:
    """The tag group of the pictures: the prefix capitalized (``"Landscape"``), which TensorBoard lists first.

    Example:
        >>> image_group("landscape"), image_tag("slice"), image_tag("path")
        ('Landscape', 'Landscape/slice', 'Landscape/slice_path')
    """
    return prefix[:1].upper() + prefix[1:]


def image_tag(name: str, prefix: str = "landscape") -> str:
    """The full tag of a picture: ``slice``, :data:`FINAL_SLICE_TAG`, :data:`SUMMARY_TAG`, or one of
    :data:`PATH_TAGS` (``path`` is ``Landscape/slice_path``: after the slices, in name order)."""
    return f"{image_group(prefix)}/{'slice_' + name if name in PATH_TAGS else name}"


def describe(tag: str, prefix: str = "landscape") -> str | None:
    """The description of ``tag``: full (``"landscape/kappa_2d"``, ``"Landscape/slice"``) or a name under the
    prefix (``"kappa_2d"``).

    Example:
        >>> describe("result/final_best_value")
        'Final slice: Best objective on the slice grid (highest return, or lowest cost).'
        >>> describe("rollout/ep_rew_mean") is None
        True
    """
    for group in (prefix, image_group(prefix)):
        if tag.startswith(group + "/"):
            tag = tag[len(group) + 1:]
            break
    if tag.startswith("slice_") and tag[len("slice_"):] in PATH_TAGS:
        tag = tag[len("slice_"):]
    if tag.startswith(FINAL_SCALAR_PREFIX) and tag[len(FINAL_SCALAR_PREFIX):] in TAG_DESCRIPTIONS:
        return "Final slice: " + TAG_DESCRIPTIONS[tag[len(FINAL_SCALAR_PREFIX):]]
    return TAG_DESCRIPTIONS.get(tag)


def custom_scalars_charts(prefix: str = "landscape") -> dict[str, tuple[str, ...]]:
    """The Custom Scalars charts, ``{title: tags}``: one unit per chart (the title names it)."""
    p = prefix
    return {
        "return: training's, and the slice's center and best (objective units)": (
            "charts/best_return", "rollout/ep_rew_mean", "eval/mean_reward", f"{p}/center_value", f"{p}/best_value"),
        "conditioning: κ_2D, Hessian κ (ratio of curvatures)": (f"{p}/kappa_2d", f"{p}/hessian_kappa"),
        "top Hessian eigenvalue (curvature, objective units per unit²)": (f"{p}/top_curvature",),
        "local optima on the slice, after blur, cliffs on the gradient line (counts)": (
            f"{p}/local_optima", f"{p}/local_optima_blurred", f"{p}/gradient_cliffs"),
        "roughness: total variation over the range (1: a plane, 2: one basin)": (f"{p}/roughness",),
        "episodes terminated on the slice (fraction)": (f"{p}/mean_terminated",),
        "relative standard error of the values (fraction of the slice's range)": (f"{p}/relative_stderr",),
        "top-curvature residual (fraction of the eigenvalue)": (f"{p}/top_curvature_residual",),
        "best point on the slice (plane coordinates a, b)": (f"{p}/best_offset_a", f"{p}/best_offset_b"),
        "seconds per slice (grid; probes and Hessian plane)": (f"{p}/eval_seconds", f"{p}/analytics_seconds"),
        "evaluated fraction of the grid": (f"{p}/evaluated_fraction",),
        "slices skipped and failed so far (counts)": (f"{p}/skipped", f"{p}/errors"),
    }


def custom_scalars_layout(prefix: str = "landscape", tags: Any = None) -> dict[str, dict[str, list[Any]]]:
    """The Custom Scalars tab's layout: ``{category: {chart title: ["Multiline", [tag regexes]]}}``.

    The format of ``SummaryWriter.add_custom_scalars``; each regex is anchored (TensorBoard matches from a tag's
    start). Charts of :func:`custom_scalars_charts`, one unit each; with ``tags`` (the tags that have data: a
    finite value other than 0), only the charts with one of them, so no chart of a run is empty (TensorBoard merges
    the layouts of the runs it shows, chart by chart). The return chart names CMA-ES's (``charts/best_return``)
    and SB3's tags (``rollout/ep_rew_mean``, ``eval/mean_reward``).

    Example:
        >>> list(custom_scalars_layout(tags={"landscape/kappa_2d"})["landscape: over training"])
        ['conditioning: κ_2D, Hessian κ (ratio of curvatures)']
    """
    have = None if tags is None else set(tags)
    charts = {title: ["Multiline", [f"^{re.escape(t)}$" for t in names]]
              for title, names in custom_scalars_charts(prefix).items()
              if have is None or have.intersection(names)}
    return {f"{prefix}: over training": charts}


def summary_markdown(scalars: dict[str, float], *, title: str = "", facts: dict[str, str] | None = None,
                     prefix: str = "landscape") -> str:
    """The final slice's numbers as one markdown table (quantity, value), after ``title`` and the ``facts`` (run,
    step, plane, grid) as a bullet list, with what each quantity means below it: what TensorBoard's Text tab
    shows under :data:`SUMMARY_TAG` (a narrow table, so that no number is broken across lines).

    Example:
        >>> print(summary_markdown({"center_value": 1.5}, title="Final slice"))
        **Final slice**
        <BLANKLINE>
        | quantity | value |
        |---|---:|
        | center_value | 1.5 |
        <BLANKLINE>
        - center_value: Objective at the slice center, i.e. at the current parameters (mean return, or cost).
    """
    lines = [f"**{title}**", ""] if title else []
    for key, fact in (facts or {}).items():
        lines.append(f"- {key}: {fact}")
    if facts:
        lines.append("")
    lines += ["| quantity | value |", "|---|---:|"]
    for name, value in scalars.items():
        lines.append(f"| {name} | {'NaN' if not math.isfinite(value) else f'{value:.5g}'} |")
    lines.append("")
    for name in scalars:
        meaning = describe(name, prefix)
        if meaning:
            lines.append(f"- {name}: {meaning}")
    return "\n".join(lines)


def landscape_scalars(landscape: Landscape, eval_seconds: float | None = None) -> dict[str, float]:
    """The scalar summary of a slice: center and best values, best offset, the grid's health
    (:func:`landscape_gym.analysis.health.grid_health`), optimum count, timing, and the episodes' diagnostics where the
    slice has them (:data:`DIAGNOSTIC_TAGS`).

    Example:
        >>> from landscape_gym.objectives.synthetic import IllConditionedQuadratic
        >>> from landscape_gym.grid.planes import random_plane
        >>> from landscape_gym.grid.landscape import evaluate
        >>> f = IllConditionedQuadratic(dim=4, k=1, eps=0.0)
        >>> s = landscape_scalars(evaluate(f, random_plane(f.center, seed=0), resolution=5))
        >>> s["center_value"], s["best_offset_a"], s["local_optima"]
        (0.0, 0.0, 1.0)
    """
    from landscape_gym.analysis import count_local_optima

    finite = np.isfinite(landscape.values)
    out: dict[str, float] = {"center_value": landscape.center_value}
    if finite.any():
        out["best_value"] = landscape.best_value
        out["best_offset_a"], out["best_offset_b"] = landscape.best_offset
    else:
        out["best_value"] = out["best_offset_a"] = out["best_offset_b"] = math.nan
    health = grid_health(landscape)
    out["kappa_2d"] = health["kappa_2d"]
    out["local_optima"] = float(count_local_optima(landscape))
    out["local_optima_blurred"], out["roughness"] = health["local_optima_blurred"], health["roughness"]
    if eval_seconds is None:
        eval_seconds = landscape.metadata.get("eval_seconds", math.nan)
    out["eval_seconds"] = float(eval_seconds)
    out["evaluated_fraction"] = float(finite.mean())
    out.update({k: v for k, v in summarize(landscape).items() if k in DIAGNOSTIC_TAGS})
    return {k: float(v) for k, v in out.items()}
