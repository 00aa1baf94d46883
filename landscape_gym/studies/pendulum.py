"""The paper's inverted-pendulum study (§3–§8, §10): one small builder per figure and a short driver.

:func:`run_pendulum_study` writes into ``out``:

============================  ==============================================================================
``fig02_random_slices``       four random slices of the T = 100 torque cost (§3.1, Fig. 2), zoomed and wide, κ_2D
                              each; ``fig02_slice_surface``: the first one as contour and 3D surface
``fig04_policy_w``            P-controller cost over θ for several action-cost weights w, T = 200, with a zoom;
                              global and local optima marked (Fig. 4)
``fig05_torque``              torque-action cost slices for T ∈ {10, 20, 50, 100, 200}, zoomed and wide, Hessians
                              and κ (Fig. 5)
``fig06_policy_T``            P-controller cost per step over θ for several T, optima marked (Fig. 6)
``fig07_target_angle``        the same as Fig. 5 with target-angle (PD) actions (§5, Fig. 7): the extents of Fig. 5
                              and, per T and row, its colour scale
``fig08_reward``              the eq-4 reward objective with torque actions, zoomed, wide and far (its flat far
                              field), Hessians and κ (§6, Fig. 8)
``fig09_termination``         trajectory slices with/without early termination and alive bonus (§7, Fig. 9), zoomed
                              and wide
``fig10_policy_term``         the P-controller objective with termination variants, w = 1 and w = 0.1 (§7, Fig. 10)
``fig19_isosurfaces``         isosurfaces of eq 11 (d = 3) with random planes, and each plane's isocontours with
                              κ_2D ≤ κ (§10.1, Fig. 19)
``fig20_quadratic``           random slices of ``‖x_{:k}‖²`` for several k and d, κ_2D each (§10.2, Fig. 20)
``fig21_multimodal``          Rastrigin and bimodal slices for several d, unit vs mean-length directions, zoomed
                              and wide (Fig. 21)
``kappa_vs_T``                κ of the Hessian at the optimum against T, both action modes and both reward modes
``kappa_lanczos_vs_dense``    κ of the cost Hessians against T three ways: the dense autograd Hessian, Lanczos on
                              autograd and on finite-difference Hessian-vector products; their relative errors
``summary.json``              every κ, κ_2D and optimum computed and every setting behind them (see
                              :func:`run_pendulum_study`)
``landscapes/``               every slice as a :class:`~landscape_gym.grid.landscape.Landscape` (npz + json)
============================  ==============================================================================

Holds :func:`run_pendulum_study` (the driver) and :data:`FIGURES` (the table of figure builders it runs, in
order; each takes a :class:`Study` and writes its figures and summary entries); :class:`Study` and
:data:`HORIZONS` come from :mod:`.pendulum_common`. The builders live in :mod:`.pendulum_trajectory`
(Fig. 2, 5, 7, 8, 9, κ), :mod:`.pendulum_policy` (Fig. 4, 6, 10) and :mod:`.pendulum_synthetic` (Fig. 19–21).

Figures are PNGs. Every slice is evaluated as one batch of grid points; every Hessian comes from
autograd. The whole study takes well under a minute and a half on one core.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from landscape_gym.common.threads import pin_threads
from landscape_gym.common.validation import check_int, check_seed
from landscape_gym.envs.pendulum import PendulumParams
from landscape_gym.grid.landscape import atomic_write_bytes, package_versions
from landscape_gym.objectives.pendulum import DEFAULT_INITIAL_ANGLES
from landscape_gym.studies.pendulum_common import HORIZONS, TERMINATION, TERMINATION_VARIANTS, Study
from landscape_gym.studies.pendulum_policy import (
    fig04_policy_weights,
    fig06_policy_horizons,
    fig10_policy_termination,
)
from landscape_gym.studies.pendulum_synthetic import fig19_isosurfaces, fig20_quadratic, fig21_multimodal
from landscape_gym.studies.pendulum_trajectory import (
    fig02_random_slices,
    fig05_07_08_horizons,
    fig09_trajectory_termination,
    kappa_lanczos,
    kappa_vs_horizon,
)

__all__ = ["FIGURES", "HORIZONS", "Study", "run_pendulum_study"]

FIGURES: tuple[tuple[str, Callable[[Study], None]], ...] = (
    ("fig02", fig02_random_slices),
    ("fig05/07/08", fig05_07_08_horizons),
    ("kappa", kappa_vs_horizon),  # reads the κ of fig05/07/08
    ("kappa_lanczos", kappa_lanczos),  # reads the dense κ of fig05/07/08
    ("fig04", fig04_policy_weights),
    ("fig06", fig06_policy_horizons),
    ("fig09", fig09_trajectory_termination),
    ("fig10", fig10_policy_termination),  # reads the policy optima of fig04
    ("fig19", fig19_isosurfaces),
    ("fig20", fig20_quadratic),
    ("fig21", fig21_multimodal),
)
"""The study's figure builders, in the order :func:`run_pendulum_study` runs them."""


def _settings() -> dict[str, Any]:
    """The settings every entry shares: physics, PD gains, initial states, termination, the senses."""
    return {
        "pendulum": asdict(PendulumParams()),
        "pd_gains": {"kp": PendulumParams().kp, "kd": PendulumParams().kd,
                     "used_by": "target_angle actions: tau = kp (target - alpha) + kd omega"},
        "trajectory_initial_state": {"alpha": 0.0, "omega": 0.0},
        "policy": {"T": 200, "initial_angles": list(DEFAULT_INITIAL_ANGLES), "controller": "tau = theta * alpha"},
        "termination_threshold": TERMINATION,
        "termination_variants": [{"label": v[3], "reward_mode": v[0], "termination": v[1], "alive_bonus": v[2]}
                                 for v in TERMINATION_VARIANTS],
        "sense": {"cost": "min", "reward": "max"},
        "kappa": {"w": 1.0, "reward_mode": "cost", "sense": "min", "center": "optimum (all-zero actions)"},
        "kappa_reward": {"w": 1.0, "reward_mode": "reward", "sense": "max", "center": "optimum (all-zero actions)"},
    }


def run_pendulum_study(out: str | Path = "outputs/pendulum_study", *, resolution: int = 51, seed: int = 0,
                       horizons: tuple[int, ...] = HORIZONS, progress: bool = True) -> dict[str, Any]:
    """Run the study, write the figures and ``summary.json`` into ``out``; returns the summary.

    ``summary`` keys:

    - ``kappa[action_mode][str(T)]``: κ of the cost Hessian (w = 1) at the optimum, ``action_mode`` in
      ``torque``/``target_angle``; ``kappa_reward[action_mode][str(T)]`` the same for the eq-4 reward.
    - ``kappa_2d``: κ_2D of each random slice of Fig. 2 (the Hessian restricted to the plane), with κ;
      ``kappa_2d_quadratic``: κ and each Fig. 19 plane's κ_2D (and its directions) for eq 11, d = 3;
      ``kappa_2d_eq12``: κ_2D of each Fig. 20 slice (``"inf"`` where singular).
    - ``policy_optimum[variant][str(w)]``: the global optimum θ (and its value) of the P-controller objective
      (T = 200) on θ ∈ [−2, 2] for ``variant`` in ``cost``, ``reward``, ``cost_termination``,
      ``reward_termination``; ``policy_optimum_alive_bonus[str(w)]`` the same with termination and alive bonus
      10 (Fig. 10's weights); ``policy_local_optima[str(w)]``: the local minima of the cost on θ ∈ [−1, 0.2];
      ``policy_initial_angles``: the initial angles of its episodes; ``policy_optimum_T[str(T)]``: the global
      optimum (and the local minima on θ ∈ [−1, 0.2]) of the cost per T (Fig. 6).
    - ``settings``: what every entry shares (physics, the PD gains kp, kd of target-angle actions, initial
      states, termination threshold and variants, the sense of costs and rewards).
    - ``figures[name]``: per figure, every setting behind it: its objectives (T, w, action and reward modes,
      kp, kd, termination, alive bonus, sense, initial angles), extents (zoomed and wide), seeds, θ ranges,
      which panels share colours, the refined local optima of every slice panel (``local_optima``).
    - ``target_angle_action_cost``: what the action term of the target-angle objective penalizes.
    """
    from tqdm.auto import tqdm

    pin_threads(1)  # one thread: torch's default oversubscribes small machines (see threads.pin_threads)
    study = Study(Path(out), check_int(resolution, "resolution", low=3), check_seed(seed),
                  tuple(check_int(T, "horizons", low=1) for T in horizons))
    (study.out / "landscapes").mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    study.summary.update({
        "target_angle_action_cost": "torque (eq 3 as written: the action term is w·τ² of the PD torque)",
        "resolution": study.resolution, "seed": study.seed, "horizons": list(study.horizons),
        "policy_initial_angles": list(DEFAULT_INITIAL_ANGLES),
        "termination_threshold": TERMINATION,
        "settings": _settings(),
    })
    bar = tqdm(FIGURES, desc="pendulum study", disable=not progress)
    for label, build in bar:
        bar.set_postfix_str(label)
        build(study)
    bar.close()
    study.summary["seconds"] = time.perf_counter() - t_start
    study.summary["versions"] = package_versions()
    atomic_write_bytes(study.out / "summary.json", json.dumps(study.summary, indent=2).encode())
    return study.summary
