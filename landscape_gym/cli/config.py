"""The Hydra configuration of the ``landscape-gym`` command: one dataclass per config group, in the ConfigStore.

Holds the structured configs (schemas) that the YAML files under ``conf/`` (shipped as ``landscape_gym.conf``)
extend, :func:`register_configs` that stores them, and :func:`validate`:

================================  =======================================================================
``base_config``                   :class:`Config`, the top level (seed, horizon, budget, resume, what to run)
``base_env``                      :class:`EnvConfig` (``conf/env/*.yaml``: pendulum, hopper, walker2d, ...)
``base_ppo``, ``base_a2c``,       :class:`~landscape_gym.cli.algos.PPOConfig`, ``A2CConfig``, ``SACConfig``,
``base_sac``, ``base_td3``,       ``TD3Config``, ``DDPGConfig`` (:mod:`landscape_gym.cli.algos`): SB3's own
``base_ddpg``                     defaults
``base_cmaes``                    :class:`CMAESConfig`: trajectory optimization with CMA-ES
``wrappers``                      :class:`WrappersConfig` (options in ``conf/wrappers/*.yaml`` switch one on)
``base_landscape``                :class:`LandscapeConfig`
================================  =======================================================================

The schemas are stored at the ConfigStore's root, not in the groups they are the schemas of: Hydra's ``--help``
lists every config of a group as an option (``Hydra.format_config_groups``), and a schema is no option. A group's
YAML extends its schema with ``defaults: [/base_ppo@_here_, _self_]``.

Because every node is typed, a misspelt key (``algo.lerning_rate=1``), a wrong type (``seed=abc``) or a misspelt
choice (``algo.variant=sepp``: "Invalid value 'sepp', expected one of [full, sep, vkd]") fails with Hydra's message
naming the key before anything is built or trained. A choice field is typed by an Enum of
:mod:`landscape_gym.cli.choices` (built from the constant of the module that implements the choice; its members are
strings equal to their names; ``landscape.plane``'s :data:`SlicePlane` is built here from :data:`PLANES`). What types
cannot check (a registered env id, ranges, budgets, one field against another) :func:`validate` checks right after
composition.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from landscape_gym.callbacks.slice_spec import DIRECTIONS
from landscape_gym.cli.algos import A2CConfig, DDPGConfig, PPOConfig, SACConfig, TD3Config
from landscape_gym.cli.checks import validate
from landscape_gym.cli.choices import (
    ALGORITHMS,
    RUNS,
    Algorithm,
    Choice,
    Engine,
    ExpRewardMode,
    Normalization,
    OnError,
    Parameterization,
    PDEnvAction,
    PDUpdate,
    Run,
    SliceMode,
    TerminationKind,
    Variant,
)
from landscape_gym.common.validation import check_number

__all__ = ["ALGORITHMS", "PLANES", "RUNS", "A2CConfig", "AliveBonusConfig", "CMAESConfig", "Config", "DDPGConfig",
           "DeterminismConfig", "EnvConfig", "ExpRewardConfig", "LandscapeConfig", "PDConfig", "PPOConfig",
           "PendulumStudyConfig", "SACConfig", "SlicePlane", "TD3Config", "TerminationConfig", "WrappersConfig",
           "horizon_tag", "register_configs", "slug", "validate"]

PLANES: tuple[str, ...] = DIRECTIONS
"""The planes of a slice (``landscape.plane``, ``landscape-gym-slice --plane``; the callbacks' ``DIRECTIONS``):
seeded random directions, or the two extreme Hessian eigenvectors at the slice's center
(:func:`landscape_gym.analysis.curvature.hessian_plane`)."""
SlicePlane = Choice("SlicePlane", {p: p for p in PLANES}, module=__name__, qualname="SlicePlane")

# -- env ----------------------------------------------------------------------------------------------------
@dataclass
class EnvConfig:
    """Which Gymnasium env to make, and at what control rate."""

    name: str = MISSING
    """Short name used in run names and figure labels ("hopper")."""
    id: str = MISSING
    """A registered Gymnasium env id ("Hopper-v5", "landscape_gym/InvertedPendulum-v0", any other)."""
    control_hz: float | None = None
    """Control rate of a MuJoCo env, set through its frame_skip (the paper: 20 Hz); null keeps the env's own."""
    step_seconds: float | None = None
    """Seconds per control step for envs without a `dt` attribute (the pendulum: 0.1); used by horizon_s."""
    kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments of gymnasium.make (e.g. {terminate_when_unhealthy: false})."""


# -- algorithms (the SB3 ones are in landscape_gym.cli.algos) -------------------------------------------
@dataclass
class CMAESConfig:
    """Open-loop trajectory optimization from the fixed initial state with CMA-ES (pycma)."""

    name: Algorithm = Algorithm.cmaes
    """Algorithm name (fixed)."""
    sigma0: float = 0.5
    """Initial step size, in action units."""
    popsize: int | None = None
    """Candidates per generation; null: pycma's 4 + 3 ln(d)."""
    variant: Variant = Variant.full
    """"full" (CMA-ES), "sep" (diagonal covariance) or "vkd" (diagonal + rank-k)."""
    parameterization: Parameterization = Parameterization.actions
    """"actions" (one action per control step) or "spline" (n_knots Catmull-Rom knots). With wrappers=pd the
    actions are PD target positions."""
    n_knots: int | None = None
    """Knots of the spline parameterization (or set knots_per_second)."""
    knots_per_second: float | None = None
    """Knots of the spline per second of horizon: n_knots = round(horizon seconds x knots_per_second) + 1, in
    [2, horizon steps], so one spline config serves every horizon of a sweep (excludes n_knots)."""
    engine: Engine = Engine.auto
    """Rollout engine: "auto" (a MuJoCo engine where it reproduces the env), "generic" or "mujoco"."""

    @staticmethod
    def check_knots(algo: Any) -> None:
        """Refuse an ``algo`` node whose knot settings contradict: both ``n_knots`` and ``knots_per_second``, a
        spline with neither, or ``knots_per_second`` without a spline (``ValueError`` naming the keys)."""
        n_knots, per_second = algo.n_knots, algo.knots_per_second
        check_number(per_second, "algo.knots_per_second", low=0, low_open=True, optional=True)
        if n_knots is not None and per_second is not None:
            raise ValueError("`algo.n_knots` and `algo.knots_per_second` are both set; set one of them (the other "
                             f"null). Received n_knots={n_knots}, knots_per_second={per_second}")
        spline = str(algo.parameterization) == Parameterization.spline.value
        if spline and n_knots is None and per_second is None:
            raise ValueError("`algo.n_knots` or `algo.knots_per_second` is required with algo.parameterization=spline; "
                             "neither is set")
        if per_second is not None and not spline:
            raise ValueError("`algo.knots_per_second` is used only with algo.parameterization=spline. Received "
                             f"parameterization={algo.parameterization}")

    @staticmethod
    def spline_knots(algo: Any, horizon_seconds: float, horizon_steps: int) -> int | None:
        """The run's knot count (settings checked by :meth:`check_knots`): ``algo.n_knots``, or ``round(horizon_seconds
        * algo.knots_per_second) + 1`` clipped to ``[2, horizon_steps]``; None without a spline.

        >>> from types import SimpleNamespace as A
        >>> CMAESConfig.spline_knots(A(n_knots=None, knots_per_second=4.0, parameterization="spline"), 5.0, 100)
        21
        """
        CMAESConfig.check_knots(algo)
        if algo.knots_per_second is None:
            return None if algo.n_knots is None else int(algo.n_knots)
        knots = round(float(horizon_seconds) * float(algo.knots_per_second)) + 1
        return int(min(max(knots, 2), max(int(horizon_steps), 2)))


# -- wrappers -----------------------------------------------------------------------------------------------
@dataclass
class DeterminismConfig:
    """DeterministicReset: every episode starts from the same state (the paper's fixed initial state)."""

    enabled: bool = False
    """Apply the wrapper."""
    zero_reset_noise: bool | None = None
    """Also zero the env's reset noise; null: wherever the env has a reset-noise scale."""


@dataclass
class TerminationConfig:
    """Early termination (§7): by joint ranges, observation bounds, or a predicate."""

    enabled: bool = False
    """Apply the wrapper."""
    kind: TerminationKind = TerminationKind.healthy_range
    """"healthy_range" (HealthyRangeTermination), "observation_bounds" or "predicate" (EarlyTermination)."""
    qpos_ranges: dict[str, list[float]] = field(default_factory=dict)
    """healthy_range: {joint name or qpos index: [lo, hi]}."""
    qvel_ranges: dict[str, list[float]] = field(default_factory=dict)
    """healthy_range: {joint name or qvel index: [lo, hi]}."""
    use_env_is_healthy: bool = True
    """healthy_range: also terminate when the env's own is_healthy is false."""
    low: list[float] = field(default_factory=list)
    """observation_bounds: lower bound(s); empty: -inf."""
    high: list[float] = field(default_factory=list)
    """observation_bounds: upper bound(s); empty: +inf."""
    indices: list[int] | None = None
    """observation_bounds: observation components to check; null: all."""
    predicate: str | None = None
    """predicate: a "module:function" (obs, info, unwrapped_env) -> bool."""


@dataclass
class AliveBonusConfig:
    """AliveBonus: a reward on every non-terminal step and a penalty on the terminal one (§7)."""

    enabled: bool = False
    """Apply the wrapper."""
    bonus: float = 1.0
    """Added to the reward of each non-terminal step."""
    termination_penalty: float = 0.0
    """Subtracted from the terminal step's reward (>= 0)."""


@dataclass
class ExpRewardConfig:
    """ExponentiatedReward: sum_i w_i exp(-c_i) over named cost terms (eq 4), or -sum_i w_i c_i (eq 3)."""

    enabled: bool = False
    """Apply the wrapper."""
    cost_terms: str = "locomotion"
    """A preset ("pendulum", "locomotion") or a "module:function"."""
    weights: dict[str, float] = field(default_factory=dict)
    """{term: w_i}; empty: all 1."""
    mode: ExpRewardMode = ExpRewardMode.reward
    """"reward" (eq 4) or "cost" (minus eq 3)."""
    cost_kwargs: dict[str, Any] = field(default_factory=dict)
    """Arguments of the preset (locomotion: target_velocity, terms)."""


@dataclass
class PDConfig:
    """TargetStateActions: actions are target joint positions turned into torques by a PD controller (§5)."""

    enabled: bool = False
    """Apply the wrapper."""
    kp: float = 1.0
    """Proportional gain (control units per unit of position error)."""
    kd: float = 0.05
    """Derivative gain (control units per unit of joint velocity)."""
    update: PDUpdate = PDUpdate.substep
    """"substep" (PD re-evaluated every physics substep) or "control_step"."""
    env_action: PDEnvAction = PDEnvAction.torque
    """What the env's control cost sees: "torque" or "target"."""


@dataclass
class WrappersConfig:
    """The reformulations of §5–§7, applied innermost first: pd, determinism, termination, exp_reward, alive_bonus."""

    pd: PDConfig = field(default_factory=PDConfig)
    """Target-state (PD) actions."""
    determinism: DeterminismConfig = field(default_factory=DeterminismConfig)
    """Fixed initial state."""
    termination: TerminationConfig = field(default_factory=TerminationConfig)
    """Early termination."""
    exp_reward: ExpRewardConfig = field(default_factory=ExpRewardConfig)
    """Exponentiated reward."""
    alive_bonus: AliveBonusConfig = field(default_factory=AliveBonusConfig)
    """Alive bonus and termination penalty."""


# -- landscape ----------------------------------------------------------------------------------------------
@dataclass
class LandscapeConfig:
    """The random 2D slices logged during training, and the final one around the result."""

    resolution: int = 11
    """Grid points per axis of the slices logged during training (odd: one lies on the center)."""
    extent: float = 1.0
    """Half-width of the grid in plane units."""
    normalization: Normalization = Normalization.auto
    """Direction normalization: "auto" (filter for policies, unit for trajectories), "unit", "mean_length",
    "filter", "layer", "none"."""
    episodes: int = 1
    """Evaluation episodes per grid point (one is simulated when the env and policy are deterministic)."""
    deterministic: bool = True
    """Evaluate the policy's mean action (true) or sample actions (false)."""
    slices: int = 4
    """Slices logged during training, evenly spread over the budget (used when every_timesteps is null)."""
    every_timesteps: int | None = None
    """Cadence in simulated steps; null: total_timesteps / slices."""
    max_overhead: float | None = None
    """Skip a training-time slice while landscapes would take more than this fraction of the training time."""
    max_eval_seconds: float | None = None
    """Hard cap on one slice; points not started by then are NaN."""
    final_resolution: int | None = 21
    """Grid points per axis of the final slice around the trained policy or best trajectory; null: none."""
    final_episodes: int | None = None
    """Episodes per point of the final slice; null: episodes."""
    blur: float | None = None
    """Gaussian blur (grid cells) of the final slice's figure (the paper's supplement: 1.0); null: none."""
    seed: int | None = None
    """Seed of the slice directions; null: the run's seed."""
    mode: SliceMode | None = None
    """How the SB3 callback takes its slices: "async" (a background worker evaluates, renders and writes them) or
    "sync" (in the training thread); null: the callback's default (docs/callback.md)."""
    color_limits: Any = None
    """Colour scale of the TensorBoard images over the run: "first", "running", a pair [lo, hi], or null (each
    image its own scale)."""
    on_error: OnError | None = None
    """What an error inside a slice does: "warn" (logged, training goes on) or "raise"; null: the callback's
    default."""
    plane: SlicePlane = SlicePlane.random
    """The plane of every slice: "random" (seeded random directions) or "hessian" (the two extreme eigenvectors of
    the Hessian at the slice's center, from Hessian-vector products; see docs/cli.md for its cost)."""
    health: list[str] = field(default_factory=list)
    """Health probes of the slices logged during training, which evaluate the objective again: "gradient_line"
    (cliffs along the gradient), "curvature" (the top Hessian eigenvalue); empty: none."""
    path: bool = True
    """Keep the optimizer's path and slice its PCA plane at the end of training."""
    diagnostics: bool = False
    """Also draw the final slice beside its per-point episode statistics (final_landscape_diagnostics.png)."""


# -- studies ------------------------------------------------------------------------------------------------
@dataclass
class PendulumStudyConfig:
    """The paper's pendulum study (Fig. 2, 4-10, 20, 21): landscape_gym.studies.pendulum.run_pendulum_study."""

    resolution: int = 51
    """Grid points per slice axis."""
    horizons: list[int] = field(default_factory=lambda: [10, 20, 50, 100, 200])
    """Trajectory lengths T of Fig. 5, 7 and 8."""


# -- top level ----------------------------------------------------------------------------------------------
@dataclass
class Config:
    """One run of ``landscape-gym``: train (or run a study) and log landscapes into the Hydra run dir."""

    env: EnvConfig = MISSING
    """The env (config group env/)."""
    algo: Any = MISSING
    """The optimizer (config group algo/: ppo, a2c, sac, td3, ddpg, cmaes)."""
    wrappers: WrappersConfig = field(default_factory=WrappersConfig)
    """The wrapper stack (config group wrappers/, a list: wrappers=[determinism,pd])."""
    landscape: LandscapeConfig = field(default_factory=LandscapeConfig)
    """Landscape slices (config group landscape/)."""
    run: Run = Run.train
    """What to do: "train" (an optimizer with landscapes) or "pendulum_study"."""
    seed: int = 0
    """Seed of training, of CMA-ES and (unless landscape.seed is set) of the slice directions."""
    horizon_s: float | None = 5.0
    """Episode length = planning horizon in seconds (§9.4: 1, 5, 10, 20); null: the env's own time limit."""
    horizon_steps: int | None = None
    """Episode length in control steps; overrides horizon_s."""
    total_timesteps: int = 20_000
    """Budget in simulated control steps, the same unit for every algorithm (Fig. 17/18's x axis); filled at
    run time with budgets[algo.name] where that is given."""
    budgets: dict[Algorithm, int] = field(default_factory=dict)
    """Per-algorithm budgets that replace total_timesteps (e.g. {sac: 5000}: SAC's steps cost the most)."""
    threads: int = 1
    """torch/BLAS threads of this process; parallelism comes from processes (the joblib launcher)."""
    device: str = "cpu"
    """torch device of SB3 models."""
    progress: bool = True
    """Show progress bars."""
    save_model: bool = True
    """Save the trained model (model.zip) or best trajectory (trajectory.npz) and the snapshots."""
    resume: bool = True
    """Rerun in a run folder that holds a checkpoint: go on from it (true), or clear the folder's outputs and start
    over (false)."""
    checkpoint_every: int | None = None
    """Simulated steps between two checkpoints (SB3: at the first rollout start after each multiple; CMA-ES: after
    the generation that crosses it); null: at every landscape slice's cadence. Always one at the end."""
    pendulum_study: PendulumStudyConfig = field(default_factory=PendulumStudyConfig)
    """Settings of run=pendulum_study."""


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore (idempotent); the YAML files under conf/ extend them.

    They are stored at the root, not in their groups, so that ``--help`` lists only the options of a group.
    """
    cs = ConfigStore.instance()
    for name, node in (("base_config", Config), ("base_env", EnvConfig), ("base_ppo", PPOConfig),
                       ("base_a2c", A2CConfig), ("base_sac", SACConfig), ("base_td3", TD3Config),
                       ("base_ddpg", DDPGConfig), ("base_cmaes", CMAESConfig), ("base_landscape", LandscapeConfig)):
        cs.store(name=name, node=node)
    if not OmegaConf.has_resolver("horizon_tag"):
        OmegaConf.register_new_resolver("horizon_tag", horizon_tag)
    if not OmegaConf.has_resolver("slug"):
        OmegaConf.register_new_resolver("slug", slug)


def slug(text: str) -> str:
    """``text`` as one path component (the ``${slug:...}`` resolver of the run folders' names).

    >>> slug("landscape_gym/InvertedPendulum-v0")
    'landscape_gym-InvertedPendulum-v0'
    """
    return str(text).replace("/", "-").replace(":", "-")


def horizon_tag(horizon_s: float | None, horizon_steps: int | None, env_id: str | None = None) -> str:
    """The horizon part of a run folder's name: ``h5.0`` (seconds), ``h200steps``, or the env's own time limit.

    With neither given, the registered ``max_episode_steps`` of ``env_id`` (read from Gymnasium's registry, no env
    is made): ``h200steps``; ``hnone`` for an env without one.

    >>> horizon_tag(5.0, None), horizon_tag(None, 40), horizon_tag(None, None, "Pendulum-v1")
    ('h5.0', 'h40steps', 'h200steps')
    """
    if horizon_steps is not None:
        return f"h{horizon_steps}steps"
    if horizon_s is not None:
        return f"h{float(horizon_s)}"
    steps = _registered_time_limit(env_id)
    return f"h{steps}steps" if steps else "hnone"


def _registered_time_limit(env_id: str | None) -> int | None:
    if not env_id:
        return None
    import gymnasium as gym

    import landscape_gym  # noqa: F401  (registers the pendulum env)

    spec = gym.registry.get(str(env_id))
    return None if spec is None else spec.max_episode_steps
