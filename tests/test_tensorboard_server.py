"""What the TensorBoard writer writes, read back by TensorBoard itself: event files and a real ``tensorboard`` server.

The fast tests read the event files with TensorBoard's ``EventAccumulator``: every landscape tag carries its
description, the pictures sort before every other tag group, the Custom Scalars layout is written once per writer
with only the charts that have data, the final slice has its image, mesh and one table (no chart per number), the
HParams entry and the final results sit in a run of their own, and the colour scale follows ``color_limits``.
The slow test starts ``tensorboard --logdir`` on 127.0.0.1 on a free port,
in its default (Rust data server) and its Python loading mode, and asks its HTTP data API (the routes of
``tensorboard/plugins/*/*_plugin.py``: ``/data/plugin/scalars/tags``, ``.../scalars/scalars``,
``.../images/tags``, ``.../images/images``, ``.../images/individualImage``, ``.../mesh/tags``,
``.../mesh/meshes``, ``.../custom_scalars/layout``, ``.../hparams/experiment``, ``.../text/tags``) for tags,
steps, values and descriptions; the server is stopped by its pid in a ``finally``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from landscape_gym.callbacks.tensorboard import (
    RESULT_TAGS,
    SCALAR_TAGS,
    TAG_DESCRIPTIONS,
    LandscapeTensorBoardWriter,
    describe,
)
from landscape_gym.callbacks.tensorboard_tags import custom_scalars_charts
from landscape_gym.grid.landscape import evaluate
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.plotting.color_scale import value_range
from tests.tb_server import free_port, get, stop

pytest.importorskip("tensorboard")
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402
from tensorboard.plugins.custom_scalar import layout_pb2  # noqa: E402

STEPS = (10, 20)
FINAL_STEP = 30


HPARAMS = {"learning_rate": 3e-4, "algorithm": "PPO", "landscape/resolution": "5x5"}


def _tiny_run(log_dir: Path, color_limits="first", hparams: dict | None = None) -> dict:
    """Two slices (extents 1 and 2, so the second spans a wider range), a skip, an error, a final slice, hparams,
    the best return."""
    f = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
    x0 = np.ones(4)
    plane = random_plane(x0, seed=0, normalization="unit")
    slices = [evaluate(f, plane, extent=e, resolution=5) for e in (1.0, 2.0)]
    final = evaluate(f, plane, extent=1.0, resolution=7)
    w = LandscapeTensorBoardWriter(log_dir, color_limits=color_limits, dpi=40, figure_size=(6, 3), log_mesh=True)
    limits = []
    for step, ls in zip(STEPS, slices, strict=True):
        w.log(ls, step)
        limits.append(w.color_scale.limits)
    w.scalar("skipped", 1, STEPS[1])
    w.scalar("errors", 1, STEPS[1])
    w.text("error", "RuntimeError: the eval env broke", STEPS[1])
    w.log_final(final, FINAL_STEP, title="final")
    w.log_hparams(HPARAMS if hparams is None else hparams)
    w.log_results({"best_return": 7.5}, FINAL_STEP)
    w.close()
    return {"center": float(f(x0[None])[0]), "slices": slices, "final": final, "limits": limits}


CMAES_HPARAMS = {"algorithm": "CMA-ES", "sigma0": 0.5, "landscape/resolution": "5x5"}


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Path, dict]:
    """``run`` (PPO-like hyperparameters) and, beside it, ``other`` (CMA-ES-like ones): a logdir of two runs."""
    d = tmp_path_factory.mktemp("tb") / "run"
    _tiny_run(d.parent / "other", hparams=CMAES_HPARAMS)
    return d, _tiny_run(d)


def _accumulator(d: Path) -> EventAccumulator:
    ea = EventAccumulator(str(d), size_guidance={"images": 0, "scalars": 0, "tensors": 0})
    ea.Reload()
    return ea


# -- event files -------------------------------------------------------------------------------------------------
def test_every_landscape_tag_has_its_description(run):
    d, _ = run
    ea = _accumulator(d)
    tags = [t for kind in ("scalars", "images", "tensors") for t in ea.Tags()[kind]
            if t.startswith(("landscape/", "Landscape/"))]
    expected = {"Landscape/slice", "Landscape/slice_final", "Landscape/summary", "landscape/mesh",
                "landscape/mesh_final", "landscape/skipped", "landscape/errors", "landscape/error",
                *(f"landscape/{n}" for n in SCALAR_TAGS)}
    seen = set()
    for tag in tags:
        meta = ea.SummaryMetadata(tag)
        shown = meta.display_name or tag  # mesh and text tags: "<tag>_VERTEX", "<tag>/text_summary"
        seen.add(shown)
        assert meta.summary_description, f"{tag} has no description"
        assert meta.summary_description == describe(shown), tag
    assert seen == expected
    assert ea.SummaryMetadata("landscape/kappa_2d").summary_description == TAG_DESCRIPTIONS["kappa_2d"]


def _compare_tag_names(a: str, b: str) -> int:
    """TensorBoard's ``compareTagNames`` (tensorboard/webapp/metrics/views/utils.ts), for integer runs: digits
    compare as numbers, '/' and digits sort before any other character, the rest by character code."""
    i = j = 0
    while True:
        if i == len(a):
            return 0 if j == len(b) else -1
        if j == len(b):
            return 1
        if a[i].isdigit() and b[j].isdigit():
            i2, j2 = i, j
            while i2 < len(a) and a[i2].isdigit():
                i2 += 1
            while j2 < len(b) and b[j2].isdigit():
                j2 += 1
            if int(a[i:i2]) != int(b[j:j2]):
                return -1 if int(a[i:i2]) < int(b[j:j2]) else 1
            i, j = i2, j2
            continue
        brk_a, brk_b = a[i] == "/" or a[i].isdigit(), b[j] == "/" or b[j].isdigit()
        if brk_a != brk_b:
            return -1 if brk_a else 1
        if a[i] != b[j]:
            return -1 if a[i] < b[j] else 1
        i, j = i + 1, j + 1


def test_the_slices_are_the_first_cards_tensorboard_shows(run):
    """Time Series and Images order tag groups (the first path component) by their first tag in this order."""
    import functools

    d, _ = run
    ea = _accumulator(d)
    ours = [t for kind in ("scalars", "images") for t in ea.Tags()[kind]]
    others = ["charts/best_return", "rollout/ep_rew_mean", "train/value_loss", "time/fps", "eval/mean_reward"]
    ordered = sorted(ours + others, key=functools.cmp_to_key(_compare_tag_names))
    assert ordered[:2] == ["Landscape/slice", "Landscape/slice_final"], ordered
    groups = list(dict.fromkeys(t.split("/", 1)[0] for t in ordered))
    assert groups[0] == "Landscape", groups


def test_scalars_steps_and_values(run):
    d, info = run
    ea = _accumulator(d)
    center = [(e.step, e.value) for e in ea.Scalars("landscape/center_value")]
    assert [s for s, _ in center] == list(STEPS)
    np.testing.assert_allclose([v for _, v in center], info["center"], rtol=1e-6)  # f(x0), computed directly
    assert not [t for t in ea.Tags()["scalars"] if "final" in t]  # the final numbers are one table, not charts
    assert [(e.step, e.value) for e in ea.Scalars("landscape/skipped")] == [(STEPS[1], 1.0)]
    assert [e.step for e in ea.Images("Landscape/slice_final")] == [FINAL_STEP]
    assert [e.step for e in ea.Images("Landscape/slice")] == list(STEPS)


def test_the_final_numbers_are_one_table(run):
    d, info = run
    (event,) = _accumulator(d).Tensors("Landscape/summary/text_summary")
    text = event.tensor_proto.string_val[0].decode()
    rows = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| quantity")}
    assert all(f"- {name}: {describe(name)}" in text for name in rows)  # each number with what it means
    final = info["final"]
    assert float(rows["center_value"]) == pytest.approx(final.center_value, rel=1e-5)
    assert float(rows["best_value"]) == pytest.approx(float(np.nanmin(final.values)), rel=1e-5)  # a cost
    assert set(SCALAR_TAGS) <= set(rows)
    assert "- step: 30" in text and "- grid: 7 x 7 points" in text and "from −1 to 1" in text


def test_the_hparams_entry_and_the_final_results_are_a_run_of_their_own(run):
    from tensorboard.plugins.hparams import metadata as hp_metadata

    d, info = run
    ea = _accumulator(d / "hparams")
    assert set(ea.Tags()["scalars"]) == set(RESULT_TAGS)
    values = {t: [(e.step, e.value) for e in ea.Scalars(t)] for t in RESULT_TAGS}
    assert values["result/best_return"] == [(FINAL_STEP, 7.5)]
    assert values["result/final_center_value"] == [(FINAL_STEP, pytest.approx(info["final"].center_value))]
    content = ea.PluginTagToContent(hp_metadata.PLUGIN_NAME)
    assert set(content) == {hp_metadata.SESSION_START_INFO_TAG}  # no experiment: TensorBoard takes the union
    with pytest.raises(KeyError):  # nothing of it in the run's own folder, whose scalars would all be metrics
        _accumulator(d).PluginTagToContent(hp_metadata.PLUGIN_NAME)


def test_the_custom_scalars_layout_has_only_the_charts_with_data(run):
    d, _ = run
    ea = _accumulator(d)
    events = ea.Tensors("custom_scalars__config__")
    assert len(events) == 1
    layout = layout_pb2.Layout()
    layout.ParseFromString(events[0].tensor_proto.string_val[0])
    charts = {c.title: list(c.multiline.tag) for cat in layout.category for c in cat.chart}
    with_data = {t for t in ea.Tags()["scalars"] if any(np.isfinite(e.value) and e.value != 0 for e in ea.Scalars(t))}
    expected = {title: [f"^{re.escape(t)}$" for t in tags] for title, tags in custom_scalars_charts().items()
                if with_data & set(tags)}
    assert charts == expected
    assert not any(t.startswith(("top Hessian", "episodes terminated")) for t in charts)  # no probe, no episodes
    assert any("skipped" in title for title in charts)  # one skip was written


@pytest.mark.parametrize("mode", ["first", "running", (0.0, 50.0), None])
def test_color_limits_follow_the_mode(tmp_path, mode):
    info = _tiny_run(tmp_path / "run", color_limits=mode)
    first, second = (value_range(ls) for ls in info["slices"])
    assert second[1] > first[1]  # the wider slice reaches higher values
    expected = {
        "first": [first, first],
        "running": [first, (min(first[0], second[0]), max(first[1], second[1]))],
        None: [None, None],
    }.get(mode, [mode, mode])
    assert info["limits"] == expected


# -- a real server -----------------------------------------------------------------------------------------------
def _wait_for_tags(base: str, proc: subprocess.Popen, timeout: float = 90.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "tensorboard exited early"
        try:
            tags = get(base, "/data/plugin/scalars/tags")
            if "landscape/center_value" in tags.get("run", {}) and "result/best_return" in tags.get("run/hparams", {}):
                return tags
        except (urllib.error.URLError, ConnectionError, json.JSONDecodeError):
            pass
        time.sleep(0.5)
    raise AssertionError(f"tensorboard at {base} did not serve the run within {timeout} s")


@pytest.mark.slow
@pytest.mark.parametrize("load_fast", ["auto", "false"])
def test_a_real_tensorboard_server_shows_the_dashboard(run, load_fast):
    d, info = run
    tensorboard = Path(sys.executable).with_name("tensorboard")
    port = free_port()
    proc = subprocess.Popen([str(tensorboard), "--logdir", str(d.parent), "--host", "127.0.0.1", "--port", str(port),
                             f"--load_fast={load_fast}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)  # its own group: stop() ends its data server too
    base = f"http://127.0.0.1:{port}"
    try:
        tags = _wait_for_tags(base, proc)["run"]
        assert tags["landscape/kappa_2d"]["description"] == f"<p>{TAG_DESCRIPTIONS['kappa_2d']}</p>"
        assert set(SCALAR_TAGS) | {"skipped", "errors"} <= {t.removeprefix("landscape/") for t in tags}
        center = get(base, "/data/plugin/scalars/scalars", run="run", tag="landscape/center_value")
        assert [step for _, step, _ in center] == list(STEPS)
        np.testing.assert_allclose([v for _, _, v in center], info["center"], rtol=1e-6)

        images = get(base, "/data/plugin/images/tags")["run"]
        assert "color_limits" in images["Landscape/slice"]["description"]
        assert images["Landscape/slice_final"]["description"]
        slices = get(base, "/data/plugin/images/images", run="run", tag="Landscape/slice")
        assert [e["step"] for e in slices] == list(STEPS)
        png = get(base, "/data/plugin/images/individualImage?" + slices[0]["query"])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert [e["step"] for e in get(base, "/data/plugin/images/images", run="run",
                                        tag="Landscape/slice_final")] == [FINAL_STEP]

        meshes_tags = get(base, "/data/plugin/mesh/tags")["run"]
        assert {"landscape/mesh", "landscape/mesh_final"} <= set(meshes_tags)
        meshes = get(base, "/data/plugin/mesh/meshes", run="run", tag="landscape/mesh", sample=0)
        assert sorted({m["step"] for m in meshes}) == list(STEPS)
        assert {m["content_type"] for m in meshes} >= {1, 2, 3}  # vertices, faces, colours (MeshPluginData)

        layout = get(base, "/data/plugin/custom_scalars/layout")
        charts = {c["title"]: c["multiline"]["tag"] for cat in layout["category"] for c in cat["chart"]}
        assert "^landscape/best_value$" in charts["return: training's, and the slice's center and best (objective "
                                                  "units)"]
        assert not any(title.startswith("top Hessian") for title in charts)  # no run has the curvature probe

        # HParams: the union of both runs' hyperparameters, `differs` over both, the final results as metrics.
        experiment = get(base, "/data/plugin/hparams/experiment", request=json.dumps({"experimentName": ""}))
        infos = {h["name"]: h for h in experiment["hparamInfos"]}
        assert set(infos) == set(HPARAMS) | set(CMAES_HPARAMS)
        assert infos["algorithm"].get("differs") is True and not infos["landscape/resolution"].get("differs")
        assert {m["name"]["tag"] for m in experiment["metricInfos"]} == set(RESULT_TAGS)
        groups = get(base, "/data/plugin/hparams/session_groups", request=json.dumps(
            {"experimentName": "", "allowedStatuses": ["STATUS_UNKNOWN", "STATUS_SUCCESS", "STATUS_FAILURE",
                                                       "STATUS_RUNNING"],
             "colParams": [], "startIndex": 0, "sliceSize": 10}))
        metrics = {g["name"]: {m["name"]["tag"]: m["value"] for m in g["metricValues"]}
                   for g in groups["sessionGroups"]}
        assert metrics["run/hparams"]["result/final_center_value"] == pytest.approx(info["final"].center_value)
        assert metrics["run/hparams"]["result/best_return"] == pytest.approx(7.5)
        text_tags = get(base, "/data/plugin/text/tags")["run"]
        assert {"landscape/error/text_summary", "Landscape/summary/text_summary"} <= set(text_tags)
    finally:
        stop(proc)


def test_the_dashboard_page_explains_every_tag():
    from landscape_gym.callbacks.tensorboard_tags import FINAL_SLICE_TAG, PATH_TAGS, SUMMARY_TAG, image_tag

    page = (Path(__file__).resolve().parents[1] / "docs" / "dashboard.md").read_text(encoding="utf-8")
    pictures = {"slice", FINAL_SLICE_TAG, SUMMARY_TAG, *PATH_TAGS}
    full = {name: image_tag(name) if name in pictures else name if "/" in name else f"landscape/{name}"
            for name in TAG_DESCRIPTIONS}
    missing = [tag for tag in full.values() if f"`{tag}`" not in page]
    assert not missing, f"docs/dashboard.md does not explain {missing}"
