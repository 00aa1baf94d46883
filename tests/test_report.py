"""``landscape-gym-report``: one self-contained offline HTML page of a run, or of a sweep on shared scales."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from landscape_gym.callbacks.tensorboard import LandscapeTensorBoardWriter
from landscape_gym.cli.report import main
from landscape_gym.grid.landscape import Landscape, evaluate, load_landscape
from landscape_gym.grid.planes import random_plane
from landscape_gym.objectives.synthetic import IllConditionedQuadratic
from landscape_gym.runs.report import DATA_ID, REPORT_NAME, run_colors, write_report

F = IllConditionedQuadratic(dim=4, k=2, eps=0.0)
PLANE = random_plane(np.zeros(4), seed=0, normalization="unit")
SIZE_LIMIT = 6_000_000
"""The page's bytes for a sweep of 4 runs (plotly.js is about 4.8 MB of it)."""


def make_run(run_dir: Path, scale: float, n_slices: int = 2) -> list:
    """A small CMA-ES-like run: slices during training, a final slice, TensorBoard scalars, a config."""
    w = LandscapeTensorBoardWriter(run_dir / "tb" / "cmaes_1", log_image=False, log_mesh=False)
    slices = []
    for g in range(1, n_slices + 1):
        ls = evaluate(F, PLANE.at(np.full(4, scale * g)), extent=1.0, resolution=3, metadata={"generation": g})
        ls.save(run_dir / "landscapes" / f"generation-{g:06d}")
        w.log(ls, 100 * g)
        slices.append(ls)
    w.close()
    final = evaluate(F, PLANE.at(np.full(4, scale)), extent=1.5, resolution=5)
    final.save(run_dir / "final_landscape")
    (run_dir / ".hydra").mkdir()
    (run_dir / ".hydra" / "config.yaml").write_text(f"algo:\n  name: cmaes\n  sigma0: {scale}\n")
    return [*slices, final]


def _self_contained(page: str) -> list[str]:
    """Everything in the page that a browser would fetch from elsewhere."""
    refs = re.findall(r"<(?:script|img|iframe|link|source|video|audio)\b[^>]*\b(?:src|href)\s*=\s*[\"']?([^\"' >]+)",
                      page, flags=re.IGNORECASE)
    return [r for r in refs if not r.startswith("data:")] + re.findall(r"@import\s+url", page)


def page_data(page: str) -> dict:
    """The JSON the page's script draws the slices from."""
    found = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', page, flags=re.DOTALL)
    assert found is not None
    return json.loads(found.group(1))


def frame_values(frame: dict) -> np.ndarray:
    """A frame's values back as ``values[a, b]`` (the page holds plotly's ``z[b][a]`` as float32)."""
    z = np.frombuffer(base64.b64decode(frame["z"]), dtype="<f4")
    return z.reshape(len(frame["beta"]), len(frame["alpha"])).T


def plotly_copies(page: str) -> int:
    from plotly.offline import get_plotlyjs

    return page.count(get_plotlyjs()[:400]) + page.count("cdn.plot.ly/plotly")


def check_offline(page: str) -> None:
    assert _self_contained(page) == []
    assert not re.search(r"<(?:script|link)\b[^>]*\b(?:src|href)\s*=\s*[\"']?https?://", page, flags=re.IGNORECASE)
    assert "default-src 'none'" in page  # the browser itself refuses any request to elsewhere
    assert plotly_copies(page) == 1


def test_a_sweep_side_by_side_on_shared_scales(tmp_path):
    sweep = tmp_path / "multirun"
    one = make_run(sweep / "0_cmaes_s0", scale=0.5)
    two = make_run(sweep / "1_cmaes_s1", scale=2.0, n_slices=3)
    assert main([str(sweep)]) == 0
    page = (sweep / REPORT_NAME).read_text(encoding="utf-8")
    check_offline(page)
    assert "0_cmaes_s0" in page and "1_cmaes_s1" in page
    assert "sigma0: 2.0" in page  # the config
    data = page_data(page)
    # One colour scale for every slice of both runs: the range of all their values, computed here.
    values = np.concatenate([ls.values.ravel() for ls in [*one, *two]])
    (kind,) = data["kinds"]
    assert (kind["lo"], kind["hi"]) == (float(np.nanmin(values)), float(np.nanmax(values)))
    # The slider's frames: every slice at its TensorBoard step, the final slice last, the values as saved.
    for run, saved, folder in zip(data["runs"], (one, two), ("0_cmaes_s0", "1_cmaes_s1"), strict=True):
        assert run["name"] == folder
        n = len(saved) - 1
        assert [f["step"] for f in run["frames"]] == [100 * g for g in range(1, n + 1)] + [100 * n]
        assert run["frames"][-1]["title"].startswith("final slice")
        for frame, ls in zip(run["frames"], saved, strict=True):
            np.testing.assert_array_equal(frame_values(frame), ls.values.astype(np.float32))
            assert frame["alpha"] == ls.alpha.tolist() and frame["beta"] == ls.beta.tolist()
    assert len({r["color"] for r in data["runs"]}) == 2
    hover = 'const where = "α=%{x:.4g}<br>β=%{y:.4g}<br>" + kind.quantity + "=";'  # α, β and the value
    assert hover in page and 'hovertemplate: where + "%{text}<extra></extra>"' in page
    # The scalars: one chart per quantity, each with its legend, each run in its own colour in every chart.
    charts = re.findall(r'Plotly\.newPlot\(\s*"chart-\d+",\s*(\[.*?\]),\s*\{', page, flags=re.DOTALL)
    assert len(charts) >= 3
    for chart in charts:
        traces = json.loads(chart)
        colour = {t["name"].split(":")[0]: t["line"]["color"] for t in traces}
        assert colour == {r["name"]: r["color"] for r in data["runs"]}
    gifs = re.findall(r'href="data:image/gif;base64,([^"]+)"', page)
    assert [iio.imread(base64.b64decode(g), index=None).shape[0] for g in gifs] == [2, 3]  # a frame per slice
    small = write_report(sweep, tmp_path / "no_gif.html", gif=False).read_text(encoding="utf-8")
    assert 'href="data:image/gif' not in small and page_data(small) == data


def test_a_trajectory_return_and_a_policy_mean_return_share_one_scale(tmp_path):
    """CMA-ES's "return" and PPO's "mean return" of one env are one kind of value; each run says which it is."""
    ab = np.linspace(-1.0, 1.0, 3)
    plane = random_plane(np.zeros(4), seed=1, normalization="unit")
    trajectory = {"name": "trajectory:HalfCheetah-v5:actions:H100", "env_id": "HalfCheetah-v5",
                  "horizon_steps": 100, "horizon_s": 5.0}
    policy = {"name": "ppo-policy-HalfCheetah-v5", "kind": "sb3-policy", "env_id": "HalfCheetah-v5",
              "n_episodes": 4, "effective_episodes": 1, "max_steps": 100}
    other_env = {**policy, "env_id": "Hopper-v5"}
    rng = np.random.default_rng(0)
    made = {}
    for folder, label, meta, shift in (("0_cmaes", "return", trajectory, 100.0), ("1_ppo", "mean return", policy, 0.0),
                                       ("2_ppo_hopper", "mean return", other_env, 1000.0)):
        ls = Landscape(rng.normal(size=(3, 3)) + shift, ab, ab, plane, sense="max", label=label, objective=meta,
                       metadata={"generation": 1})
        ls.save(tmp_path / folder / "landscapes" / "generation-000001")
        made[folder] = ls
    data = page_data(write_report(tmp_path).read_text(encoding="utf-8"))
    kinds = [(k["quantity"], k["sense"], k["env_id"]) for k in data["kinds"]]
    assert sorted(kinds) == [("return", "max", "HalfCheetah-v5"), ("return", "max", "Hopper-v5")]
    cheetah = kinds.index(("return", "max", "HalfCheetah-v5"))
    both = np.concatenate([made["0_cmaes"].values.ravel(), made["1_ppo"].values.ravel()])
    assert (data["kinds"][cheetah]["lo"], data["kinds"][cheetah]["hi"]) == (both.min(), both.max())
    by_name = {r["name"]: r for r in data["runs"]}
    assert by_name["0_cmaes"]["frames"][0]["kind"] == by_name["1_ppo"]["frames"][0]["kind"] == cheetah
    assert by_name["2_ppo_hopper"]["frames"][0]["kind"] != cheetah
    page = (tmp_path / REPORT_NAME).read_text(encoding="utf-8")
    assert "return of one episode of an open-loop action sequence, 100 steps (5 s)" in page
    assert "mean return of the policy over 4 episodes of at most 100 steps (1 simulated" in page


def test_values_growing_by_decades_get_a_symlog_colour_scale(tmp_path):
    """Early slices of a run whose values grow by decades are not flat: the page colours them on symlog."""
    ab = np.linspace(-1.0, 1.0, 5)
    bowl = 1.0 - np.add.outer(ab**2, ab**2) / 2  # 0 at the corners, 1 at the center
    made = [Landscape(c * bowl, ab, ab, PLANE, sense="max", label="return", metadata={"generation": g})
            for g, c in enumerate((1.0, 10.0, 100.0, 1000.0), start=1)]
    for g, ls in enumerate(made, start=1):
        ls.save(tmp_path / "run" / "landscapes" / f"generation-{g:06d}")
    values = np.concatenate([ls.values.ravel() for ls in made])
    assert np.ptp(made[0].values) / np.ptp(values) < 0.1  # the first slice on one linear range: one colour
    (kind,) = page_data(write_report(tmp_path / "run").read_text(encoding="utf-8"))["kinds"]
    c = float(np.percentile(np.abs(values[values != 0]), 10))
    assert kind["scale"] == "symlog" and kind["linthresh"] == pytest.approx(c)
    assert "symlog" in kind["title"]
    shown = [float(t) for t in kind["ticktext"]]
    assert 0.0 in shown and all(values.min() <= x <= values.max() for x in shown)
    np.testing.assert_allclose(kind["tickvals"], np.sign(shown) * np.log10(1 + np.abs(shown) / c))
    # One slice alone spans its own range: linear.
    made[-1].save(tmp_path / "one" / "landscapes" / "generation-000001")
    (kind,) = page_data(write_report(tmp_path / "one").read_text(encoding="utf-8"))["kinds"]
    assert kind["scale"] == "linear" and kind["linthresh"] is None and "tickvals" not in kind


def test_one_colour_per_run():
    for n in (1, 4, 10, 11, 14, 40):
        colours = run_colors(n)
        assert len(colours) == n == len(set(colours))
        assert all(re.fullmatch(r"#[0-9a-f]{6}", c) for c in colours)
    with pytest.raises(ValueError, match="`n` should be"):
        run_colors(-1)


def test_a_single_run_and_the_output_path(tmp_path):
    make_run(tmp_path / "run", scale=1.0)
    out = write_report(tmp_path / "run", tmp_path / "elsewhere" / "page.html")
    assert out == tmp_path / "elsewhere" / "page.html"
    page = out.read_text(encoding="utf-8")
    assert "landscape-gym report: run" in page and "(1 runs)" not in page
    assert 'id="link-steps"' not in page  # nothing to link with one run
    assert [p.name for p in (tmp_path / "elsewhere").iterdir()] == ["page.html"]  # no temporary file left
    with pytest.raises(ValueError, match="`gif` should be True or False"):
        write_report(tmp_path / "run", gif="no")


def test_errors_are_one_line_and_exit_1(tmp_path, capsys):
    from tests.conftest import run_command

    (tmp_path / "empty").mkdir()
    code, _, err = run_command(main, [str(tmp_path / "empty")], capsys)
    assert code == 1 and err.startswith("landscape-gym-report: error: ") and "holds no run" in err, err
    assert err.count("\n") == 1 and str(tmp_path / "empty") in err
    code, _, err = run_command(main, [str(tmp_path / "missing")], capsys)
    assert code == 1 and str(tmp_path / "missing") in err and err.count("\n") == 1, err


@pytest.mark.slow
def test_the_console_script(tmp_path):
    make_run(tmp_path / "run", scale=1.0)
    script = Path(sys.executable).with_name("landscape-gym-report")
    done = subprocess.run([str(script), str(tmp_path / "run")], capture_output=True, text=True, timeout=120,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(tmp_path / "run" / REPORT_NAME)


@pytest.fixture(scope="session")
def sweep_of_four(tmp_path_factory) -> Path:
    """A tiny ``landscape-gym -m`` sweep, PPO and CMA-ES, two seeds each (a minute on 2 cores), and its report."""
    from tests.test_app import run

    root = tmp_path_factory.mktemp("report_sweep")
    common = ["env=pendulum", "horizon_s=2", "landscape.resolution=3", "landscape.slices=2",
              "landscape.final_resolution=5", "progress=false", "total_timesteps=1000", "+budgets.ppo=128"]
    run(["-m", "algo=ppo,cmaes", "seed=0,1", *common, f"hydra.sweep.dir={root / 'sweep'}"], cwd=root)
    assert main([str(root / "sweep")]) == 0
    return root / "sweep"


def saved_slices(run_dir: Path) -> list[np.ndarray]:
    """A run's slices read from its files (step or generation order), the final slice last.

    SB3 snapshots are ``step-<N>/`` folders, CMA-ES ones ``generation-<n>/`` folders or ``generation-<n>.npz`` files.
    """
    folder = run_dir / "landscapes"
    found = [*folder.glob("step-*/landscape.npz"), *folder.glob("generation-*/landscape.npz"),
             *folder.glob("generation-*.npz")]
    number = [int(re.search(r"(?:step|generation)-(\d+)", str(p.relative_to(folder))).group(1)) for p in found]
    ordered = [p for _, p in sorted(zip(number, found, strict=True))]
    return [*(load_landscape(p.with_suffix("")).values for p in ordered),
            load_landscape(run_dir / "final_landscape").values]


@pytest.mark.slow
def test_the_report_of_a_sweep_of_four_runs(sweep_of_four):
    page_file = sweep_of_four / REPORT_NAME
    assert page_file.stat().st_size <= SIZE_LIMIT
    page = page_file.read_text(encoding="utf-8")
    check_offline(page)
    data = page_data(page)
    runs = sorted(p for p in sweep_of_four.iterdir() if p.is_dir())
    assert [r["name"] for r in data["runs"]] == [p.name for p in runs]
    for run, folder in zip(data["runs"], runs, strict=True):
        saved = saved_slices(folder)  # every slice of every run is a position of its slider
        assert len(run["frames"]) == len(saved)
        for frame, values in zip(run["frames"], saved, strict=True):
            np.testing.assert_array_equal(frame_values(frame), values.astype(np.float32))
        steps = [f["step"] for f in run["frames"]]
        assert steps == sorted(steps)
        summary = json.loads((folder / "summary.json").read_text())
        assert steps[-1] == summary["simulated_steps"]
    # PPO's mean return and CMA-ES's return of the same env: one kind, one scale.
    assert len(data["kinds"]) == 1 and data["kinds"][0]["quantity"] == "return"
    assert len({r["color"] for r in data["runs"]}) == 4


def chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.skip("Chromium is not installed (Debian: apt-get install chromium)")
    return found


def browse(page: Path, home: Path, *args: str, fragment: str = "") -> subprocess.CompletedProcess:
    """Headless Chromium on ``page`` (its profile under ``home``); ``--virtual-time-budget`` lets the scripts finish."""
    env = {**os.environ, "HOME": str(home)}
    return subprocess.run([chromium(), "--headless", "--no-sandbox", "--no-first-run", "--virtual-time-budget=10000",
                           *args, f"{page.resolve().as_uri()}{fragment}"],
                          capture_output=True, text=True, timeout=300, check=False, env=env)


@pytest.mark.slow
def test_the_report_in_a_browser(sweep_of_four, tmp_path):
    page = sweep_of_four / REPORT_NAME
    data = page_data(page.read_text(encoding="utf-8"))
    # Move the first run's slider to its first slice: every other run follows to its slice nearest in step.
    done = browse(page, tmp_path, "--dump-dom", fragment="#run=0&index=0")
    assert done.returncode == 0, done.stderr[-2000:]
    dom = done.stdout
    assert 'data-ready="yes"' in dom, dom[-2000:]
    lead = data["runs"][0]["frames"][0]["step"]
    for i, run in enumerate(data["runs"]):
        steps = np.array([f["step"] for f in run["frames"]])
        k = int(np.argmin(np.abs(steps - lead)))
        found = re.search(rf'<div class="run" id="run-{i}"[^>]*>', dom)
        assert found is not None
        assert f'data-step="{steps[k]}"' in found.group(0) and f'data-index="{k}"' in found.group(0), found.group(0)
        heat = dom[dom.index(f'id="heat-{i}"'):]
        assert "heatmaplayer" in heat[:20000]  # plotly drew the slice
    assert re.search(rf'<body[^>]*data-step="{lead}"', dom)  # the charts of scalars mark the step
    # What a user sees: the run colours' top borders and the slices' colours, looked at in the picture.
    shot = tmp_path / "report.png"
    done = browse(page, tmp_path, f"--screenshot={shot}", "--window-size=1400,1000")
    assert done.returncode == 0 and shot.exists(), done.stderr[-2000:]
    pixels = iio.imread(shot)[..., :3].reshape(-1, 3)
    for run in data["runs"][:2]:  # the first row of panels is on the first screen
        rgb = np.array([int(run["color"][j:j + 2], 16) for j in (1, 3, 5)])
        assert np.count_nonzero(np.all(pixels == rgb, axis=1)) > 1000, run["color"]
    assert len(np.unique(pixels, axis=0)) > 200  # heatmaps and surfaces, not a blank page
