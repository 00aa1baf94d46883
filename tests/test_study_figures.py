"""The pendulum study's figures as files: every builder writes its PNGs at print resolution, and summary.json
holds every setting a reader needs to rebuild them (no pixel comparison with stored images)."""

import json

import pytest
from PIL import Image

from landscape_gym.plotting import CENTER_LABELS
from landscape_gym.studies.pendulum import FIGURES, run_pendulum_study

pytestmark = pytest.mark.slow  # one run of the whole study at a small resolution (tens of seconds)

# The files each builder of FIGURES writes.
FILES = {
    "fig02": {"fig02_random_slices", "fig02_slice_surface"},
    "fig05/07/08": {"fig05_torque", "fig07_target_angle", "fig08_reward"},
    "kappa": {"kappa_vs_T"},
    "kappa_lanczos": {"kappa_lanczos_vs_dense"},
    "fig04": {"fig04_policy_w"},
    "fig06": {"fig06_policy_T"},
    "fig09": {"fig09_termination"},
    "fig10": {"fig10_policy_term"},
    "fig19": {"fig19_isosurfaces"},
    "fig20": {"fig20_quadratic"},
    "fig21": {"fig21_multimodal"},
}
SLICE_FIGURES = ("fig02_random_slices", "fig05_torque", "fig07_target_angle", "fig08_reward", "fig09_termination",
                 "fig21_multimodal")
TRAJECTORY_KEYS = {"T", "action_mode", "reward_mode", "sense", "w", "kp", "kd", "termination", "alive_bonus",
                   "initial_state"}
POLICY_KEYS = {"T", "reward_mode", "sense", "w", "termination", "alive_bonus", "initial_angles"}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    summary = run_pendulum_study(out, resolution=7, horizons=(10, 50), progress=False)
    return out, summary


def test_every_builder_wrote_its_files(study):
    out, _ = study
    assert set(FILES) == {label for label, _ in FIGURES}  # a new builder needs its files listed here
    assert {p.stem for p in out.glob("*.png")} == set().union(*FILES.values())
    assert (out / "summary.json").is_file()


def test_summary_holds_every_entry(study):
    out, summary = study
    assert json.loads((out / "summary.json").read_text())["kappa"] == summary["kappa"]
    assert set(summary["kappa"]["torque"]) == {"10", "50"}
    assert set(summary["kappa_reward"]) == {"torque", "target_angle"}
    assert summary["kappa"]["torque"]["10"] == pytest.approx(1.12, rel=1e-2)
    assert summary["kappa"]["torque"]["50"] == pytest.approx(78.9, rel=1e-2)
    assert set(summary["policy_optimum"]) == {"cost", "reward", "cost_termination", "reward_termination"}
    assert len(summary["kappa_2d"]["slices"]) == 4
    # zoomed and wide: fig02 (4 planes x 3 rows), fig05/07/08 (4 formulations x 2 horizons x 2, and the far
    # row of fig08), fig09 (5 x 2), fig19 (3 planes), fig20 (9), fig21 (16 x 2)
    assert len(list((out / "landscapes").glob("*.npz"))) == 4 * 3 + 4 * 2 * 2 + 2 + 5 * 2 + 3 + 9 + 16 * 2


def test_every_png_is_print_resolution(study):
    out, _ = study
    for png in sorted(out.glob("*.png")):
        with Image.open(png) as im:
            dpi = im.info.get("dpi", (0, 0))
            assert min(dpi) >= 199.5, (png.name, dpi)
            assert 1000 <= im.width <= 6000 and 600 <= im.height <= 6000, (png.name, im.size)


def test_summary_records_the_settings(study):
    out, summary = study
    saved = json.loads((out / "summary.json").read_text())
    assert saved["settings"]["pd_gains"]["kp"] == 1.0 and saved["settings"]["pd_gains"]["kd"] == -1.0
    assert saved["settings"]["termination_threshold"] == 2.0
    assert len(saved["settings"]["policy"]["initial_angles"]) == 10
    assert saved["settings"]["sense"] == {"cost": "min", "reward": "max"}
    figures = saved["figures"]
    for name in SLICE_FIGURES:
        assert {"zoomed", "wide"} <= set(figures[name]["extents"]), name
    for name in ("fig05_torque", "fig07_target_angle", "fig08_reward", "fig09_termination"):
        for entry in figures[name]["objectives"]:
            assert TRAJECTORY_KEYS <= set(entry), (name, entry)
    for entry in figures["fig07_target_angle"]["objectives"]:
        assert (entry["kp"], entry["kd"]) == (1.0, -1.0) and entry["action_mode"] == "target_angle"
    for entry in figures["fig09_termination"]["objectives"]:
        assert entry["sense"] == ("min" if entry["reward_mode"] == "cost" else "max")
    assert {e["alive_bonus"] for e in figures["fig09_termination"]["objectives"]} == {0.0, 10.0}
    for entry in figures["fig10_policy_term"]["objectives"]:
        assert POLICY_KEYS <= set(entry), entry
    assert POLICY_KEYS <= set(figures["fig04_policy_w"]["objective"])
    assert summary["figures"] == saved["figures"]


def test_fig05_and_fig07_share_extents(study):
    _, summary = study
    assert summary["figures"]["fig05_torque"]["extents"] == summary["figures"]["fig07_target_angle"]["extents"]


def test_every_policy_optimum_lies_in_the_plotted_range(study):
    _, summary = study
    lo, hi = summary["figures"]["fig10_policy_term"]["theta_range"]
    thetas = [v["theta"] for variant in summary["policy_optimum"].values() for v in variant.values()]
    thetas += [v["theta"] for v in summary["policy_optimum_alive_bonus"].values()]
    assert max(thetas) > 1.5  # termination at w = 0.1: the optimum pushes the pendulum over
    assert all(lo <= t <= hi for t in thetas)
    f4 = summary["figures"]["fig04_policy_w"]
    lo4, hi4 = f4["theta_range"]
    assert all(lo4 <= v["theta"] <= hi4 for v in summary["policy_optimum"]["cost"].values())
    assert all(lo4 <= t <= hi4 for ts in f4["local_optima"].values() for t in ts)


def test_kappa_lanczos_matches_the_dense_hessian(study):
    out, summary = study
    with Image.open(out / "kappa_lanczos_vs_dense.png") as im:
        assert min(im.info.get("dpi", (0, 0))) >= 199.5
    saved = json.loads((out / "summary.json").read_text())["kappa_lanczos"]
    assert saved == summary["kappa_lanczos"]
    assert set(saved) == {"torque", "target_angle"}
    for mode, per_T in saved.items():
        assert set(per_T) == {"10", "50"}
        for T, entry in per_T.items():
            assert {"dense", "lanczos_autograd", "lanczos_fd", "resolved_fd", "n_evaluations_fd"} <= set(entry)
            assert entry["dense"] == summary["kappa"][mode][T]
            assert abs(entry["lanczos_autograd"] - entry["dense"]) < 0.01 * entry["dense"], (mode, T, entry)
            assert isinstance(entry["resolved_fd"], bool) and isinstance(entry["n_evaluations_fd"], int)
            assert entry["n_evaluations_fd"] > 0
    assert summary["figures"]["kappa_lanczos_vs_dense"]["lanczos"]["solver"] == "lanczos"


def test_fig19_kappa_2d_at_most_kappa(study):
    _, summary = study
    q = summary["kappa_2d_quadratic"]
    assert q["kappa"] == pytest.approx(10.0)
    assert len(q["planes"]) == 3
    assert all(0 < p["kappa_2d"] <= q["kappa"] * (1 + 1e-9) for p in q["planes"])


def test_every_slice_names_its_center(study):
    out, _ = study
    centers = {}
    for doc in (out / "landscapes").glob("*.json"):
        centers[doc.stem] = json.loads(doc.read_text())["metadata"].get("center")
    assert centers and all(c in CENTER_LABELS for c in centers.values()), centers
    assert centers["fig21_bimodal_origin_d2"] == "origin" and centers["fig21_bimodal_mode_d2"] == "optimum"


def test_every_marked_policy_minimum_is_a_local_minimum_of_eqs_1_to_3(study):
    # Fig. 10's marks, refined between grid points, checked with the plain-Python loop of tests/test_pendulum.py:
    # the cost (or minus the reward) is no lower a little to either side of each marked θ.
    from tests.test_pendulum import reference_trajectory

    _, summary = study
    checked = 0
    for entry in summary["figures"]["fig10_policy_term"]["objectives"]:
        sign = 1.0 if entry["reward_mode"] == "cost" else -1.0

        def cost(theta, entry=entry, sign=sign):
            return sign * sum(reference_trajectory(entry["T"], reward_mode=entry["reward_mode"], w=entry["w"],
                                                   termination=entry["termination"], bonus=entry["alive_bonus"],
                                                   alpha0=a, gain=theta)
                              for a in entry["initial_angles"]) / len(entry["initial_angles"])

        assert 1 <= len(entry["local_optima"]) <= min(2, entry["n_local_optima"])  # the best of each regime
        for theta in entry["local_optima"]:
            assert cost(theta) <= min(cost(theta - 1e-4), cost(theta + 1e-4)) + 1e-9, (entry["label"], theta)
            checked += 1
    assert checked >= 10  # every panel marks at least one
