"""docs/findings.md and docs/gallery.md quote their numbers from the committed data (scripts/docs_numbers.py)."""

from __future__ import annotations

import copy
import importlib.util
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dn():
    spec = importlib.util.spec_from_file_location("docs_numbers", ROOT / "scripts" / "docs_numbers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def data(dn):
    return dn.load_data()


@pytest.fixture(scope="module")
def pages(dn):
    return {name: path.read_text() for name, path in dn.PAGES.items()}


def test_the_committed_pages_are_what_the_script_writes_from_the_data(dn, data, pages):
    new = dn.render(pages, data)
    for name, text in pages.items():
        assert new[name] == text, (f"{dn.PAGES[name]} differs from its data; run `python scripts/docs_numbers.py`:\n"
                                   + dn.diff(text, new[name], name))


def test_every_block_is_on_its_page_once(dn, pages):
    for name, (page, _) in dn.BLOCKS.items():
        assert pages[page].count(dn.BEGIN.format(name)) == 1, name
        assert pages[page].count(dn.END.format(name)) == 1, name


def test_a_number_changed_in_the_data_changes_the_page(dn, data, pages):
    changed = copy.deepcopy(data)
    changed["scans"]["kappa"]["torque"]["kappa"]["100"] = 1234.5
    changed["scans"]["cmaes"]["T50"]["cost/target_angle"]["generation"] = 17
    new = dn.render(pages, changed)["findings"]
    assert "1.23e3 for T = 10" not in new  # the κ list is in T order: 1.23e3 is the T = 100 entry
    assert ", 1.23e3, 1.91e6 for T = 10, 20, 30, 40, 50, 100, 200" in new
    assert "target angles 17 / 239 at T = 50" in new
    assert new != pages["findings"]


def test_a_gallery_page_written_afresh_gets_its_blocks_back(dn, data, pages):
    """``scripts/gallery.py --page-only`` writes the page without blocks; the script puts them back."""
    bare = re.sub(r"\n<!-- docs-numbers:begin (\S+) -->\n.*?<!-- docs-numbers:end \1 -->\n", "", pages["gallery"],
                  flags=re.S)
    assert "docs-numbers" not in bare
    assert dn.render({**pages, "gallery": bare}, data)["gallery"] == pages["gallery"]


def test_the_data_files_are_small_and_hold_no_machine_paths(dn):
    for name in dn.SOURCES:
        path = dn.DATA / name
        assert path.stat().st_size < dn.MAX_BYTES, path
        assert dn.absolute_paths(json.loads(path.read_text())) == [], path


def test_the_cmaes_numbers_follow_from_the_committed_fig11_runs(data):
    """scans.json's CMA-ES summary was computed from the full-precision fig11.json; the rounded copy gives the same."""
    from landscape_gym.studies.scans import cmaes_first_to_distance

    fig11, cmaes = data["fig11"], data["scans"]["cmaes"]
    again = cmaes_first_to_distance(fig11["results"], cmaes["threshold"])
    assert again["first"] == cmaes["first"]
    for T in ("T10", "T50", "T100"):
        for f, row in cmaes[T].items():
            assert again[T][f]["generation"] == row["generation"], (T, f)
            assert again[T][f]["runs_below"] == row["runs_below"], (T, f)
            assert again[T][f]["final_mean_distance"] == pytest.approx(row["final_mean_distance"], rel=1e-5)
    assert cmaes["config"] == fig11["config"]
    # the mean over the runs, recomputed from the per-run curves
    for key, res in fig11["results"].items():
        np.testing.assert_allclose(np.mean(res["distance"], axis=0), res["mean_distance"], rtol=1e-5, err_msg=key)


def test_the_two_runs_agree_on_kappa(data):
    """The study and the scans compute κ each on their own: the same numbers at the horizons both have."""
    for mode in ("torque", "target_angle"):
        for T, kappa in data["summary"]["kappa"][mode].items():
            assert data["scans"]["kappa"][mode]["kappa"][T] == pytest.approx(kappa, rel=1e-9), (mode, T)


def test_kappa_in_the_data_is_that_of_a_dense_hessian_computed_now(data):
    from landscape_gym.analysis import condition_number, hessian
    from landscape_gym.objectives.pendulum import PendulumTrajectory

    for T in (10, 20, 50, 100):
        for mode in ("torque", "target_angle"):
            kappa = condition_number(hessian(PendulumTrajectory(horizon=T, action_mode=mode)))
            assert data["summary"]["kappa"][mode][str(T)] == pytest.approx(kappa, rel=1e-8), (mode, T)


@pytest.mark.parametrize(("value", "digits", "text"), [
    (3342.561, 3, "3.34e3"), (1905688.9, 3, "1.91e6"), (1905688.9, 4, "1.906e6"), (-0.10305, 3, "−0.103"),
    (599.0, 1, "600"), (1.796e-4, 2, "1.8e-4"), (9.497, 3, "9.5"), (14.0, 3, "14"), (0.0, 3, "0"),
    (float("inf"), 3, "∞"), (None, 3, "n/a"),
])
def test_numbers_are_written_as_the_docs_write_them(dn, value, digits, text):
    assert dn.num(value, digits) == text


def test_a_paragraph_keeps_equations_on_one_line(dn):
    text = dn.paragraph("word " * 20 + "at T = 20 and w ≈ 600", width=40)
    assert "T = 20" in text and "w ≈ 600" in text
    assert max(len(line) for line in text.splitlines()) <= 40


def test_a_missing_or_doubled_marker_names_the_block(dn):
    with pytest.raises(ValueError, match="block `findings-table`"):
        dn.replace_block("no markers here", "findings-table", "x")
    doubled = dn.BEGIN.format("a") + dn.BEGIN.format("a") + dn.END.format("a")
    with pytest.raises(ValueError, match="block `a`: expected one"):
        dn.replace_block(doubled, "a", "x")
    assert dn.replace_block(dn.BEGIN.format("a") + "old" + dn.END.format("a"), "a", "new") == (
        dn.BEGIN.format("a") + "\nnew\n" + dn.END.format("a"))


def test_a_missing_data_file_says_how_to_make_it(dn, tmp_path):
    with pytest.raises(FileNotFoundError, match="--import-data"):
        dn.load_data(tmp_path)


def test_import_copies_rounds_fig11_and_refuses_absolute_paths(dn, tmp_path):
    src = tmp_path / "gallery"
    for name, rel in dn.SOURCES.items():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        doc = {"results": {"a": {"distance": [[1.23456789, 0.000123456789]]}}} if name == "fig11.json" else {"x": 1}
        (src / rel).write_text(json.dumps(doc))
    out = tmp_path / "data"
    dn.import_data(src, out)
    assert json.loads((out / "fig11.json").read_text())["results"]["a"]["distance"] == [[1.23457, 0.000123457]]
    assert json.loads((out / "scans.json").read_text()) == {"x": 1}
    (src / dn.SOURCES["scans.json"]).write_text(json.dumps({"cmaes": {"source": "/home/me/fig11.json"}}))
    with pytest.raises(ValueError, match=r"absolute paths.*cmaes\.source: /home/me/fig11\.json"):
        dn.import_data(src, out)


def test_check_mode_reports_a_stale_page(dn, monkeypatch, tmp_path, capsys):
    assert dn.main(["--check"]) == 0
    stale = tmp_path / "findings.md"
    stale.write_text(dn.PAGES["findings"].read_text().replace("| reproduced | κ = 1.12", "| reproduced | κ = 1.13"))
    monkeypatch.setitem(dn.PAGES, "findings", stale)
    assert dn.main(["--check"]) == 1
    out = capsys.readouterr().out
    assert "-| Torque trajectories" in out and "out of date" in out


def _number(text: str) -> float:
    return float(text.replace("\u2009", "").replace(" ", "").replace(",", ""))


def test_the_curvature_table_of_analysis_md_matches_a_rerun():
    """analysis.md's dense eigenvalues and finite-difference Lanczos columns, and the bounds findings.md quotes beside
    its generated paragraph, recomputed (the autograd columns and the seconds are not rerun)."""
    from landscape_gym.analysis import hessian
    from landscape_gym.analysis.curvature import top_eigenpairs
    from landscape_gym.objectives.pendulum import PendulumTrajectory

    text = (ROOT / "docs" / "analysis.md").read_text()
    rows = re.findall(r"^\| (\d+) \| ([\d.\s]+) \| ([\d.e\s]+) \| ([\d.e\s]+) \| [^|]+ \| ([^|]+) \|$", text, re.M)
    assert [r[0] for r in rows] == ["10", "20", "50", "100", "200"]
    for T, lo, hi, kappa, fd in rows:
        f = PendulumTrajectory(horizon=int(T))
        ev = np.linalg.eigvalsh(hessian(f))
        for printed, exact in ((lo, ev[0]), (hi, ev[-1]), (kappa, ev[-1] / ev[0])):
            assert _number(printed) == pytest.approx(exact, rel=5e-4), (T, printed, exact)
        r = top_eigenpairs(f, f.center, solver="lanczos", method="fd")
        err, calls, evaluations, _ = (p.strip() for p in fd.split(","))
        assert (int(calls), int(_number(evaluations))) == (r.n_calls, r.n_evaluations), T
        worst = max(abs(r.eigenvalues[0] / ev[0] - 1), abs(r.eigenvalues[-1] / ev[-1] - 1))
        if worst > 1e-9:  # smaller errors are rounding noise that differs between machines
            assert float(err) == pytest.approx(worst, rel=0.1), (T, err, worst)
    page = (ROOT / "docs" / "findings.md").read_text()
    bound, resolvable = re.search(r"smallest\s+eigenvalue's error by ([\d.e-]+) of it, so these products resolve κ "
                                  r"up to about ([\d.e]+), twelve times", page).groups()
    assert float(bound) == pytest.approx(r.relative_errors[0], rel=0.05)
    assert float(resolvable) == pytest.approx(r.resolvable_kappa, rel=0.05)
    assert round(r.resolvable_kappa / r.kappa) == 12


def test_the_mujoco_verdicts_follow_the_data(dn, data):
    """The Fig. 18 verdict needs policy optimization's advantage to grow with the horizon *and* to be positive at the
    longest one; the Fig. 18 paragraph says PPO's returns grow only where they do."""
    changed = copy.deepcopy(data)
    f18 = changed["fig18_scaling"]
    f18["advantage_grows"], f18["advantages"] = True, [
        {"horizon": a["horizon"], "advantage": -1.0 + 0.1 * i} for i, a in enumerate(f18["advantages"])]
    assert "| not reproduced at this scale |" in dn.findings_mujoco_table(changed)  # grows, but never positive
    f18["advantages"] = [{"horizon": a["horizon"], "advantage": 0.5 - 0.1 * i}
                         for i, a in enumerate(f18["advantages"])]
    f18["advantage_grows"] = False
    assert "| not reproduced at this scale |" in dn.findings_mujoco_table(changed)  # positive, shrinking
    for row in f18["table"]:
        if row["policy"]:
            row["best_return_mean"] = 100.0 - row["horizon_s"]  # falls with the horizon
    text = dn.findings_fig18(changed)
    assert "grow with the episode" not in text and "best returns are" in text
