"""The findings-table scans (landscape_gym.studies.scans), each on a tiny grid against a number known beforehand."""

import numpy as np
import pytest

from landscape_gym.objectives.pendulum import PendulumPolicy
from landscape_gym.studies import scans


def test_threshold_and_transitions_find_a_known_boundary():
    assert scans.threshold(lambda x: x >= 3.0, 1.0, 10.0, steps=30) == pytest.approx(3.0, rel=1e-6)
    assert scans.threshold(lambda x: x >= 3.0, 1.0, 10.0, log=False, steps=30) == pytest.approx(3.0, abs=1e-6)
    assert scans.threshold(lambda x: True, 1.0, 10.0) == 1.0
    assert scans.threshold(lambda x: False, 1.0, 10.0) is None
    found = scans.transitions([1.0, 2.0, 4.0], [False, True, False], lambda x: 1.5 <= x <= 3.0, steps=30)
    assert [t["to"] for t in found] == [True, False]
    assert [t["x"] for t in found] == pytest.approx([1.5, 3.0], rel=1e-6)


def test_kappa_scan_closed_form_cases():
    # w → ∞: the Hessian is ≈ 2w·I (the action cost), so κ → 1 and the diagonal carries it all (§4.1); with one
    # knot per step the spline matrix is the identity; at the optimum a reward's κ equals its cost's (§6).
    res = scans.kappa_scan((2, 5), steps_per_knot=1, knots_horizon=5, w=1e6)
    assert res["spline_basis_kappa"] == {"2": pytest.approx(1.0), "5": pytest.approx(1.0)}
    for T in ("2", "5"):
        assert res["torque"]["kappa"][T] == pytest.approx(1.0, abs=1e-6)
        assert res["torque"]["diagonal_share"][T] == pytest.approx(1.0, abs=1e-6)
        assert res["torque"]["kappa_spline"][T] == pytest.approx(res["torque"]["kappa"][T])
    assert res["max_reward_cost_kappa_deviation"] < 1e-9
    assert set(res["torque"]["knots_scan"]["kappa"]) == {"2", "3", "4"}


def test_kappa_scan_grows_with_T_for_torques_only():
    res = scans.kappa_scan((10, 50), knots_horizon=10)
    assert res["torque"]["kappa"]["50"] > 10 * res["torque"]["kappa"]["10"]
    assert res["target_angle"]["kappa"]["50"] < 10


def test_policy_false_optimum_scan_falls_only_for_a_huge_effort_cost():
    res = scans.policy_false_optimum_scan((1.0, 1e5), (100,), thetas=np.linspace(-0.4, 0.1, 51))
    assert res["stabilizing_gain"] == pytest.approx(-0.5 * 0.2 * 0.981)
    small, huge = res["100"]["rows"]
    # w = 1: the best gain holds the pendulum up (below the gain that cancels gravity), as a direct scan says.
    direct = np.linspace(-0.4, 0.1, 51)[np.argmin(PendulumPolicy(100, w=1.0)(np.linspace(-0.4, 0.1, 51)[:, None]))]
    assert small["global_theta"] == pytest.approx(direct) and small["global_theta"] < res["stabilizing_gain"]
    assert not small["global_falls"] and not any(small["falling"])
    # w = 1e5: any torque costs more than hanging down, so the best gain is ~0 and the pendulum falls.
    assert huge["global_falls"] and abs(huge["global_theta"]) <= 0.01
    assert 1.0 < res["100"]["w_falling_minimum"] <= res["100"]["w_falling_global"] < 1e5


def test_policy_false_optimum_scan_reward_hangs_without_termination_only():
    # With a huge w the reward's w·exp(−τ²) term pays most for τ = 0: hanging down wins, unless it terminates.
    thetas = np.linspace(-0.3, 0.1, 41)
    free = scans.policy_false_optimum_scan((1e4,), (200,), thetas=thetas, reward_mode="reward")["200"]["rows"][0]
    ended = scans.policy_false_optimum_scan((1e4,), (200,), thetas=thetas, reward_mode="reward",
                                            termination=2.0)["200"]["rows"][0]
    assert free["global_falls"] and free["global_theta"] == pytest.approx(0.0, abs=1e-9)
    assert not ended["global_falls"] and not any(ended["falling"])


def test_policy_termination_scan_cheap_actions_terminate_and_a_bonus_undoes_it():
    res = scans.policy_termination_scan((0.01, 1.0), (0.0, 30.0), thetas=np.linspace(-1.0, 6.0, 141))
    cheap, dear = res["by_w"]
    assert cheap["global_terminates"] == 1.0 and cheap["global_theta"] > 0  # push it over: end the costs early
    assert dear["global_terminates"] == 0.0 and dear["global_theta"] < 0
    assert [j["to"] for j in res["w_jumps"]] == [True] and 0.01 < res["w_jumps"][0]["x"] < 1.0
    at_bonus_w = res["by_bonus"][str(res["bonus_w"])]
    assert at_bonus_w[0]["global_terminates"] == 1.0 and at_bonus_w[1]["global_terminates"] == 0.0
    assert 0.0 < res["bonus_back"] < 30.0


def test_trajectory_multimodality_scan_short_horizon_has_one_optimum():
    # T = 10 is dominated by the w·τ² term (a near-isotropic bowl): the center is the only optimum.
    res = scans.trajectory_multimodality_scan((10,), (2.0,), seeds=(0, 1), resolution=11)
    assert res["cost_T10"] == [{"extent": 2.0, "grid_optima": 2, "other_optima": 0}]
    assert res["reward_T10"][0]["other_optima"] == 0


def test_trajectory_termination_scan_bonus_removes_the_termination_optima():
    res = scans.trajectory_termination_scan((0.0, 30.0), resolution=15, n_rays=16)
    assert res["cost"]["other_optima"] == 0 and res["cost"]["rays_rising"] == 1.0
    no_bonus, big_bonus = res["cost_termination"]
    assert no_bonus["rays_rising"] < 1.0
    assert big_bonus["other_optima"] == 0 and big_bonus["rays_rising"] == 1.0
    assert res["bonus_all_rays_rise"] is not None and res["bonus_all_rays_rise"] <= 30.0


def test_reward_flatness_scan_cost_stays_convex_reward_flattens_with_extent():
    res = scans.reward_flatness_scan((0.5, 256.0), (10,), resolution=11)
    assert [r["convex_share"] for r in res["cost_T10"]] == [1.0, 1.0]
    near, far = res["reward_T10"]
    assert far["flat"]["0.1"] > near["flat"]["0.1"] and far["convex_share"] < near["convex_share"]


def test_kappa_2d_scan_matches_section_10():
    res = scans.kappa_2d_scan((4,), (1, 4), eps=(0.0, 0.5), n_planes=5, pendulum_horizon=5)
    assert res["eps=0"]["k=1,d=4"]["share_infinite"] == 1.0  # det A = 0 for k = 1 (eq 17–18)
    assert res["eps=0"]["k=4,d=4"]["median_kappa_2d"] == pytest.approx(1.0)  # k = d: A = I
    assert res["eps=0.5"]["k=1,d=4"]["kappa"] == pytest.approx(2.0)  # κ = 1/ε
    assert res["eps=0.5"]["k=1,d=4"]["max_ratio"] <= 1.0 + 1e-12  # κ_2D ≤ κ (§10.1)
    assert res["pendulum"]["max_kappa_2d"] <= res["pendulum"]["kappa"] + 1e-9


def test_multimodality_scan_second_mode_leaves_the_plane_in_high_d():
    # d = 2: the plane is the whole space, so both modes of eq 20 show; d = 1000: the weaker one is far off it.
    res = scans.multimodality_scan((2, 1000), (0,), resolution=31)
    assert res["bimodal_mode"] == [2.0, 1.0]
    assert res["rastrigin_unit"][1] == 1.0 and res["rastrigin_mean_length"][1] > 1.0


def test_cmaes_first_to_distance_reads_the_first_generation_below():
    results = {"cost/torque/T10": {"mean_distance": [1.0, 0.1, 0.005], "distance": [[1.0, 0.1, 0.005]]},
               "reward/torque/T10": {"mean_distance": [1.0, 0.009, 0.001], "distance": [[1.0, 0.009, 0.001]]},
               "cost/torque/T50": {"mean_distance": [1.0, 0.5, 0.2], "distance": [[1.0, 0.5, 0.2]]}}
    res = scans.cmaes_first_to_distance(results, 1e-2)
    assert res["T10"]["cost/torque"]["generation"] == 3 and res["T10"]["reward/torque"]["generation"] == 2
    assert res["first"] == {"T10": ["reward/torque"], "T50": []}
    assert res["T50"]["cost/torque"] == {"generation": None, "final_mean_distance": 0.2, "runs_below": 0, "runs": 1}


@pytest.mark.parametrize("call,match", [
    (lambda: scans.threshold(lambda x: True, 2.0, 1.0), "`low` should be < `high`"),
    (lambda: scans.threshold(lambda x: True, 0.0, 1.0), "`low` should be a finite number > 0"),
    (lambda: scans.kappa_scan((10,), steps_per_knot=0), "`steps_per_knot` should be an int >= 1"),
    (lambda: scans.kappa_2d_scan(n_planes=0), "`n_planes` should be an int >= 1"),
    (lambda: scans.cmaes_first_to_distance({}, 0.0), "`threshold_distance` should be a finite number > 0"),
    (lambda: scans.policy_termination_scan(termination=0.0), "`termination` should be a finite number > 0"),
])
def test_bad_arguments_are_refused_by_name(call, match):
    with pytest.raises(ValueError, match=match):
        call()
