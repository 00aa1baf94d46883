"""Bad input, table-driven: every row is refused before any work starts, with the error type it promises and a
message that names the argument (or the config key, or the file path) it came from.

The rows cover the public API (planes, the grid, analysis, objectives, the pendulum env), the wrappers, the rollout
engines, CMA-ES, the SB3 callback and the CMA-ES hook, landscape files, and a few runs of the two commands (the bulk
of the command-line cases is ``tests/test_cli_errors.py``). Each row is ``(id, call, error, names)``: ``call()``
must raise ``error`` whose message contains ``names``. Envs are built once per module (:func:`_env`), sizes are
tiny, so the table runs in seconds.
"""

from __future__ import annotations

import functools
import os
import re
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import landscape_gym as lg  # registers the pendulum; the public face the LG_ROWS call
from landscape_gym import analysis
from landscape_gym import wrappers as W
from landscape_gym.cmaes import AskTell, make_budget, run_cmaes
from landscape_gym.engines import EngineChoice, EnvPool, OpenLoop
from landscape_gym.envs.pendulum import InvertedPendulumEnv, PendulumParams
from landscape_gym.grid.landscape import evaluate, grid_coordinates, load_landscape
from landscape_gym.grid.planes import Plane, eigenvector_plane, pca_plane, plane_from_directions, random_plane
from landscape_gym.objectives.pendulum import PendulumPolicy, PendulumTrajectory
from landscape_gym.objectives.synthetic import Bimodal, IllConditionedQuadratic, Rastrigin
from landscape_gym.objectives.trajectory import TrajectoryObjective

PID = "landscape_gym/InvertedPendulum-v0"
Z3 = np.zeros(3)
E1, E2, E3 = np.eye(3)


@functools.cache
def _env(env_id: str) -> gym.Env:
    """One env per id for the whole table: every row below fails before its wrapper touches the env."""
    return gym.make(env_id)


def pend() -> gym.Env:
    return _env(PID)


def hop() -> gym.Env:
    return _env("Hopper-v5")


def _pendulum_factory() -> gym.Env:
    return gym.make(PID)


@functools.cache
def _quadratic() -> IllConditionedQuadratic:
    return IllConditionedQuadratic(dim=3, k=1, eps=0.1)


@functools.cache
def _plane() -> Plane:
    return random_plane(Z3, seed=0)


def _cmaes(**kwargs: Any) -> Any:
    return run_cmaes(_quadratic(), **{"sigma0": 0.1, "max_generations": 1, "progress": False, **kwargs})


def _trajectory(**kwargs: Any) -> Any:
    return TrajectoryObjective(kwargs.pop("make_env", PID), **{"horizon_steps": 3, **kwargs})


@functools.cache
def _ppo() -> Any:
    import torch
    from stable_baselines3 import PPO

    torch.manual_seed(0)
    return PPO("MlpPolicy", PID, policy_kwargs={"net_arch": [4]}, n_steps=64, batch_size=64, device="cpu", seed=0)


def _policy(**kwargs: Any) -> Any:
    from landscape_gym.objectives.policy import SB3PolicyObjective

    model = kwargs.pop("model") if "model" in kwargs else _ppo()
    return SB3PolicyObjective(model, kwargs.pop("eval_env", PID), **{"max_steps": 5, **kwargs})


def _callback(**kwargs: Any) -> Any:
    from landscape_gym.callbacks import LandscapeCallback

    return LandscapeCallback(kwargs.pop("eval_env", PID), **kwargs)


def _hook(**kwargs: Any) -> Any:
    from landscape_gym.callbacks import CMAESLandscapeHook

    return CMAESLandscapeHook(**kwargs)


Row = tuple[str, Callable[[], Any], type[BaseException], str]
SEEDS = [("str", "1"), ("float", 1.5), ("negative", -1), ("bool", True)]

ROWS: list[Row] = [
    # -- seeds, wherever a seed is taken ---------------------------------------------------------------------
    *[(f"random_plane seed {k}", lambda s=s: random_plane(Z3, seed=s), ValueError, "`seed`") for k, s in SEEDS],
    ("random_plane seed None", lambda: random_plane(Z3, seed=None), ValueError, "`seed`"),
    *[(f"DeterministicReset seed {k}", lambda s=s: W.DeterministicReset(pend(), seed=s), ValueError, "`seed`")
      for k, s in SEEDS],
    *[(f"TrajectoryObjective seed {k}", lambda s=s: _trajectory(seed=s), ValueError, "`seed`") for k, s in SEEDS],
    *[(f"run_cmaes seed {k}", lambda s=s: _cmaes(seed=s), ValueError, "`seed`") for k, s in SEEDS],
    *[(f"SB3PolicyObjective seed {k}", lambda s=s: _policy(seed=s), ValueError, "`seed`") for k, s in SEEDS],
    ("SB3PolicyObjective noise_seed -1", lambda: _policy(noise_seed=-1), ValueError, "`noise_seed`"),
    ("check_determinism seed str", lambda: W.check_determinism(_pendulum_factory, seed="0"), ValueError, "`seed`"),
    ("require_determinism seed -1", lambda: W.require_determinism(_pendulum_factory, seed=-1), ValueError, "`seed`"),
    ("Plane seed -1", lambda: Plane(Z3, E1, E2, seed=-1), ValueError, "`seed`"),
    ("rollout seed str", lambda: EnvPool(_pendulum_factory).rollout(1, lambda o, t: o[:, :1], 2, seed="1"),
     ValueError, "`seed`"),
    ("rollout seed -1", lambda: EnvPool(_pendulum_factory).rollout(1, lambda o, t: o[:, :1], 2, seed=-1),
     ValueError, "`seed`"),
    ("rollout seeds float", lambda: EnvPool(_pendulum_factory).rollout(2, lambda o, t: o[:, :1], 2, seed=[0, 1.5]),
     ValueError, "`seed`"),
    ("AskTell seed -1", lambda: AskTell(Z3, 0.1, popsize=4, seed=-1), ValueError, "`seed`"),
    # -- planes ------------------------------------------------------------------------------------------------
    ("Plane u = 0", lambda: Plane(Z3, np.zeros(3), E2), ValueError, "`u`"),
    ("Plane v = 0", lambda: Plane(Z3, E1, np.zeros(3)), ValueError, "`v`"),
    ("Plane v parallel to u", lambda: Plane(Z3, E1 + E2, 2 * (E1 + E2)), ValueError, "`v` should not be parallel"),
    ("Plane v antiparallel", lambda: Plane(Z3, E1, -3 * E1), ValueError, "`v` should not be parallel"),
    ("Plane u NaN", lambda: Plane(Z3, np.array([np.nan, 0, 0]), E2), ValueError, "`u`"),
    ("Plane v inf", lambda: Plane(Z3, E1, np.array([0, np.inf, 0])), ValueError, "`v`"),
    ("Plane center 2-D", lambda: Plane(np.zeros((3, 1)), E1, E2), ValueError, "`center`"),
    ("Plane u wrong shape", lambda: Plane(Z3, np.ones(2), E2), ValueError, "`u`"),
    ("plane_from_directions u = 0", lambda: plane_from_directions(Z3, np.zeros(3), E2), ValueError, "`u`"),
    ("plane_from_directions parallel", lambda: plane_from_directions(Z3, E1, 1e-3 * E1), ValueError, "`v`"),
    ("plane_from_directions u str", lambda: plane_from_directions(Z3, "abc", E2), ValueError, "`u`"),
    ("plane_from_directions center NaN", lambda: plane_from_directions([np.nan, 0, 0], E1, E2), ValueError,
     "`center`"),
    ("eigenvector_plane 1-D", lambda: eigenvector_plane(np.zeros(1), np.eye(1)), ValueError, "`center`"),
    ("eigenvector_plane NaN hessian", lambda: eigenvector_plane(np.zeros(2), [[np.nan, 0], [0, 1]]), ValueError,
     "`hessian`"),
    ("eigenvector_plane hessian shape", lambda: eigenvector_plane(np.zeros(2), np.eye(3)), ValueError, "`hessian`"),
    ("pca_plane path on a line", lambda: pca_plane(Z3, np.outer(np.arange(5.0), E1)), ValueError, "`path`"),
    ("pca_plane path at one point", lambda: pca_plane(Z3, np.zeros((4, 3))), ValueError, "`path`"),
    ("pca_plane path NaN", lambda: pca_plane(Z3, np.full((4, 3), np.nan)), ValueError, "`path`"),
    ("pca_plane path too short", lambda: pca_plane(Z3, np.eye(3)[:2]), ValueError, "`path`"),
    ("random_plane center empty", lambda: random_plane([]), ValueError, "`center`"),
    ("random_plane center str", lambda: random_plane("abc"), ValueError, "`center`"),
    ("random_plane center 1-D", lambda: random_plane([1.0]), ValueError, "`center`"),
    ("random_plane normalization", lambda: random_plane(Z3, normalization="Filter"), ValueError, "`normalization`"),
    ("random_plane bias", lambda: random_plane(Z3, normalization="filter", shapes=[(3,)], bias="keep"), ValueError,
     "`bias`"),
    ("random_plane filter without shapes", lambda: random_plane(Z3, normalization="filter"), ValueError, "`shapes`"),
    ("random_plane shapes str", lambda: random_plane(Z3, normalization="filter", shapes="ab"), ValueError,
     "`shapes`"),
    ("random_plane shapes negative", lambda: random_plane(Z3, normalization="layer", shapes=[(-1, 3)]), ValueError,
     "`shapes`"),
    ("random_plane shapes do not cover", lambda: random_plane(Z3, normalization="filter", shapes=[(2,)]),
     ValueError, "`shapes`"),
    # -- the grid (landscape.evaluate) ------------------------------------------------------------------------
    ("evaluate resolution float", lambda: evaluate(_quadratic(), _plane(), 1.0, 2.7), ValueError, "`resolution`"),
    ("evaluate resolution huge", lambda: evaluate(_quadratic(), _plane(), 1.0, 10**6), ValueError, "`resolution`"),
    ("evaluate resolution bool", lambda: evaluate(_quadratic(), _plane(), 1.0, True), ValueError, "`resolution`"),
    ("evaluate extent huge", lambda: evaluate(_quadratic(), _plane(), 1e308, 3), ValueError, "`extent`"),
    ("evaluate extent 0", lambda: evaluate(_quadratic(), _plane(), 0.0, 3), ValueError, "`extent`"),
    ("evaluate extent NaN", lambda: evaluate(_quadratic(), _plane(), np.nan, 3), ValueError, "`extent`"),
    ("evaluate extent triple", lambda: evaluate(_quadratic(), _plane(), (1, 2, 3), 3), ValueError, "`extent`"),
    ("evaluate batch_size 0", lambda: evaluate(_quadratic(), _plane(), 1.0, 3, batch_size=0), ValueError,
     "`batch_size`"),
    ("evaluate backend", lambda: evaluate(_quadratic(), _plane(), 1.0, 3, backend="gpu"), ValueError, "`backend`"),
    ("evaluate workers 0", lambda: evaluate(_quadratic(), _plane(), 1.0, 3, workers=0), ValueError, "`workers`"),
    ("evaluate plane of another dimension", lambda: evaluate(_quadratic(), random_plane(np.zeros(4)), 1.0, 3),
     ValueError, "`plane`"),
    ("evaluate plane None", lambda: evaluate(_quadratic(), None, 1.0, 3), TypeError, "`plane`"),
    ("evaluate objective not an Objective", lambda: evaluate(lambda X: X, _plane(), 1.0, 3), TypeError,
     "`objective`"),
    ("grid_coordinates resolution negative", lambda: grid_coordinates(1.0, -3), ValueError, "`resolution`"),
    # -- analysis ----------------------------------------------------------------------------------------------
    ("hessian of a black box", lambda: analysis.hessian(object()), TypeError, "`objective`"),
    ("hessian x NaN", lambda: analysis.hessian(_quadratic(), [np.nan, 0, 0]), ValueError, "`x`"),
    ("condition_number not square", lambda: analysis.condition_number(np.zeros((2, 3))), ValueError, "`hessian`"),
    ("condition_number NaN", lambda: analysis.condition_number([[np.nan]]), ValueError, "`hessian`"),
    ("condition_number empty", lambda: analysis.condition_number(np.zeros((0, 0))), ValueError, "`hessian`"),
    ("kappa_2d zero basis column", lambda: analysis.kappa_2d(np.eye(3), np.zeros((3, 2))), ValueError, "`plane"),
    ("kappa_2d parallel basis", lambda: analysis.kappa_2d(np.eye(3), np.stack([E1, E1], 1)), ValueError, "`plane"),
    ("restrict_to_plane basis shape", lambda: analysis.restrict_to_plane(np.eye(3), np.eye(3)), ValueError,
     "`plane`"),
    ("fit_quadratic of an array", lambda: analysis.fit_quadratic(np.zeros((3, 3))), TypeError, "`landscape`"),
    ("count_local_optima of None", lambda: analysis.count_local_optima(None), TypeError, "`landscape`"),
    ("local_optima 3-D", lambda: analysis.local_optima(np.zeros((2, 2, 2))), ValueError, "`values` should be a 1D"),
    ("local_optima sense", lambda: analysis.local_optima(np.zeros((3, 3)), sense="maximize"), ValueError, "`sense`"),
    # -- objectives --------------------------------------------------------------------------------------------
    *[(f"IllConditionedQuadratic dim {d!r}", lambda d=d: IllConditionedQuadratic(dim=d), ValueError, "`dim`")
      for d in (0, 2.5, "3", True, None)],
    ("Rastrigin dim bool", lambda: Rastrigin(dim=True), ValueError, "`dim`"),
    ("IllConditionedQuadratic k float", lambda: IllConditionedQuadratic(3, k=1.5), ValueError, "`k`"),
    ("IllConditionedQuadratic k > dim", lambda: IllConditionedQuadratic(3, k=4), ValueError, "`k`"),
    ("IllConditionedQuadratic eps str", lambda: IllConditionedQuadratic(3, eps="0.1"), ValueError, "`eps`"),
    ("IllConditionedQuadratic eps NaN", lambda: IllConditionedQuadratic(3, eps=np.nan), ValueError, "`eps`"),
    ("Bimodal center_on", lambda: Bimodal(2, center_on="peak"), ValueError, "`center_on`"),
    ("PendulumTrajectory horizon 0", lambda: PendulumTrajectory(0), ValueError, "`horizon`"),
    ("PendulumTrajectory horizon float", lambda: PendulumTrajectory(2.5), ValueError, "`horizon`"),
    ("PendulumTrajectory w NaN", lambda: PendulumTrajectory(5, w=np.nan), ValueError, "`w`"),
    ("PendulumTrajectory n_knots float", lambda: PendulumTrajectory(5, n_knots=2.5), ValueError, "`n_knots`"),
    ("PendulumTrajectory n_knots > horizon", lambda: PendulumTrajectory(5, n_knots=9), ValueError, "`n_knots`"),
    ("PendulumTrajectory params dict", lambda: PendulumTrajectory(5, params={"dt": 0.1}), ValueError, "`params`"),
    ("PendulumTrajectory termination 0", lambda: PendulumTrajectory(5, termination=0), ValueError, "`termination`"),
    ("PendulumTrajectory reward_mode", lambda: PendulumTrajectory(5, reward_mode="return"), ValueError,
     "`reward_mode`"),
    ("PendulumPolicy initial_angles empty", lambda: PendulumPolicy(5, initial_angles=[]), ValueError,
     "`initial_angles`"),
    ("PendulumPolicy initial_angles NaN", lambda: PendulumPolicy(5, initial_angles=[0.1, np.nan]), ValueError,
     "`initial_angles`"),
    ("PendulumPolicy center NaN", lambda: PendulumPolicy(5, center=np.nan), ValueError, "`center`"),
    ("PendulumPolicy.global_optimum n float", lambda: PendulumPolicy(5).global_optimum(n=3.5), ValueError, "`n`"),
    ("PendulumPolicy.global_optimum refinements -1", lambda: PendulumPolicy(5).global_optimum(refinements=-1),
     ValueError, "`refinements`"),
    ("PendulumParams dt 0", lambda: PendulumParams(dt=0.0), ValueError, "`dt`"),
    ("PendulumParams length NaN", lambda: PendulumParams(length=np.nan), ValueError, "`length`"),
    ("PendulumParams kp str", lambda: PendulumParams(kp="1"), ValueError, "`kp`"),
    ("InvertedPendulumEnv params dict", lambda: InvertedPendulumEnv(params={"dt": 0.1}), ValueError, "`params`"),
    ("InvertedPendulumEnv max_torque 0", lambda: InvertedPendulumEnv(max_torque=0), ValueError, "`max_torque`"),
    ("TrajectoryObjective horizon_s below one step", lambda: _trajectory(make_env="Hopper-v5", horizon_steps=None,
                                                                         horizon_s=0.001, control_hz=20),
     ValueError, "`horizon_s`"),
    ("TrajectoryObjective horizon_steps float", lambda: _trajectory(horizon_steps=2.5), ValueError,
     "`horizon_steps`"),
    ("TrajectoryObjective both horizons", lambda: _trajectory(horizon_s=1.0), ValueError, "`horizon_s`"),
    ("TrajectoryObjective control_hz NaN", lambda: _trajectory(make_env="Hopper-v5", control_hz=np.nan), ValueError,
     "`control_hz`"),
    ("TrajectoryObjective parameterization", lambda: _trajectory(parameterization="torques"), ValueError,
     "`parameterization`"),
    ("TrajectoryObjective n_knots 1", lambda: _trajectory(parameterization="spline", n_knots=1), ValueError,
     "`n_knots`"),
    ("TrajectoryObjective engine", lambda: _trajectory(engine="gpu"), ValueError, "`engine`"),
    ("TrajectoryObjective threads 0", lambda: _trajectory(threads=0), ValueError, "`threads`"),
    ("TrajectoryObjective center NaN", lambda: _trajectory(center=np.full(3, np.nan)), ValueError, "`center`"),
    ("TrajectoryObjective center shape", lambda: _trajectory(center=np.zeros(5)), ValueError, "`center`"),
    ("TrajectoryObjective clip_actions str", lambda: _trajectory(clip_actions="no"), ValueError, "`clip_actions`"),
    ("TrajectoryObjective env_kwargs list", lambda: _trajectory(env_kwargs=[1]), ValueError, "`env_kwargs`"),
    ("TrajectoryObjective env_kwargs unknown", lambda: _trajectory(env_kwargs={"bogus": 1}), TypeError,
     "`env_kwargs`"),
    ("TrajectoryObjective make_env unknown id", lambda: _trajectory(make_env="Hoper-v5"), ValueError, "`make_env`"),
    ("TrajectoryObjective make_env int", lambda: _trajectory(make_env=3), TypeError, "`make_env`"),
    ("TrajectoryObjective pd_kwargs unknown", lambda: _trajectory(make_env="Hopper-v5", parameterization="pd",
                                                                  pd_kwargs={"kq": 1.0}), ValueError, "`pd_kwargs`"),
    ("TrajectoryObjective pd_kwargs without pd", lambda: _trajectory(pd_kwargs={"kp": 1.0}), ValueError,
     "`pd_kwargs`"),
    ("SB3PolicyObjective n_episodes 0", lambda: _policy(n_episodes=0), ValueError, "`n_episodes`"),
    ("SB3PolicyObjective max_steps float", lambda: _policy(max_steps=2.5), ValueError, "`max_steps`"),
    ("SB3PolicyObjective deterministic str", lambda: _policy(deterministic="no"), ValueError, "`deterministic`"),
    ("SB3PolicyObjective vec_normalize str", lambda: _policy(vec_normalize="yes"), ValueError, "`vec_normalize`"),
    ("SB3PolicyObjective env_kwargs list", lambda: _policy(env_kwargs=[1]), ValueError, "`env_kwargs`"),
    ("SB3PolicyObjective eval_env unknown id", lambda: _policy(eval_env="Nope-v0"), ValueError, "`eval_env`"),
    ("SB3PolicyObjective eval_env of another task", lambda: _policy(eval_env="Pendulum-v1"), ValueError,
     "`eval_env`"),
    ("SB3PolicyObjective model str", lambda: _policy(model="PPO"), TypeError, "`model`"),
    # -- wrappers ----------------------------------------------------------------------------------------------
    ("DeterministicReset zero_reset_noise str", lambda: W.DeterministicReset(pend(), zero_reset_noise="yes"),
     ValueError, "`zero_reset_noise`"),
    ("check_determinism n_steps 0", lambda: W.check_determinism(_pendulum_factory, n_steps=0), ValueError,
     "`n_steps`"),
    ("check_determinism atol NaN", lambda: W.check_determinism(_pendulum_factory, atol=np.nan), ValueError,
     "`atol`"),
    ("check_determinism actions empty", lambda: W.check_determinism(_pendulum_factory, actions=[]), ValueError,
     "`actions`"),
    ("check_determinism env int", lambda: W.check_determinism(3), ValueError, "`env`"),
    ("check_determinism policy int", lambda: W.check_determinism(_pendulum_factory, policy=3), ValueError,
     "`policy`"),
    ("require_determinism make_env int", lambda: W.require_determinism(3, name="make_env"), ValueError,
     "`make_env`"),
    ("AliveBonus bonus NaN", lambda: W.AliveBonus(pend(), bonus=np.nan), ValueError, "`bonus`"),
    ("AliveBonus bonus bool", lambda: W.AliveBonus(pend(), bonus=True), ValueError, "`bonus`"),
    ("AliveBonus penalty negative", lambda: W.AliveBonus(pend(), termination_penalty=-1), ValueError,
     "`termination_penalty`"),
    ("ExponentiatedReward mode", lambda: W.ExponentiatedReward(pend(), mode="both"), ValueError, "`mode`"),
    ("ExponentiatedReward cost_terms", lambda: W.ExponentiatedReward(pend(), cost_terms="swing"), ValueError,
     "`cost_terms`"),
    ("ExponentiatedReward weights list", lambda: W.ExponentiatedReward(pend(), weights=[1, 2]), ValueError,
     "`weights`"),
    ("ExponentiatedReward weights negative", lambda: W.ExponentiatedReward(pend(), weights={"angle": -1,
                                                                                            "torque": 1}),
     ValueError, "`weights['angle']`"),
    ("ExponentiatedReward weights misspelt", lambda: W.ExponentiatedReward(pend(), weights={"angel": 1,
                                                                                            "torque": 1}),
     ValueError, "`weights`"),
    ("ExponentiatedReward cost_kwargs unknown", lambda: W.ExponentiatedReward(
        pend(), cost_terms="locomotion", cost_kwargs={"speed": 1}), ValueError, "`cost_kwargs`"),
    ("locomotion_cost_terms target NaN", lambda: W.locomotion_cost_terms(target_velocity=np.nan), ValueError,
     "`target_velocity`"),
    ("locomotion_cost_terms terms empty", lambda: W.locomotion_cost_terms(terms=()), ValueError, "`terms`"),
    ("TargetStateActions kp negative", lambda: W.TargetStateActions(hop(), kp=-1), ValueError, "`kp`"),
    ("TargetStateActions kp str", lambda: W.TargetStateActions(hop(), kp="1"), ValueError, "`kp`"),
    ("TargetStateActions kp bool", lambda: W.TargetStateActions(hop(), kp=True), ValueError, "`kp`"),
    ("TargetStateActions kd NaN", lambda: W.TargetStateActions(hop(), kd=np.nan), ValueError, "`kd`"),
    ("TargetStateActions kp two values", lambda: W.TargetStateActions(hop(), kp=[1, 2]), ValueError, "`kp`"),
    ("TargetStateActions update", lambda: W.TargetStateActions(hop(), update="always"), ValueError, "`update`"),
    ("TargetStateActions target_low > high", lambda: W.TargetStateActions(hop(), target_low=1, target_high=0),
     ValueError, "`target_low`"),
    ("TargetStateActions on the pendulum", lambda: W.TargetStateActions(pend()), TypeError, "`TargetStateActions`"),
    ("EarlyTermination predicate None", lambda: W.EarlyTermination(pend()), ValueError, "`predicate`"),
    ("EarlyTermination predicate path", lambda: W.EarlyTermination(pend(), predicate="nope:fn"), ValueError,
     "`predicate`"),
    ("ObservationBoundsTermination indices empty", lambda: W.ObservationBoundsTermination(pend(), indices=[]),
     ValueError, "`indices`"),
    ("ObservationBoundsTermination indices float", lambda: W.ObservationBoundsTermination(pend(), indices=[0.5]),
     ValueError, "`indices`"),
    ("ObservationBoundsTermination indices bool", lambda: W.ObservationBoundsTermination(pend(), indices=[True]),
     ValueError, "`indices`"),
    ("ObservationBoundsTermination low NaN", lambda: W.ObservationBoundsTermination(pend(), low=np.nan), ValueError,
     "`low`"),
    ("ObservationBoundsTermination low str", lambda: W.ObservationBoundsTermination(pend(), low="a"), ValueError,
     "`low`"),
    ("HealthyRangeTermination nothing to check", lambda: W.HealthyRangeTermination(hop()), ValueError,
     "`qpos_ranges`"),
    ("HealthyRangeTermination unknown joint", lambda: W.HealthyRangeTermination(hop(), qpos_ranges={"hip": (0, 1)}),
     ValueError, "`qpos_ranges`"),
    ("HealthyRangeTermination bounds reversed", lambda: W.HealthyRangeTermination(
        hop(), qpos_ranges={"rootz": (1, 0)}), ValueError, "`qpos_ranges['rootz']`"),
    ("HealthyRangeTermination three bounds", lambda: W.HealthyRangeTermination(
        hop(), qvel_ranges={"rootz": (0, 1, 2)}), ValueError, "`qvel_ranges['rootz']`"),
    ("HealthyRangeTermination ranges list", lambda: W.HealthyRangeTermination(hop(), qpos_ranges=[(0, 1)]),
     ValueError, "`qpos_ranges`"),
    ("HealthyRangeTermination index float", lambda: W.HealthyRangeTermination(hop(), qpos_ranges={1.5: (0, 1)}),
     ValueError, "`qpos_ranges`"),
    ("HealthyRangeTermination use_env_is_healthy str", lambda: W.HealthyRangeTermination(
        hop(), use_env_is_healthy="yes"), ValueError, "`use_env_is_healthy`"),
    ("ContactTermination allowed unknown", lambda: W.ContactTermination(hop(), allowed_bodies=["hand"]), ValueError,
     "`allowed_bodies`"),
    ("ContactTermination allowed int", lambda: W.ContactTermination(hop(), allowed_bodies=3), ValueError,
     "`allowed_bodies`"),
    ("ContactTermination ground empty", lambda: W.ContactTermination(hop(), ground_bodies=[]), ValueError,
     "`ground_bodies`"),
    # -- rollout engines ---------------------------------------------------------------------------------------
    ("EnvPool make_env int", lambda: EnvPool(3), TypeError, "`make_env`"),
    ("EnvPool.rollout k 0", lambda: EnvPool(_pendulum_factory).rollout(0, lambda o, t: o, 3), ValueError, "`k`"),
    ("EnvPool.rollout max_steps float", lambda: EnvPool(_pendulum_factory).rollout(1, lambda o, t: o, 2.5),
     ValueError, "`max_steps`"),
    ("EnvPool.rollout act int", lambda: EnvPool(_pendulum_factory).rollout(1, 3, 3), ValueError, "`act`"),
    ("OpenLoop 2-D actions", lambda: OpenLoop(np.zeros((2, 3))), ValueError, "`actions`"),
    ("OpenLoop NaN actions", lambda: OpenLoop(np.full((1, 2, 1), np.nan)), ValueError, "`actions`"),
    ("EngineChoice engine", lambda: EngineChoice("fast", _pendulum_factory), ValueError, "`engine`"),
    ("EngineChoice make_env int", lambda: EngineChoice("generic", 3), ValueError, "`make_env`"),
    ("EngineChoice mujoco on the pendulum", lambda: EngineChoice("mujoco", _pendulum_factory), ValueError,
     "`engine='mujoco'`"),
    # -- CMA-ES ------------------------------------------------------------------------------------------------
    ("run_cmaes sigma0 0", lambda: _cmaes(sigma0=0), ValueError, "`sigma0`"),
    ("run_cmaes sigma0 NaN", lambda: _cmaes(sigma0=np.nan), ValueError, "`sigma0`"),
    ("run_cmaes popsize 1", lambda: _cmaes(popsize=1), ValueError, "`popsize`"),
    ("run_cmaes popsize float", lambda: _cmaes(popsize=2.5), ValueError, "`popsize`"),
    ("run_cmaes no budget", lambda: _cmaes(max_generations=None), ValueError, "`max_generations`"),
    ("run_cmaes max_generations 0", lambda: _cmaes(max_generations=0), ValueError, "`max_generations`"),
    ("run_cmaes max_evaluations below a generation", lambda: _cmaes(popsize=10, max_evaluations=5), ValueError,
     "`max_evaluations`"),
    ("run_cmaes step budget without a counter", lambda: _cmaes(max_simulated_steps=10), ValueError,
     "`max_simulated_steps`"),
    ("run_cmaes variant", lambda: _cmaes(variant="diag"), ValueError, "`variant`"),
    ("run_cmaes x0 shape", lambda: _cmaes(x0=np.zeros(2)), ValueError, "`x0`"),
    ("run_cmaes x0 NaN", lambda: _cmaes(x0=np.full(3, np.nan)), ValueError, "`x0`"),
    ("run_cmaes one hook not in a list", lambda: _cmaes(hooks=print), ValueError, "`hooks`"),
    ("run_cmaes hooks of ints", lambda: _cmaes(hooks=[3]), TypeError, "`hooks`"),
    ("run_cmaes options reserved", lambda: _cmaes(options={"popsize": 3}), ValueError, "`options`"),
    ("run_cmaes options misspelt", lambda: _cmaes(options={"tol_fun": 0}), ValueError, "`options`"),
    ("run_cmaes options list", lambda: _cmaes(options=[("tolfun", 0)]), ValueError, "`options`"),
    ("run_cmaes objective a function", lambda: run_cmaes(lambda X: X, sigma0=0.1, max_generations=1), TypeError,
     "`objective`"),
    ("run_cmaes progress str", lambda: _cmaes(progress="no"), ValueError, "`progress`"),
    ("make_budget max_simulated_steps float", lambda: make_budget(popsize=4, max_simulated_steps=1.5), ValueError,
     "`max_simulated_steps`"),
    ("AskTell sigma0 negative", lambda: AskTell(Z3, -1.0, popsize=4, seed=0), ValueError, "`sigma0`"),
    ("AskTell popsize 0", lambda: AskTell(Z3, 0.1, popsize=0, seed=0), ValueError, "`popsize`"),
    # -- the SB3 callback and the CMA-ES hook --------------------------------------------------------------------
    *[(f"LandscapeCallback seed {k}", lambda s=s: _callback(seed=s), ValueError, "`seed`") for k, s in SEEDS],
    ("LandscapeCallback every_timesteps 0", lambda: _callback(every_timesteps=0), ValueError, "`every_timesteps`"),
    ("LandscapeCallback resolution float", lambda: _callback(resolution=2.7), ValueError, "`resolution`"),
    ("LandscapeCallback extent NaN", lambda: _callback(extent=np.nan), ValueError, "`extent`"),
    ("LandscapeCallback n_episodes 0", lambda: _callback(n_episodes=0), ValueError, "`n_episodes`"),
    ("LandscapeCallback normalization", lambda: _callback(normalization="batch"), ValueError, "`normalization`"),
    ("LandscapeCallback max_overhead negative", lambda: _callback(max_overhead=-1), ValueError, "`max_overhead`"),
    ("LandscapeCallback eval_env int", lambda: _callback(eval_env=3), TypeError, "`eval_env`"),
    ("LandscapeCallback eval_env unknown id", lambda: _callback(eval_env="Nope-v0"), ValueError, "`eval_env`"),
    ("LandscapeCallback deterministic str", lambda: _callback(deterministic="no"), ValueError, "`deterministic`"),
    *[(f"CMAESLandscapeHook seed {k}", lambda s=s: _hook(seed=s), ValueError, "`seed`") for k, s in SEEDS],
    ("CMAESLandscapeHook every_generations 0", lambda: _hook(every_generations=0), ValueError,
     "`every_generations`"),
    ("CMAESLandscapeHook resolution float", lambda: _hook(resolution=2.7), ValueError, "`resolution`"),
    ("CMAESLandscapeHook extent 0", lambda: _hook(extent=0), ValueError, "`extent`"),
    ("CMAESLandscapeHook normalization filter", lambda: _hook(normalization="filter"), ValueError,
     "`normalization`"),
    ("CMAESLandscapeHook extent_unit", lambda: _hook(extent_unit="std"), ValueError, "`extent_unit`"),
    ("CMAESLandscapeHook step", lambda: _hook(step="time"), ValueError, "`step`"),
    ("CMAESLandscapeHook plane", lambda: _hook(plane="eigen"), ValueError, "`plane`"),
]


# -- the public face, called as a user would (``import landscape_gym as lg``) ---------------------------------------
# Each row is ``(id, call, error, message)``: ``message`` is a regex the error's text must match, naming the argument
# and what is allowed.
PID_LG = "landscape_gym/InvertedPendulum-v0"


@functools.cache
def _landscape() -> Any:
    return lg.evaluate(_quadratic(), _plane(), 1.0, 3)


def _lg_trajectory(**kwargs: Any) -> Any:
    return lg.TrajectoryObjective(PID_LG, **{"horizon_steps": 3, **kwargs})


def _eigvec_plane(**kwargs: Any) -> Any:
    return lg.eigenvector_plane(Z3, **kwargs)


def _ls(**kwargs: Any) -> Any:
    return lg.Landscape(**{"values": np.zeros((3, 3)), "alpha": np.zeros(3), "beta": np.zeros(3), "plane": _plane(),
                           **kwargs})


class _BlackBox(lg.Objective):
    """An objective without autograd."""

    def __init__(self) -> None:
        super().__init__(dim=3, center=Z3, sense="min", name="black box")

    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        return (X**2).sum(axis=1)


def _ev(resolution: Any = 3, **kwargs: Any) -> Any:
    return lg.evaluate(_quadratic(), _plane(), 1.0, resolution, **kwargs)


IS_BOOL = r"should be True or False. Received 'no'"
A_FOLDER = r"should be None or a folder \(a non-empty str or os.PathLike\)"
A_FILE = (r"`path` should be a landscape file path \(the .npz, the .json or their stem\) \(a non-empty str or "
          r"os.PathLike\)")
X_REAL = r"`X` should be a batch of K parameter vectors: real numbers \(int or float\) of shape \(K, 3\)\. Received "

LG_ROWS: list[Row] = [
    # -- evaluate: paths, metadata and booleans before any point is evaluated ----------------------------------
    ("lg.evaluate chunk_dir ''", lambda: _ev(chunk_dir=""), ValueError, rf"`chunk_dir` {A_FOLDER}\. Received ''$"),
    ("lg.evaluate chunk_dir blank", lambda: _ev(chunk_dir="  "), ValueError,
     rf"`chunk_dir` {A_FOLDER}\. Received '  '"),
    ("lg.evaluate chunk_dir 123", lambda: _ev(chunk_dir=123), ValueError, rf"`chunk_dir` {A_FOLDER}\. Received 123$"),
    ("lg.evaluate chunk_dir bytes", lambda: _ev(chunk_dir=b"store"), ValueError, rf"`chunk_dir` {A_FOLDER}"),
    ("lg.evaluate metadata str", lambda: _ev(metadata="notadict"), ValueError,
     r"`metadata` should be None or a mapping \(a dict\)\. Received 'notadict'"),
    ("lg.evaluate metadata list of pairs", lambda: _ev(metadata=[("a", 1)]), ValueError,
     r"`metadata` should be None or a mapping \(a dict\)"),
    ("lg.evaluate progress str", lambda: _ev(progress="no"), ValueError, rf"`progress` {IS_BOOL}"),
    ("lg.evaluate progress 1", lambda: _ev(progress=1), ValueError, r"`progress` should be True or False. Received 1"),
    ("lg.evaluate objective None", lambda: lg.evaluate(None, _plane(), 1.0, 3), TypeError,
     r"`objective` should be a landscape_gym Objective\. Received NoneType"),
    ("lg.evaluate resolution 1", lambda: _ev(resolution=1), ValueError,
     r"`resolution` should be an int >= 2\. Received 1"),
    ("lg.evaluate resolution triple", lambda: lg.evaluate(_quadratic(), _plane(), 1.0, [3, 3, 3]), ValueError,
     r"`resolution` should be a scalar or a pair\. Received 3 entries"),
    ("lg.evaluate batch_size float", lambda: _ev(batch_size=2.0), ValueError,
     r"`batch_size` should be an int >= 1\. Received 2\.0"),
    ("lg.evaluate workers str", lambda: _ev(workers="2"), ValueError,
     r"`workers` should be None or an int >= 1\. Received '2'"),
    ("lg.evaluate backend None", lambda: _ev(backend=None), ValueError,
     r"`backend` should be one of \('inprocess', 'processes', 'ray'\)\. Received None"),
    # -- the objective contract: the points X ----------------------------------------------------------------------
    ("objective X of strings", lambda: _quadratic()([["a"] * 3]), ValueError, X_REAL + r"entries of type str"),
    ("objective X of strings, wrong width", lambda: _quadratic()([["a"] * 10]), ValueError,
     X_REAL + r"entries of type str"),
    ("objective X None", lambda: _quadratic()(None), ValueError, X_REAL + r"entries of type NoneType"),
    ("objective X a str", lambda: _quadratic()("abc"), ValueError, X_REAL + r"a str: 'abc'"),
    ("objective X complex", lambda: _quadratic()([[1j, 0, 0]]), ValueError, X_REAL + r"complex entries"),
    ("objective X booleans", lambda: _quadratic()([[True, False, True]]), ValueError, X_REAL + r"booleans"),
    ("objective X ragged", lambda: _quadratic()([[1, 2, 3], [1]]), ValueError,
     X_REAL + r"an object numpy cannot make an array of"),
    ("objective X one vector", lambda: _quadratic()(np.zeros(3)), ValueError,
     r"`X` should have shape \(K, 3\) \(a batch of K parameter vectors\)\. Received shape \(3,\)"),
    ("PendulumTrajectory X of strings", lambda: lg.PendulumTrajectory(4)([["a"] * 4]), ValueError,
     r"`X` should be a batch of K parameter vectors: real numbers \(int or float\) of shape \(K, 4\)"),
    # -- objectives ------------------------------------------------------------------------------------------------
    ("lg.PendulumTrajectory horizon str", lambda: lg.PendulumTrajectory("10"), ValueError,
     r"`horizon` should be an int >= 1\. Received '10'"),
    ("lg.PendulumTrajectory action_mode", lambda: lg.PendulumTrajectory(10, action_mode="force"), ValueError,
     r"`action_mode` should be one of \('torque', 'target_angle'\)\. Received 'force'"),
    ("lg.PendulumTrajectory alive_bonus NaN", lambda: lg.PendulumTrajectory(10, alive_bonus=np.nan), ValueError,
     r"`alive_bonus` should be a finite number\. Received nan"),
    ("lg.PendulumTrajectory action_cost_on", lambda: lg.PendulumTrajectory(10, action_cost_on="speed"), ValueError,
     r"`action_cost_on` should be one of \('torque', 'action'\)\. Received 'speed'"),
    ("lg.PendulumTrajectory termination negative", lambda: lg.PendulumTrajectory(10, termination=-1.0), ValueError,
     r"`termination` should be None or a finite number > 0\. Received -1\.0"),
    ("lg.PendulumPolicy reward_mode", lambda: lg.PendulumPolicy(5, reward_mode="x"), ValueError,
     r"`reward_mode` should be one of \('cost', 'reward'\)\. Received 'x'"),
    ("lg.PendulumPolicy initial_angles str", lambda: lg.PendulumPolicy(5, initial_angles="abc"), ValueError,
     r"`initial_angles` should be an array of numbers\. Received 'abc'"),
    ("lg.TrajectoryObjective make_env int", lambda: lg.TrajectoryObjective(3, horizon_steps=3), TypeError,
     r"`make_env` should be an env id string, .* or a zero-argument callable returning a gymnasium.Env"),
    ("lg.TrajectoryObjective make_env unknown", lambda: lg.TrajectoryObjective("Nope-v0", horizon_steps=3),
     ValueError, r"`make_env` 'Nope-v0' is not a registered Gymnasium env id"),
    ("lg.TrajectoryObjective clip_actions str", lambda: _lg_trajectory(clip_actions="no"), ValueError,
     rf"`clip_actions` {IS_BOOL}"),
    ("lg.TrajectoryObjective check_determinism str", lambda: _lg_trajectory(check_determinism="no"), ValueError,
     rf"`check_determinism` {IS_BOOL}"),
    ("lg.TrajectoryObjective engine", lambda: _lg_trajectory(engine="fast"), ValueError,
     r"`engine` should be one of \('auto', 'generic', 'mujoco'\)\. Received 'fast'"),
    ("lg.TrajectoryObjective threads 0", lambda: _lg_trajectory(threads=0), ValueError,
     r"`threads` should be None or an int >= 1\. Received 0"),
    ("lg.TrajectoryObjective env_kwargs list", lambda: _lg_trajectory(env_kwargs=[1]), ValueError,
     r"`env_kwargs` should be None or a mapping \(a dict\)\. Received \[1\]"),
    ("lg.TrajectoryObjective center shape", lambda: _lg_trajectory(center=np.zeros(7)), ValueError,
     r"`center` should have shape \(3,\)\. Received \(7,\)"),
    ("lg.TrajectoryObjective no horizon", lambda: lg.TrajectoryObjective(PID_LG), ValueError,
     r"exactly one of `horizon_steps` and `horizon_s`"),
    ("lg.SB3PolicyObjective model str", lambda: lg.SB3PolicyObjective("ppo.zip", PID_LG), TypeError,
     r"`model` should be a stable_baselines3 algorithm or policy\. Received str"),
    ("lg.make_env env_id int", lambda: lg.make_env(3), TypeError,
     r"`env_id` should be a registered env id string\. Received 3"),
    ("lg.make_env seed -1", lambda: lg.make_env(PID_LG, seed=-1), ValueError, r"`seed` should be an int >= 0"),
    ("lg.make_env control_hz 0", lambda: lg.make_env(PID_LG, control_hz=0), ValueError,
     r"`control_hz` should be a finite number > 0\. Received 0"),
    ("lg.make_env max_episode_steps 0", lambda: lg.make_env(PID_LG, max_episode_steps=0), ValueError,
     r"`max_episode_steps` should be None or an int >= 1\. Received 0"),
    # -- planes ----------------------------------------------------------------------------------------------------
    ("lg.Plane normalization", lambda: lg.Plane(Z3, E1, E2, normalization="Filter"), ValueError,
     r"`normalization` should be one of \('unit', 'mean_length', 'filter', 'layer', 'none', 'custom'\)\. "
     r"Received 'Filter'"),
    ("lg.Plane kind int", lambda: lg.Plane(Z3, E1, E2, kind=3), ValueError,
     r"`kind` should be a non-empty str \('random', 'eigenvector', 'pca', 'custom', \.\.\.\)\. Received 3"),
    ("lg.Plane info list", lambda: lg.Plane(Z3, E1, E2, info=[1]), ValueError,
     r"`info` should be a mapping \(a dict\)\. Received \[1\]"),
    ("lg.Plane center str", lambda: lg.Plane("abc", E1, E2), ValueError,
     r"`center` should be an array of numbers\. Received 'abc'"),
    ("lg.random_plane center None", lambda: lg.random_plane(None), ValueError,
     r"`center` should be an array of numbers\. Received None"),
    ("lg.random_plane center 2-D", lambda: lg.random_plane(np.zeros((2, 2))), ValueError,
     r"`center` should have 1 dimension\(s\)\. Received shape \(2, 2\)"),
    ("lg.random_plane seed float", lambda: lg.random_plane(Z3, seed=0.5), ValueError,
     r"`seed` should be an int >= 0\. Received 0\.5"),
    ("lg.eigenvector_plane pair", lambda: _eigvec_plane(hessian=np.eye(3), pair="bottom"), ValueError,
     r"`pair` should be one of \('extremes', 'top'\)\. Received 'bottom'"),
    ("lg.eigenvector_plane nothing", lambda: _eigvec_plane(), ValueError,
     r"give either `hessian` or both `eigenvalues` and `eigenvectors`"),
    ("lg.eigenvector_plane eigenvalues alone", lambda: _eigvec_plane(eigenvalues=[1, 2]), ValueError,
     r"`eigenvalues` and `eigenvectors` should be given together"),
    ("lg.eigenvector_plane zero eigenvector", lambda: _eigvec_plane(eigenvalues=[1, 2], eigenvectors=np.zeros((3, 2))),
     ValueError, r"`eigenvectors` should have non-zero columns \(one eigenvector each\)\. Received zero column\(s\) "
                 r"\[0, 1\]"),
    ("lg.eigenvector_plane eigenvectors shape", lambda: _eigvec_plane(eigenvalues=[1, 2], eigenvectors=np.eye(3)),
     ValueError, r"`eigenvectors` should have shape \(3, n\) with n = len\(eigenvalues\) >= 2"),
    # -- landscapes and their files --------------------------------------------------------------------------------
    ("lg.Landscape plane None", lambda: _ls(plane=None), TypeError,
     r"`plane` should be a landscape_gym Plane\. Received NoneType"),
    ("lg.Landscape values str", lambda: _ls(values="abc"), ValueError,
     r"`values` should be an array of numbers\. Received 'abc'"),
    ("lg.Landscape values shape", lambda: _ls(values=np.zeros((2, 2))), ValueError,
     r"`values` should have shape \(3, 3\)\. Received \(2, 2\)"),
    ("lg.Landscape alpha 2-D", lambda: _ls(values=np.zeros((9, 3)), alpha=np.zeros((3, 3))), ValueError,
     r"`alpha` should have 1 dimension\(s\)\. Received shape \(3, 3\)"),
    ("lg.Landscape beta NaN", lambda: _ls(beta=[0.0, np.nan, 1.0]), ValueError, r"`beta` should be finite"),
    ("lg.Landscape sense", lambda: _ls(sense="maximize"), ValueError,
     r"`sense` should be one of \('min', 'max'\)\. Received 'maximize'"),
    ("lg.Landscape label int", lambda: _ls(label=3), ValueError,
     r"`label` should be a str \(what the values are: 'cost', 'reward', \.\.\.\)\. Received 3"),
    ("lg.Landscape metadata list", lambda: _ls(metadata=[1]), ValueError,
     r"`metadata` should be a mapping \(a dict\)\. Received \[1\]"),
    ("lg.Landscape objective str", lambda: _ls(objective="sphere"), ValueError,
     r"`objective` should be a mapping \(a dict\)\. Received 'sphere'"),
    ("lg.Landscape.save path ''", lambda: _landscape().save(""), ValueError, A_FILE + r"\. Received ''"),
    ("lg.Landscape.save path int", lambda: _landscape().save(3), ValueError, A_FILE + r"\. Received 3"),
    ("lg.Landscape.save metadata not JSON", lambda: _ls(metadata={"f": print}).save("never-written"), TypeError,
     r"`metadata` and `objective` of the landscape should be plain JSON .* to be saved"),
    ("lg.Landscape.blurred sigma 0", lambda: _landscape().blurred(0), ValueError,
     r"`sigma` should be a finite number > 0\. Received 0"),
    ("lg.load_landscape path ''", lambda: lg.load_landscape(""), ValueError, A_FILE + r"\. Received ''"),
    ("lg.load_landscape path None", lambda: lg.load_landscape(None), ValueError, A_FILE + r"\. Received None"),
    ("lg.load_landscape a folder", lambda: lg.load_landscape(Path(__file__).parent), FileNotFoundError,
     r"`path` should be a landscape file \(the .npz, the .json or their stem\)\. Received '.*tests', which is a "
     r"folder \(a run folder loads with load_run\)"),
    ("lg.load_run missing folder", lambda: lg.load_run("/nonexistent/run"), FileNotFoundError,
     r"`path` should be a run folder\. Received '/nonexistent/run', which is not a folder"),
    ("lg.find_runs missing folder", lambda: lg.find_runs("/nonexistent/runs"), FileNotFoundError,
     r"`path` should be a folder\. Received '/nonexistent/runs'"),
    # -- numbers about a landscape ---------------------------------------------------------------------------------
    ("lg.hessian x str", lambda: lg.hessian(_quadratic(), "abc"), ValueError,
     r"`x` should be an array of numbers\. Received 'abc'"),
    ("lg.hessian x shape", lambda: lg.hessian(_quadratic(), np.zeros(2)), ValueError,
     r"`x` should be a finite vector of shape \(3,\)\. Received shape \(2,\)"),
    ("lg.hessian of a black box", lambda: lg.hessian(_BlackBox()), TypeError,
     r"`objective` should be a TorchObjective \(differentiable\)\. Received _BlackBox; for black-box objectives "
     r"use kappa_2d_from_slice"),
    ("lg.condition_number str", lambda: lg.condition_number("abc"), ValueError,
     r"`hessian` should be an array of numbers\. Received 'abc'"),
    ("lg.condition_number 1-D", lambda: lg.condition_number(np.zeros(3)), ValueError,
     r"`hessian` should have 2 dimension\(s\)\. Received shape \(3,\)"),
    ("lg.kappa_2d plane None", lambda: lg.kappa_2d(np.eye(3), None), ValueError,
     r"`plane` should be a landscape_gym Plane or a \(3, 2\) matrix \[u v\] of finite numbers\. Received None"),
    ("lg.kappa_2d plane of another dimension", lambda: lg.kappa_2d(np.eye(4), _plane()), ValueError,
     r"`plane` basis should have shape \(4, 2\)\. Received \(3, 2\)"),
    # -- plotting and CMA-ES ---------------------------------------------------------------------------------------
    ("lg.landscape_figure scale", lambda: lg.landscape_figure(_landscape(), scale="loglog"), ValueError,
     r"`scale` should be one of \('linear', 'log', 'symlog', 'auto'\)\. Received 'loglog'"),
    ("lg.landscape_figure color_limits reversed", lambda: lg.landscape_figure(_landscape(), color_limits=(1, 0)),
     ValueError, r"`color_limits` should be a pair \(lo, hi\) with lo < hi\. Received \(1, 0\)"),
    ("lg.run_cmaes sigma0 str", lambda: lg.run_cmaes(_quadratic(), sigma0="0.1", max_generations=1), ValueError,
     r"`sigma0` should be a finite number > 0\. Received '0\.1'"),
    ("lg.run_cmaes checkpoint int", lambda: lg.run_cmaes(_quadratic(), sigma0=0.1, max_generations=1, checkpoint=3),
     TypeError, r"`checkpoint` should be a callable taking a RunState\. Received 3"),
    ("lg.run_cmaes resume str", lambda: lg.run_cmaes(_quadratic(), sigma0=0.1, max_generations=1, resume="x"),
     TypeError, r"`resume` should be a RunState \(written by a `checkpoint`\)\. Received str"),
    ("lg.run_cmaes max_evaluations float", lambda: lg.run_cmaes(_quadratic(), sigma0=0.1, max_evaluations=2.5),
     ValueError, r"`max_evaluations` should be None or an int >= 1\. Received 2\.5"),
    ("lg.run_cmaes progress str", lambda: lg.run_cmaes(_quadratic(), sigma0=0.1, max_generations=1, progress="no"),
     ValueError, rf"`progress` {IS_BOOL}"),
    ("lg.landscape_figure not a landscape", lambda: lg.landscape_figure(np.zeros((3, 3))), TypeError,
     r"`landscape` should be a landscape_gym Landscape \(from evaluate or load_landscape\)\. Received ndarray"),
    ("lg.landscape_figure log str", lambda: lg.landscape_figure(_landscape(), log="no"), ValueError,
     rf"`log` {IS_BOOL}"),
    ("lg.landscape_figure dpi 0", lambda: lg.landscape_figure(_landscape(), dpi=0), ValueError,
     r"`dpi` should be an int >= 1\. Received 0"),
    ("lg.landscape_figure size 0", lambda: lg.landscape_figure(_landscape(), size=(0, 1)), ValueError,
     r"`size` should be a finite number > 0\. Received 0"),
    ("lg.landscape_figure title int", lambda: lg.landscape_figure(_landscape(), title=3), TypeError,
     r"`title` should be None or a str\. Received 3"),
    ("lg.save_figure not a figure", lambda: lg.save_figure("fig", "a.png"), TypeError,
     r"`fig` should be a matplotlib Figure .*Received str"),
    ("lg.save_figure path not png", lambda: lg.save_figure(lg.landscape_figure(_landscape()), "a.xyz"),
     ValueError,
     r"`path` should end in \.png \(save_figure writes PNG\)\. Received 'a\.xyz'"),
    ("lg.save_figure path ''", lambda: lg.save_figure(lg.landscape_figure(_landscape()), ""),
     ValueError,
     r"`path` should be a file path \(\.png\) \(a non-empty str or os\.PathLike\)\. Received ''"),
    ("lg.load_run ''", lambda: lg.load_run(""), ValueError,
     r"`path` should be a run folder \(a non-empty str or os\.PathLike\)\. Received ''"),
    ("lg.load_run None", lambda: lg.load_run(None), ValueError, r"`path` should be a run folder .*Received None"),
    ("lg.find_runs max_depth -1", lambda: lg.find_runs(".", max_depth=-1), ValueError,
     r"`max_depth` should be an int >= 0\. Received -1"),
    ("lg.find_runs max_depth str", lambda: lg.find_runs(".", max_depth="2"), ValueError,
     r"`max_depth` should be an int >= 0\. Received '2'"),
    ("lg.make_env unknown id", lambda: lg.make_env("Nope-v0"), ValueError,
     r"`env_id` should be a registered Gymnasium env id\. Received 'Nope-v0'"),
    ("lg.make_env deterministic str", lambda: lg.make_env("Hopper-v5", deterministic="no"), ValueError,
     rf"`deterministic` {IS_BOOL}"),
]


@pytest.mark.parametrize(("call", "error", "message"), [pytest.param(*row[1:], id=row[0]) for row in LG_ROWS])
def test_the_public_face_refuses_bad_input_saying_what_is_allowed(tmp_path, monkeypatch, call, error, message):
    monkeypatch.chdir(tmp_path)  # a path refused must not have been written to, here or anywhere
    with pytest.raises(error) as err:
        call()
    assert re.search(message, str(err.value)), f"the message does not match {message!r}: {err.value}"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("call", "error", "names"), [pytest.param(*row[1:], id=row[0]) for row in ROWS])
def test_bad_input_is_refused_naming_the_argument(call, error, names):
    with pytest.raises(error) as err:
        call()
    assert names in str(err.value), f"the message does not name {names}: {err.value}"


def test_the_table_is_large_and_its_ids_unique():
    ids = [row[0] for row in ROWS]
    assert len(ids) == len(set(ids)), [i for i in ids if ids.count(i) > 1]
    assert len(ids) + len(FILE_ROWS) + len(CLI_ROWS) >= 120
    lg_ids = [row[0] for row in LG_ROWS]
    assert len(lg_ids) == len(set(lg_ids)) and not set(lg_ids) & set(ids)
    assert len(LG_ROWS) >= 60


# -- landscape files: a missing, truncated, corrupt or foreign file names its path -------------------------------
def _saved(tmp_path: Path) -> Path:
    ls = evaluate(_quadratic(), _plane(), 1.0, 3)
    return ls.save(tmp_path / "ls")


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


FILE_ROWS: list[tuple[str, Callable[[Path], None], str, type[BaseException]]] = [
    ("npz missing", lambda p: p.unlink(), ".npz", FileNotFoundError),
    ("json missing", lambda p: p.with_suffix(".json").unlink(), ".json", FileNotFoundError),
    ("npz truncated", _truncate, ".npz", ValueError),
    ("npz not a zip", lambda p: p.write_bytes(b"not a zip archive at all"), ".npz", ValueError),
    ("npz a single npy array", lambda p: np.save(open(p, "wb"), np.zeros(3)), ".npz", ValueError),
    ("npz without the values", lambda p: np.savez(open(p, "wb"), alpha=np.zeros(3)), ".npz", ValueError),
    ("json truncated", lambda p: _truncate(p.with_suffix(".json")), ".json", ValueError),
    ("json not an object", lambda p: p.with_suffix(".json").write_text("[1, 2]"), ".json", ValueError),
    ("json not utf-8", lambda p: p.with_suffix(".json").write_bytes(b"\xff\xfe{"), ".json", ValueError),
    ("zip of another file", lambda p: zipfile.ZipFile(p, "w").writestr("x.txt", "x"), ".npz", ValueError),
]


@pytest.mark.parametrize(("damage", "suffix", "error"), [pytest.param(*r[1:], id=r[0]) for r in FILE_ROWS])
def test_a_damaged_landscape_file_is_named(tmp_path, damage, suffix, error):
    npz = _saved(tmp_path)
    damage(npz)
    with pytest.raises(error) as err:
        load_landscape(npz)
    assert str(npz.with_suffix(suffix)) in str(err.value)


# -- the commands: one line naming the key or file, no traceback, exit code != 0 ---------------------------------
CLI_ROWS: list[tuple[str, list[str], str]] = [
    ("landscape-gym seed -1", ["landscape-gym", "seed=-1"], "`seed`"),
    ("landscape-gym every_timesteps 0", ["landscape-gym", "landscape.every_timesteps=0"],
     "`landscape.every_timesteps`"),
    ("landscape-gym learning_rate negative", ["landscape-gym", "algo.learning_rate=-1"], "`algo.learning_rate`"),
    ("landscape-gym-slice missing checkpoint", ["landscape-gym-slice", "{tmp}/missing/model.zip"], "{tmp}/missing"),
    ("landscape-gym-slice corrupt model.zip", ["landscape-gym-slice", "{tmp}/bad/model.zip"], "{tmp}/bad/model.zip"),
]


@pytest.mark.parametrize(("argv", "names"), [pytest.param(*r[1:], id=r[0]) for r in CLI_ROWS])
def test_a_bad_command_line_prints_one_line(tmp_path, argv, names):
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "model.zip").write_bytes(b"PK\x03\x04 truncated")
    exe = Path(sys.executable).with_name(argv[0])
    args = [str(exe)] + [a.format(tmp=tmp_path) for a in argv[1:]]
    if argv[0] == "landscape-gym":
        args.append(f"hydra.run.dir={tmp_path}/run")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    done = subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    out = done.stdout + done.stderr
    assert done.returncode != 0, out
    assert "Traceback" not in out, out
    assert names.format(tmp=tmp_path) in out, out
