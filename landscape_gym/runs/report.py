"""A run's offline HTML page: one self-contained file of a run, or of a sweep side by side (``landscape-gym-report``).

Holds:

- :func:`write_report`: run folders -> one HTML file, written atomically. Per run: a 2D slice with a step slider
  over every slice of the run (the final slice last), the value, α and β under the mouse, the same slice as a 3D
  surface, the animation of the slices as a GIF download, and the run's config. The sliders of the runs are
  linked: moving one moves the others to their slice nearest in training step. Below them, the scalars over
  training, one chart per quantity, each with its legend, every run in one colour of its own in every chart.
- :func:`report_runs`: the runs a folder stands for (the run itself, or every run of a multirun sweep).
- :func:`value_kind` and :func:`value_description`: the kind of value a slice holds (its colour scale is shared by
  every slice of that kind in the report) and what the value is, in words.
- :func:`run_colors`: one distinct colour per run.

The console script ``landscape-gym-report`` is :func:`landscape_gym.cli.report.main`.

Shared scales: every slice of one kind of value (:func:`value_kind`: the quantity, which way is better, the env)
of every run is drawn on one colour scale and one height axis, so a colour means the same value in every run and
at every step. A trajectory's return (CMA-ES: ``"return"``, one open-loop episode of an action sequence) and a
policy's mean return over N episodes (``"mean return"``) of the same env are one kind: the same return, on one
scale; each run's panel says which of the two it shows. (The objectives keep their own labels: a label is part of
an objective's ``metadata()``, which fingerprints chunk stores, so renaming it would refuse to resume existing
stores.)

Why plotly: a maintained library whose whole plotly.js bundle (about 4.8 MB) is inlined once in the page's head,
so the page works from a file with no server and no internet; its heatmaps show the value under the mouse, its 3D
surfaces rotate, its line charts have legends. The slices travel as float32 arrays (base64, 5.3 bytes a value),
so that a sweep of 4 runs stays under 6 MB. A ``Content-Security-Policy`` in the page forbids every request to
elsewhere (``default-src 'none'``: no script, style, image, font or connection but the page's own and ``data:``).
"""

from __future__ import annotations

import base64
import colorsys
import html
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from landscape_gym.common.validation import check_bool, check_int
from landscape_gym.grid.landscape import Landscape, atomic_write_bytes
from landscape_gym.plotting.color_scale import value_range
from landscape_gym.runs.animation import animation_bytes, run_titles
from landscape_gym.runs.data import RunData, find_runs, load_run

__all__ = ["DATA_ID", "REPORT_NAME", "SCALAR_CHARTS", "color_scale_of", "report_runs", "run_colors",
           "value_description", "value_kind", "write_report"]

REPORT_NAME = "report.html"
"""Default file name of the report, in the folder given."""
DATA_ID = "report-data"
"""``id`` of the page's ``<script type="application/json">`` holding every run's slices (see :func:`_page_data`)."""
SCALAR_CHARTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("return", "linear", ("charts/best_return", "rollout/ep_rew_mean", "eval/mean_reward")),
    ("value at the slice center and best on the slice", "linear", ("landscape/center_value", "landscape/best_value")),
    ("κ_2D of the slice (log scale)", "log", ("landscape/kappa_2d",)),
    ("local optima inside the slice (its border left out)", "linear", ("landscape/local_optima",)),
    ("seconds per slice", "linear", ("landscape/eval_seconds",)),
)
"""The charts of scalars over training: title, y axis type and the tags drawn in it (those a run has)."""
FIGURE_SIZE = (8.0, 3.6)
"""Inches of the animation's frames (at :data:`ANIMATION_DPI`)."""
ANIMATION_DPI = 90
"""Resolution of the animation's frames (720 x 324 px: small enough to embed every slice, labels legible)."""
PALETTE: tuple[str, ...] = ("#4e79a7", "#e15759", "#59a14f", "#f28e2b", "#b07aa1", "#76b7b2", "#edc948",
                            "#ff9da7", "#9c755f", "#bab0ac")
"""The run colours up to 10 runs (Tableau 10); more runs get evenly spaced hues (:func:`run_colors`)."""
DASHES: tuple[str, ...] = ("solid", "dash", "dot", "dashdot", "longdash")
"""Line styles of the tags of one chart (the colour is the run's)."""
_CSP = ("default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval'; style-src 'unsafe-inline'; "
        "img-src data: blob:; font-src data:")
_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.2em; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; } h3 { font-size: 1em; margin: .4em 0; }
.runs { display: grid; gap: 1em; grid-template-columns: repeat(var(--n), minmax(360px, 1fr)); }
.run { border: 1px solid #ddd; border-top: 6px solid var(--c); border-radius: 6px; padding: .6em; overflow: hidden; }
.swatch { display: inline-block; width: .9em; height: .9em; border-radius: 2px; background: var(--c);
  vertical-align: -.1em; margin-right: .3em; }
.controls { display: flex; gap: .5em; align-items: center; margin: .4em 0; }
.controls input[type=range] { flex: 1; }
.controls output { min-width: 15em; font-size: .9em; font-variant-numeric: tabular-nums; }
pre { font-size: .78em; background: #f6f6f6; padding: .6em; overflow: auto; max-height: 28em; }
.note { color: #666; font-size: .85em; }
.charts { display: grid; gap: 1em; grid-template-columns: repeat(auto-fill, minmax(560px, 1fr)); }
"""
# The page's script: builds the slice panels from the JSON data, the sliders and their link across runs.
_JS = r"""
(function () {
  const DATA = JSON.parse(document.getElementById("report-data").textContent);
  function decode(b64, rows, cols) {
    const bytes = Uint8Array.from(atob(b64), c => c.charCodeAt(0));
    const flat = new Float32Array(bytes.buffer);
    const z = [];
    for (let r = 0; r < rows; r++) {
      const row = [];
      for (let c = 0; c < cols; c++) { const v = flat[r * cols + c]; row.push(Number.isFinite(v) ? v : null); }
      z.push(row);
    }
    return z;
  }
  const runs = DATA.runs.map((run, i) => {
    run.z = run.frames.map(f => decode(f.z, f.beta.length, f.alpha.length));
    run.slider = document.getElementById("slider-" + i);
    run.out = document.getElementById("step-" + i);
    run.panel = document.getElementById("run-" + i);
    return run;
  }).filter(run => run.frames.length > 0);
  // The colour of a value: the value itself (linear), or sign(v) log10(1 + |v| / c) on the symlog scale.
  function shade(kind, v) {
    if (v === null || kind.scale !== "symlog") return v;
    return Math.sign(v) * Math.log10(1 + Math.abs(v) / kind.linthresh);
  }
  function traces(run, k) {
    const f = run.frames[k], kind = DATA.kinds[f.kind], z = run.z[k];
    const colours = z.map(row => row.map(v => shade(kind, v)));
    const text = z.map(row => row.map(v => v === null ? "not evaluated" : v.toPrecision(5)));
    const lo = shade(kind, kind.lo), hi = shade(kind, kind.hi);
    const bar = {title: {text: kind.title, side: "right"}};
    if (kind.scale === "symlog") {
      Object.assign(bar, {tickmode: "array", tickvals: kind.tickvals, ticktext: kind.ticktext});
    }
    const where = "α=%{x:.4g}<br>β=%{y:.4g}<br>" + kind.quantity + "=";
    return {
      heat: [{type: "heatmap", x: f.alpha, y: f.beta, z: colours, text: text, zmin: lo, zmax: hi,
              colorscale: kind.colorscale, colorbar: bar, hovertemplate: where + "%{text}<extra></extra>"},
             {type: "scatter", x: [0], y: [0], mode: "markers", hoverinfo: "skip", showlegend: false,
              marker: {symbol: "x", size: 9, color: "white", line: {color: "black", width: 1}}}],
      surf: [{type: "surface", x: f.alpha, y: f.beta, z: z, surfacecolor: colours, cmin: lo, cmax: hi,
              colorscale: kind.colorscale, showscale: false, hovertemplate: where + "%{z:.5g}<extra></extra>"}]};
  }
  function layout2d(run, k) {
    return {height: 380, margin: {l: 55, r: 10, t: 10, b: 45},
            xaxis: {title: {text: "α (along u)"}, constrain: "domain"},
            yaxis: {title: {text: "β (along v)"}, scaleanchor: "x", constrain: "domain"}};
  }
  function layout3d(run, k) {
    const kind = DATA.kinds[run.frames[k].kind];
    return {height: 360, margin: {l: 0, r: 0, t: 0, b: 0},
            scene: {xaxis: {title: {text: "α"}}, yaxis: {title: {text: "β"}},
                    zaxis: {title: {text: kind.quantity}, range: [kind.lo, kind.hi]}}};
  }
  function show(run, k) {
    run.k = k;
    run.slider.value = k;
    const f = run.frames[k];
    run.out.textContent = f.title;
    run.panel.dataset.step = f.step;
    run.panel.dataset.index = k;
    const t = traces(run, k);
    Plotly.react("heat-" + run.index, t.heat, layout2d(run, k), {responsive: true, displayModeBar: "hover"});
    Plotly.react("surf-" + run.index, t.surf, layout3d(run, k), {responsive: true, displayModeBar: "hover"});
  }
  function nearest(run, step) {
    let best = 0;
    run.frames.forEach((f, k) => { if (Math.abs(f.step - step) < Math.abs(run.frames[best].step - step)) best = k; });
    return best;
  }
  const link = document.getElementById("link-steps");
  const charts = Array.from(document.querySelectorAll(".charts .plotly-graph-div"));
  function mark(step) {  // a dotted line at the step shown, in every chart of scalars
    const line = {type: "line", xref: "x", yref: "paper", x0: step, x1: step, y0: 0, y1: 1,
                  line: {color: "#555", width: 1, dash: "dot"}};
    charts.forEach(c => Plotly.relayout(c, {shapes: [line]}));
    document.body.dataset.step = step;
  }
  function move(run, k) {
    show(run, k);
    mark(run.frames[k].step);
    if (link && link.checked) {
      const step = run.frames[k].step;
      runs.forEach(other => {
        if (other !== run) { const j = nearest(other, step); if (j !== other.k) show(other, j); }
      });
    }
  }
  runs.forEach(run => {
    run.slider.addEventListener("input", () => move(run, Number(run.slider.value)));
    show(run, run.frames.length - 1);
  });
  let timer = null;
  const play = document.getElementById("play");
  if (play) play.addEventListener("click", () => {
    if (timer !== null) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
    const lead = runs[0];
    if (!lead) return;
    if (lead.k === lead.frames.length - 1) move(lead, 0);
    play.textContent = "pause";
    timer = setInterval(() => {
      if (lead.k >= lead.frames.length - 1) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
      move(lead, lead.k + 1);
    }, 700);
  });
  const hash = new URLSearchParams(location.hash.slice(1));  // #run=0&index=1: a starting position, for links
  if (hash.has("index") && runs.length) {
    const lead = runs[Math.min(Number(hash.get("run") || 0), runs.length - 1)];
    move(lead, Math.max(0, Math.min(Number(hash.get("index")), lead.frames.length - 1)));
  }
  document.body.dataset.ready = "yes";
})();
"""


def report_runs(path: str | os.PathLike) -> list[RunData]:
    """The runs of folder ``path``: the run itself, or every run found under it (a sweep), loaded."""
    path = Path(path)
    runs = find_runs(path)
    if not runs:
        raise ValueError(f"{path} holds no run (no landscapes/, final_landscape.npz or summary.json found)")
    return [load_run(p) for p in runs]


def value_kind(ls: Landscape) -> tuple[str, str, str | None]:
    """The kind of value of slice ``ls``: ``(quantity, sense, env_id)``; one colour scale per kind in a report.

    The quantity is the label without a leading ``"mean "``: a policy's mean return over episodes is a return,
    on the scale of one trajectory's return (CMA-ES's ``"return"``). The env (``env_id`` of the objective's
    metadata, None when it has none) keeps the returns of different envs apart.

    Example:
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        >>> ab = np.linspace(-1, 1, 2)
        >>> ppo = Landscape(np.zeros((2, 2)), ab, ab, plane, sense="max", label="mean return",
        ...                 objective={"env_id": "HalfCheetah-v5"})
        >>> cmaes = Landscape(np.zeros((2, 2)), ab, ab, plane, sense="max", label="return",
        ...                   objective={"env_id": "HalfCheetah-v5"})
        >>> value_kind(ppo) == value_kind(cmaes) == ("return", "max", "HalfCheetah-v5")
        True
    """
    env = (ls.objective or {}).get("env_id")
    return ls.label.removeprefix("mean "), ls.sense, env if isinstance(env, str) else None


def value_description(ls: Landscape) -> str:
    """What the values of slice ``ls`` are, in words (from its objective's metadata).

    A policy's mean return over its episodes, a trajectory's return over its horizon, or the label itself.

    Example:
        >>> from landscape_gym.grid.planes import plane_from_directions
        >>> plane = plane_from_directions(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        >>> ab = np.linspace(-1, 1, 2)
        >>> value_description(Landscape(np.zeros((2, 2)), ab, ab, plane, sense="max", label="return",
        ...                             objective={"horizon_steps": 100, "horizon_s": 5.0}))
        'return of one episode of an open-loop action sequence, 100 steps (5 s)'
    """
    meta = ls.objective or {}
    if "n_episodes" in meta and "max_steps" in meta:
        n, used = meta["n_episodes"], meta.get("effective_episodes", meta["n_episodes"])
        text = f"{ls.label} of the policy over {n} episode{'s' if n != 1 else ''} of at most {meta['max_steps']} steps"
        if used != n:
            text += f" ({used} simulated: the start and the actions are deterministic)"
        return text
    if "horizon_steps" in meta:
        seconds = meta.get("horizon_s")
        tail = f" ({seconds:g} s)" if isinstance(seconds, int | float) else ""
        return f"{ls.label} of one episode of an open-loop action sequence, {meta['horizon_steps']} steps{tail}"
    return ls.label


def run_colors(n: int) -> list[str]:
    """``n`` distinct colours (``#rrggbb``), one per run: :data:`PALETTE` up to 10, else evenly spaced hues.

    Example:
        >>> run_colors(2)
        ['#4e79a7', '#e15759']
        >>> len(set(run_colors(14)))
        14
    """
    n = check_int(n, "n", low=0)
    if n <= len(PALETTE):
        return list(PALETTE[:n])
    colors = []
    for i in range(n):  # golden-ratio-free even hues; lightness alternates so neighbours differ twice
        r, g, b = colorsys.hls_to_rgb(i / n, 0.42 if i % 2 else 0.55, 0.7)
        colors.append(f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}")
    return colors


def _slices_by_kind(runs: Sequence[RunData]) -> dict[tuple[str, str, str | None], list[Landscape]]:
    """Every slice of every run (the final ones too), by kind of value (:func:`value_kind`)."""
    kinds: dict[tuple[str, str, str | None], list[Landscape]] = {}
    for run in runs:
        for ls in [*run.slices, *([run.final] if run.final is not None else [])]:
            kinds.setdefault(value_kind(ls), []).append(ls)
    return kinds


def _kinds(runs: Sequence[RunData]) -> dict[tuple[str, str, str | None], tuple[float, float] | None]:
    """One colour range per kind of value (:func:`value_kind`) over every slice of every run."""
    return {k: value_range(v) for k, v in _slices_by_kind(runs).items()}


def color_scale_of(landscapes: Sequence[Landscape]) -> tuple[str, float | None]:
    """The colour scale of slices shown on one range, and the linear range of symlog (None when linear).

    ``"symlog"`` where some slice would look flat on a linear scale and symlog gives it more colours (a run whose
    values grow by decades: :func:`landscape_gym.plotting.scales.choose_shared_scale`), with the linear range ``c`` of
    that mapping (the 10th percentile of the nonzero ``|values|``); the page colours ``sign(v) log10(1 + |v|/c)``.
    """
    from landscape_gym.plotting.scales import ColorMapping, choose_shared_scale

    items = list(landscapes)
    finite = any(np.isfinite(ls.values).any() for ls in items)
    if not finite or choose_shared_scale(items, values_only=True) != "symlog":
        return "linear", None
    norm: Any = ColorMapping.over(items, "symlog").norm  # a SymLogNorm
    return "symlog", float(norm.linthresh)


def _symlog_ticks(lo: float, hi: float, c: float) -> tuple[list[float], list[str]]:
    """Colour bar ticks of the symlog scale: 0 and ±1, 2, 5 × 10^k within ``[lo, hi]``, at most 11."""
    top = max(abs(lo), abs(hi), c)
    decades = range(math.floor(math.log10(c)), math.ceil(math.log10(top)) + 1)
    for mantissas in ((1, 2, 5), (1,)):
        raw = sorted({0.0, *(s * m * 10.0 ** k for s in (-1, 1) for m in mantissas for k in decades)})
        raw = [x for x in raw if lo <= x <= hi]
        if len(raw) <= 11:
            break
    else:
        raw = raw[::math.ceil(len(raw) / 11)]
    return [math.copysign(math.log10(1 + abs(x) / c), x) for x in raw], [f"{x:g}" for x in raw]


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _float32(values: np.ndarray) -> str:
    """``values`` (a 2D slice, ``[a, b]``) as plotly's ``z[b][a]``: little-endian float32 rows, base64."""
    z = np.ascontiguousarray(np.asarray(values, dtype=np.float64).T, dtype="<f4")
    return base64.b64encode(z.tobytes()).decode("ascii")


def _final_step(run: RunData) -> int:
    """The training step of the final slice: the run's last step (at least its last slice's)."""
    last = int(run.steps[-1]) if run.snapshots else 0
    for key in ("simulated_steps", "total_timesteps"):
        if isinstance(run.summary.get(key), int):
            return max(last, int(run.summary[key]))
    return last


def _frames(run: RunData, kinds: list[tuple[str, str, str | None]]) -> list[dict[str, Any]]:
    """The slider's frames of a run: every slice in step order, the final slice last."""
    titles = run_titles(run.snapshots)
    items = [(s.landscape, int(s.step), t) for s, t in zip(run.snapshots, titles, strict=True)]
    if run.final is not None:
        center = run.final.metadata.get("center")
        what = f", centred on the {center}" if isinstance(center, str) else ""
        step = _final_step(run)
        items.append((run.final, step, f"final slice (step {step:,}){what}"))
    return [{"step": step, "title": title, "kind": kinds.index(value_kind(ls)), "alpha": ls.alpha.tolist(),
             "beta": ls.beta.tolist(), "z": _float32(ls.values)} for ls, step, title in items]


def _page_data(runs: Sequence[RunData], colors: Sequence[str],
               limits: dict[tuple[str, str, str | None], tuple[float, float] | None]) -> dict[str, Any]:
    """The JSON the page's script draws from: the kinds of value with their shared range, and every run's frames."""
    from landscape_gym.plotting import value_label

    kinds = list(limits)
    slices = _slices_by_kind(runs)
    doc_kinds = []
    for quantity, sense, env in kinds:
        lo, hi = limits[(quantity, sense, env)] or (None, None)
        scale, c = color_scale_of(slices[(quantity, sense, env)])
        kind: dict[str, Any] = {"quantity": quantity, "sense": sense, "env_id": env, "lo": lo, "hi": hi, "scale": scale,
                "linthresh": c, "title": value_label(quantity, sense, scale),
                "colorscale": "Viridis" if sense == "max" else [[0, "#fde725"], [0.5, "#21918c"], [1, "#440154"]]}
        if scale == "symlog" and lo is not None and hi is not None and c is not None:
            kind["tickvals"], kind["ticktext"] = _symlog_ticks(lo, hi, c)
        doc_kinds.append(kind)
    return {"kinds": doc_kinds,
            "runs": [{"index": i, "name": r.name, "color": c, "frames": _frames(r, kinds)}
                     for i, (r, c) in enumerate(zip(runs, colors, strict=True))]}


def _series(run: RunData, tag: str) -> tuple[list[float], list[float]] | None:
    if tag in run.scalars:
        s = run.scalars[tag]
        return s.steps.astype(float).tolist(), s.values.tolist()
    name = tag.removeprefix("landscape/")
    if tag.startswith("landscape/") and name in run.history and "timesteps" in run.history:
        return run.history["timesteps"].astype(float).tolist(), run.history[name].astype(float).tolist()
    if tag == "charts/best_return" and "best_return" in run.curves:
        return run.curves["simulated_steps"].astype(float).tolist(), run.curves["best_return"].tolist()
    return None


def _scalars_html(runs: Sequence[RunData], colors: Sequence[str]) -> str:
    """One chart per :data:`SCALAR_CHARTS` entry that some run has: its own legend, a colour per run, a dash per tag."""
    import plotly.graph_objects as go

    parts = []
    for c, (title, axis, tags) in enumerate(SCALAR_CHARTS):
        fig = go.Figure()
        for run, color in zip(runs, colors, strict=True):
            for t, tag in enumerate(tags):
                xy = _series(run, tag)
                if xy is None:
                    continue
                y = [v if math.isfinite(v) and (axis != "log" or v > 0) else None for v in xy[1]]
                fig.add_trace(go.Scatter(x=xy[0], y=y, mode="lines+markers", name=f"{run.name}: {tag}",
                                         legendgroup=run.name, line={"color": color, "dash": DASHES[t % len(DASHES)]},
                                         marker={"color": color, "size": 5}))
        if not fig.data:
            continue
        fig.update_layout(title={"text": title, "font": {"size": 14}}, height=360, margin={"t": 40, "l": 60, "r": 10},
                          legend={"orientation": "h", "y": -0.25, "font": {"size": 11}},
                          xaxis={"title": {"text": "step"}}, yaxis={"type": axis})
        parts.append(fig.to_html(include_plotlyjs=False, full_html=False, div_id=f"chart-{c}"))
    if not parts:
        return '<p class="note">No scalars were logged.</p>'
    return f'<div class="charts">{"".join(parts)}</div>'


def _run_html(run: RunData, index: int, color: str, n_frames: int, gif: bool,
              limits: dict[tuple[str, str, str | None], tuple[float, float] | None]) -> str:
    esc = html.escape
    parts = [f'<div class="run" id="run-{index}" style="--c: {color}">'
             f'<h3><span class="swatch"></span>{esc(run.name)}</h3>',
             f'<p class="note">{esc(_describe_run(run))}</p>']
    first = run.slices[0] if run.snapshots else run.final
    if first is None:
        parts.append('<p class="note">This run has no slice.</p>')
    else:
        parts.append(f'<p class="note">Value: {esc(value_description(first))}.</p>')
        parts.append(f'<div class="controls"><input type="range" id="slider-{index}" min="0" max="{n_frames - 1}" '
                     f'step="1" value="{n_frames - 1}" aria-label="slice of {esc(run.name)}">'
                     f'<output id="step-{index}"></output></div>')
        parts.append(f'<div id="heat-{index}"></div><div id="surf-{index}"></div>')
    if gif and run.snapshots:
        rng = limits[value_kind(run.slices[0])]
        data = animation_bytes(run.slices, titles=run_titles(run.snapshots), color_limits=rng, size=FIGURE_SIZE,
                               dpi=ANIMATION_DPI)
        parts.append(f'<p class="note"><a download="{esc(run.name)}-slices.gif" href="{_data_uri(data, "image/gif")}">'
                     f'the slices as a GIF</a> ({len(run.snapshots)} frames, {len(data) / 1024:.0f} KiB)</p>')
    config = run.config_text or "(no config found)"
    parts.append(f"<details><summary>Config</summary><pre>{esc(config)}</pre></details></div>")
    return "\n".join(parts)


def _describe_run(run: RunData) -> str:
    s = run.summary
    bits = [str(s[k]) for k in ("algo", "env_id") if s.get(k)]
    n = len(run.snapshots)
    bits.append(f"{n} slice{'s' if n != 1 else ''} during training" + (" + the final slice" if run.final is not None
                                                                        else ""))
    if s.get("best_return") is not None:
        bits.append(f"best return {s['best_return']:.4g}")
    return ", ".join(bits) + f" ({run.path})"


def _script_json(doc: dict[str, Any]) -> str:
    """JSON safe inside ``<script>``: no ``</`` can close the element."""
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def _page(title: str, runs: Sequence[RunData], gif: bool = True) -> str:
    from plotly.offline import get_plotlyjs

    limits = _kinds(runs)
    colors = run_colors(len(runs))
    data = _page_data(runs, colors, limits)
    esc = html.escape
    body = "\n".join(_run_html(r, i, c, len(d["frames"]), gif, limits)
                     for i, (r, c, d) in enumerate(zip(runs, colors, data["runs"], strict=True)))
    scales = "; ".join(f"{q} ({sense}{', ' + env if env else ''}): {rng[0]:.5g} to {rng[1]:.5g}"
                       for (q, sense, env), rng in limits.items() if rng is not None)
    link = ('<label><input type="checkbox" id="link-steps" checked> move every run to the same training step '
            '(the nearest slice of each)</label> ') if len(runs) > 1 else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_CSP}">
<title>{esc(title)}</title><style>{_CSS}</style>
<script>{get_plotlyjs()}</script></head>
<body><h1>{esc(title)}</h1>
<p class="note">Every slice of this page shares one colour scale and height axis per kind of value ({esc(scales)}),
so a colour means the same value in every run and at every step; a policy's mean return and a trajectory's return of
the same env are one kind. Each run's slider steps through its slices in training order, the final slice last; the
value, α and β are under the mouse; × marks the slice's center. A dotted line in the charts of scalars marks the
step of the slice moved last.</p>
<p>{link}<button id="play" type="button">play</button></p>
<h2>Slices</h2><div class="runs" style="--n: {min(len(runs), 2)}">{body}</div>
<h2>Scalars over training</h2>{_scalars_html(runs, colors)}
<script type="application/json" id="{DATA_ID}">{_script_json(data)}</script>
<script>{_JS}</script>
</body></html>
"""


def write_report(path: str | os.PathLike, out: str | os.PathLike | None = None, *, gif: bool = True) -> Path:
    """Write the report of the run or sweep in folder ``path`` to ``out`` (default ``<path>/report.html``).

    ``gif``: embed each run's slices as a GIF download too (their frames cost about 20 KiB each).
    """
    gif = check_bool(gif, "gif")
    path = Path(path)
    runs = report_runs(path)
    title = f"landscape-gym report: {path.name}" + (f" ({len(runs)} runs)" if len(runs) > 1 else "")
    target = Path(out) if out is not None else path / REPORT_NAME
    atomic_write_bytes(target, _page(title, runs, gif).encode("utf-8"))
    return target
